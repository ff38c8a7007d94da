//! Writes the quick car drawing of a seed (`drawing::doodle`), the kind of
//! drawing our renderer does not make:
//! `cargo run --release -p scene --features examples --example doodle -- SEED OUT.png`.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(seed), Some(out)) = (args.get(1), args.get(2)) else {
        return Err("usage: doodle SEED OUT.png".into());
    };
    let seed: u64 = seed.parse()?;
    scene::doodle::Doodle::random(seed).draw(seed).save_png(std::path::Path::new(out))?;
    Ok(())
}

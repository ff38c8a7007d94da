//! Writes a NeRF-synthetic-layout scene made by our renderer (cameras on the
//! upper hemisphere at radius 4, a car spanning ±1.5, RGBA frames):
//!
//! `cargo run --release -p nerf --features examples --example hemisphere_scene -- DIR [SIZE] [VIEWS]`
//!
//! then `svrf fit --views DIR --hold-out <VIEWS-1> --downscale <SIZE/100>`.
use scene::dataset::hemisphere::{write, HemisphereConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args.first().ok_or("usage: hemisphere_scene DIR [SIZE] [VIEWS]")?;
    let mut cfg = HemisphereConfig::default();
    if let Some(s) = args.get(1) {
        cfg.size = s.parse()?;
    }
    if let Some(v) = args.get(2) {
        cfg.views = v.parse()?;
    }
    let start = std::time::Instant::now();
    let views = write(std::path::Path::new(dir), &cfg)?;
    eprintln!(
        "{} frames of {}×{} px in {dir} ({:.1} s)",
        views.len(),
        cfg.size,
        cfg.size,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

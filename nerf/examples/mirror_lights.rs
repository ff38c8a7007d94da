//! How far is the mirrored canonical view from the true 180° render? The
//! symmetry assumption (Sec. 2.8) supervises the 180° view with the mirror
//! image of the canonical one; this measures that substitute against the
//! truth on 20 procedural cars, under Fig. 3's lights and under the
//! mirror-symmetric rig.
//!
//! `cargo run --release -p nerf --features examples --example mirror_lights -- docs/results/mirror-lights.json`

use geometry::metrics::psnr;
use geometry::rig::Rig;
use scene::config::SceneConfig;
use scene::dataset::cars::render_view;
use scene::procedural::car;
use scene::render::PreparedMesh;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "mirror-lights.json".into());
    let rig = Rig::default();
    let (seed, cars) = (0u64, 20usize);
    let mut rows = Vec::new();
    for (name, scene) in [
        ("fig3 (front-left, rear-right)", SceneConfig { supersample: 1, ..SceneConfig::default() }),
        (
            "mirror-symmetric (one spotlight above each side)",
            SceneConfig { supersample: 1, ..SceneConfig::mirror_symmetric() },
        ),
    ] {
        let mut per_car = Vec::new();
        for i in 0..cars {
            let s = PreparedMesh::new(car(seed, i).1)?;
            let view = |a: f32| render_view(&rig, &s, a, &scene, String::new()).0.image.expect("rendered");
            per_car.push(psnr(&view(0.0).mirrored(), &view(180.0)));
        }
        let mean = per_car.iter().sum::<f64>() / cars as f64;
        let min = per_car.iter().copied().fold(f64::INFINITY, f64::min);
        println!("{name}: mirrored canonical vs 180° render, PSNR mean {mean:.2} dB, min {min:.2} dB over {cars} cars");
        rows.push(
            serde_json::json!({"lights": name, "psnr_mean_db": mean, "psnr_min_db": min, "psnr_per_car_db": per_car}),
        );
    }
    let doc = serde_json::json!({
        "what": "PSNR of the mirrored canonical view against the true 180° render (32 px, the dataset's rig, 1×1 samples)",
        "command": "cargo run --release -p nerf --features examples --example mirror_lights -- docs/results/mirror-lights-20261214.json",
        "cars": cars, "seed": seed, "rows": rows,
        "commit": std::env::var("SVRF_COMMIT").unwrap_or_default(),
        "date": std::env::var("SVRF_DATE").unwrap_or_default(),
    });
    autodiff::io::atomic_write(std::path::Path::new(&out), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    println!("→ {out}");
    Ok(())
}

//! How do the discriminator's reals differ from the generator's views as
//! images? Reals are the dataset's views: a 256-px render cropped and
//! area-averaged to 32 px (~37 rays a pixel). G renders one ray per pixel
//! (or n×n with `AdvConfig::fake_supersample`). This measures, on 20 cars
//! at the adversarial angles, the PSNR between the dataset's view and the
//! ray tracer's 32-px render of the same car with 1×1, 2×2 and 4×4 rays per
//! pixel: what a perfect generator would still differ by.
//!
//! `cargo run --release -p nerf --features examples --example real_vs_fake_pixels -- docs/results/real-vs-fake-pixels-20261215.json`

use geometry::metrics::psnr;
use geometry::rig::Rig;
use scene::config::SceneConfig;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::{render, PreparedMesh};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "real-vs-fake-pixels.json".into());
    let rig = Rig::default();
    let angles = [45.0, 90.0, 225.0, 270.0];
    let mut rows = Vec::new();
    for n in [1u32, 2, 4] {
        let mut v = Vec::new();
        for i in 0..20 {
            let s = PreparedMesh::new(car(0, i).1)?;
            for &a in &angles {
                let real = render_view(&rig, &s, a, &dataset_scene(), String::new()).0.image.expect("rendered");
                let fake = render(&s, &rig.camera(a), &SceneConfig { supersample: n, ..dataset_scene() }).image;
                v.push(psnr(&real, &fake));
            }
        }
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        println!("{n}×{n} rays a pixel: PSNR against the dataset's view {mean:.2} dB (mean of {} views)", v.len());
        rows.push(serde_json::json!({"rays_per_pixel": format!("{n}x{n}"), "psnr_mean_db": mean, "views": v.len()}));
    }
    let doc = serde_json::json!({
        "what": "PSNR of the ray tracer's 32-px render (n×n rays a pixel) against the dataset's view (256-px render, cropped, area-averaged), 20 procedural cars (seed 0) at 45/90/225/270°",
        "command": format!("cargo run --release -p nerf --features examples --example real_vs_fake_pixels -- {out}"),
        "seed": 0, "rows": rows,
        "commit": std::env::var("SVRF_COMMIT").unwrap_or_default(), "date": std::env::var("SVRF_DATE").unwrap_or_default(),
    });
    autodiff::io::atomic_write(std::path::Path::new(&out), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    Ok(())
}

//! What each renderer effect costs in time and what it changes in the
//! image: for each setting, the median time of one dataset image (256×256
//! render → crop → 32×32) over a few cars and angles, its ratio to the
//! plain render, the rays it cast, and the mean absolute difference of the
//! final 32×32 image from the reference (every effect on, 4×4 supersampling).
//!
//!     cargo run --release -p nerf --example render_tradeoffs

use nerf::dataset::cars::ImagePipeline;
use nerf::image::Image;
use nerf::scene::config::SceneConfig;
use nerf::scene::procedural::car;
use nerf::scene::render::PreparedMesh;
use std::time::Instant;

fn main() {
    autodiff::set_threads(std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2));
    let scenes: Vec<PreparedMesh> = (0..7).map(|i| PreparedMesh::new(car(0, i).1).unwrap()).collect();
    let angles = [0.0, 60.0, 135.0, 250.0];
    let pipe = ImagePipeline::default();
    let plain =
        SceneConfig { shadows: false, specular: false, ambient: None, supersample: 1, ..SceneConfig::default() };
    let reference = SceneConfig { supersample: 4, ..SceneConfig::default() };
    let settings = [
        ("plain (diffuse, 1×1)", plain.clone()),
        ("+ shadows", SceneConfig { shadows: true, ..plain.clone() }),
        ("+ specular", SceneConfig { specular: true, ..plain.clone() }),
        ("+ ambient", SceneConfig { ambient: Some(0.04), ..plain.clone() }),
        ("supersample 2×2", SceneConfig { supersample: 2, ..plain.clone() }),
        ("supersample 4×4", SceneConfig { supersample: 4, ..plain.clone() }),
        ("all effects, 1×1", SceneConfig { supersample: 1, ..SceneConfig::default() }),
        ("all effects, 2×2 (dataset default)", SceneConfig::default()),
        ("all effects, 4×4 (reference)", reference.clone()),
    ];
    let refs: Vec<Image> = scenes
        .iter()
        .flat_map(|s| angles.map(|a| pipe.view(s, a, &reference, String::new()).0.image.unwrap()))
        .collect();
    println!("| setting | median ms / image | × plain | rays / image | mean abs diff vs reference (32×32, 0–255) |");
    println!("|---|---|---|---|---|");
    let mut plain_ms = 0.0;
    for (name, cfg) in &settings {
        let mut times = Vec::new();
        let mut diff = 0.0f64;
        let mut rays = 0u64;
        let mut k = 0;
        for s in &scenes {
            for a in angles {
                let t = Instant::now();
                let (view, stats) = pipe.view(s, a, cfg, String::new());
                times.push(t.elapsed().as_secs_f64() * 1e3);
                rays += stats.primary_rays + stats.shadow_rays;
                let img = view.image.unwrap();
                diff += img
                    .data
                    .iter()
                    .zip(&refs[k].data)
                    .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).abs() as f64).sum::<f64>() / 3.0)
                    .sum::<f64>()
                    / img.data.len() as f64;
                k += 1;
            }
        }
        times.sort_by(|a, b| a.total_cmp(b));
        let med = times[times.len() / 2];
        if plain_ms == 0.0 {
            plain_ms = med;
        }
        println!(
            "| {name} | {med:.2} | {:.2} | {} | {:.2} |",
            med / plain_ms,
            rays / k as u64,
            255.0 * diff / k as f64
        );
    }
}

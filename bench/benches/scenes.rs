//! Renderer speed: one dataset image (256×256 render, crop, resize to
//! 32×32) under each effect setting, so each effect's cost in time is a
//! ratio against the plain render. `examples/render_tradeoffs.rs` pairs
//! these costs with the image difference each effect makes.
//!
//!     cargo bench -p bench --bench scenes

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use geometry::rig::Rig;
use scene::config::SceneConfig;
use scene::dataset::cars::render_view;
use scene::procedural::car;
use scene::render::PreparedMesh;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    autodiff::set_threads(std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2));
    let scene = PreparedMesh::new(car(0, 0).1).unwrap();
    let rig = Rig::default();
    let plain =
        SceneConfig { shadows: false, specular: false, ambient: None, supersample: 1, ..SceneConfig::default() };
    let settings = [
        ("plain 1x1", plain.clone()),
        ("shadows", SceneConfig { shadows: true, ..plain.clone() }),
        ("specular", SceneConfig { specular: true, ..plain.clone() }),
        ("ambient", SceneConfig { ambient: Some(0.04), ..plain.clone() }),
        ("supersample 2x2", SceneConfig { supersample: 2, ..plain.clone() }),
        ("supersample 4x4", SceneConfig { supersample: 4, ..plain.clone() }),
        ("paper default (all, 2x2)", SceneConfig::default()),
    ];
    let mut g = c.benchmark_group("dataset image 256->32");
    g.sample_size(20).measurement_time(Duration::from_secs(4)).throughput(Throughput::Elements(1));
    for (name, cfg) in &settings {
        let mut k = 0.0f32;
        g.bench_function(*name, |b| {
            b.iter(|| {
                k += 37.0;
                render_view(&rig, &scene, k % 360.0, cfg, String::new())
            })
        });
    }
    g.finish();
}

criterion_group!(scenes, benches);
criterion_main!(scenes);

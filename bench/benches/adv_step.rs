//! One adversarial iteration of Fig. 2 (D step + G step) at the paper's
//! batch of 16 generated 32×32 views, for the `fast` generator and the
//! JaxNeRF-sized `paper` one. `cargo bench -p bench --bench adv_step`.
//!
//! The `paper` generator takes minutes a step (18 images × 1024 rays × 256
//! samples through two 8×256 MLPs, backpropagated image by image), so
//! criterion's minimum of 10 samples is half an hour: it runs only with
//! `SVRF_BENCH_PAPER=1`; `cargo run --release -p bench --features examples --example adv_step_time
//! -- paper 2` times two steps instead.

use criterion::{criterion_group, criterion_main, Criterion};
use gan::config::AdvConfig;
use gan::reals::RealView;
use gan::train::AdversarialTrainer;
use geometry::rig::Rig;
use nerf::config::{FitConfig, Preset};
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::PreparedMesh;
use std::time::Duration;

fn views() -> (geometry::image::Image, Vec<RealView>) {
    let rig = Rig::default();
    let render = |i: usize, a: f32| {
        let s = PreparedMesh::new(car(0, i).1).unwrap();
        render_view(&rig, &s, a, &dataset_scene(), String::new()).0.image.unwrap()
    };
    let reals = (1..5)
        .flat_map(|i| {
            [40.0, 100.0, 200.0, 300.0].map(|a| RealView {
                image: render(i, a),
                canonical: render(i, 0.0),
                car: i,
                theta_deg: a,
            })
        })
        .collect();
    (render(0, 0.0), reals)
}

fn adversarial_step(c: &mut Criterion) {
    // Two worker threads and glibc keeping freed buffers, as `svrf` runs (without the
    // latter every step maps its activations afresh: docs/design/kernels.md, "The heap").
    autodiff::set_threads(std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2));
    let (canonical, reals) = views();
    let mut g = c.benchmark_group("adversarial_step_batch16");
    let presets: &[&str] = if std::env::var_os("SVRF_BENCH_PAPER").is_some() { &["fast", "paper"] } else { &["fast"] };
    for &preset in presets {
        let mut tr =
            AdversarialTrainer::new(FitConfig::preset(preset.parse::<Preset>().unwrap()), AdvConfig::default())
                .unwrap();
        // A first step so every timed iteration has its D step.
        tr.step(&canonical, &reals).unwrap();
        if preset == "paper" {
            g.sample_size(10).measurement_time(Duration::from_secs(1)).warm_up_time(Duration::from_millis(1));
        } else {
            g.sample_size(10).measurement_time(Duration::from_secs(20)).warm_up_time(Duration::from_secs(2));
        }
        g.bench_function(preset, |b| b.iter(|| tr.step(&canonical, &reals).unwrap()));
    }
    g.finish();
}

criterion_group!(benches, adversarial_step);
criterion_main!(benches);

//! Time per training step of each preset at 32×32 (1024 rays a step, one
//! image's worth).
//!
//!     SVRF_THREADS=2 taskset -c 0,1 cargo bench -p bench --bench fit_step

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};
use geometry::rig::Rig;
use nerf::config::{FitConfig, Preset};
use nerf::train::Trainer;
use nerf::views::TrainView;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::PreparedMesh;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    autodiff::set_threads(std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2));
    let scene = PreparedMesh::new(car(0, 0).1).unwrap();
    let rig = Rig::default();
    let img = render_view(&rig, &scene, 0.0, &dataset_scene(), String::new()).0.image.unwrap();
    let views = vec![TrainView::new(&rig.camera(0.0), &img, None).unwrap()];
    let mut g = c.benchmark_group("fit step 32x32, 1024 rays");
    g.sampling_mode(SamplingMode::Flat).sample_size(10);
    for preset in [Preset::Fast, Preset::Paper] {
        let mut cfg = FitConfig::preset(preset);
        cfg.train.rays_per_step = 1024;
        let mut tr = Trainer::new(cfg);
        if preset == Preset::Paper {
            // Always the same steps: step 1 is the warm-up and each sample
            // is one step, so the samples are steps 2–11. (Criterion picks
            // a sample's steps from the warm-up's speed, and the `paper`
            // step gets faster as rows die: with 60 s to fill, a run timed
            // steps 2–11 when step 1 took over 6 s and steps 2–21 when it
            // took less.)
            g.warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_millis(1));
        } else {
            g.warm_up_time(Duration::from_secs(3)).measurement_time(Duration::from_secs(5));
        }
        g.bench_function(preset.name(), |b| b.iter(|| tr.step(&views).unwrap()));
        if preset == Preset::Fast {
            // The same step on the reference kernels (`autodiff::kernels`: the before).
            g.bench_function("fast, reference kernels", |b| {
                autodiff::kernels::set_reference(true);
                b.iter(|| tr.step(&views).unwrap());
                autodiff::kernels::set_reference(false);
            });
        }
    }
    // `instant` at its own 512 rays, after 200 steps so that its occupancy
    // grid is active (it is full for the first 64); 60 s, as it has had.
    g.warm_up_time(Duration::from_secs(3)).measurement_time(Duration::from_secs(60));
    let mut tr = Trainer::new(FitConfig::preset(Preset::Instant));
    for _ in 0..200 {
        tr.step(&views).unwrap();
    }
    g.bench_function("instant (512 rays, grid active)", |b| b.iter(|| tr.step(&views).unwrap()));
    g.finish();
    views_of_any_size(c);
}

/// `svrf fit --views`: 1024 rays a step from 5 views, at 32×32 and at
/// 800×800 (synthetic colours; only their number matters here). The step
/// should not grow with the views' size.
fn views_of_any_size(c: &mut Criterion) {
    let mut g = c.benchmark_group("fit step, 1024 rays from 5 views");
    g.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(5));
    for size in [32u32, 800] {
        let rig = Rig { render_size: 256, crop: 30, out_size: size };
        let mut img = geometry::image::Image::new(size, size);
        for (k, p) in img.data.iter_mut().enumerate() {
            let (x, y) = ((k as u32 % size) as f32 / size as f32, (k as u32 / size) as f32 / size as f32);
            *p = [x, y, 0.5, 1.0];
        }
        let views: Vec<TrainView> =
            (0..5).map(|v| TrainView::new(&rig.camera(72.0 * v as f32), &img, None).unwrap()).collect();
        let mut cfg = FitConfig::preset(Preset::Fast);
        cfg.train.rays_per_step = 1024;
        let mut tr = Trainer::new(cfg);
        g.bench_function(format!("{size}x{size}"), |b| b.iter(|| tr.step(&views).unwrap()));
    }
    // Five views of a car with the occupancy grid, after 200 steps (active).
    let scene = PreparedMesh::new(car(0, 2).1).unwrap();
    let rig = Rig::with_out_size(32);
    let views: Vec<TrainView> = [0.0f32, 72.0, 144.0, 216.0, 288.0]
        .iter()
        .map(|&a| {
            let img = render_view(&rig, &scene, a, &dataset_scene(), String::new()).0.image.unwrap();
            TrainView::new(&rig.camera(a), &img, None).unwrap()
        })
        .collect();
    let mut cfg = FitConfig::preset(Preset::Fast);
    cfg.model.occupancy = Some(nerf::occupancy::OccupancyConfig { early_stop: 0.0, ..Default::default() });
    let mut tr = Trainer::new(cfg);
    for _ in 0..200 {
        tr.step(&views).unwrap();
    }
    g.bench_function("5 views of car 2 at 32x32, occupancy grid active", |b| b.iter(|| tr.step(&views).unwrap()));
    g.finish();
}

criterion_group!(fit, benches);
criterion_main!(fit);

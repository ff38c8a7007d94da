//! The occupancy grid inside a fit: the `instant` preset on one car.

use crate::config::{FitConfig, Preset};
use crate::train::Trainer;
use crate::views::{supervised_views, TrainView};
use geometry::metrics::psnr;
use geometry::rig::Rig;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::PreparedMesh;

fn sweep_car_views() -> (Vec<TrainView>, geometry::image::Image, Rig) {
    let scene = PreparedMesh::new(car(0, 2).1).unwrap();
    let rig = Rig::with_out_size(32);
    let img = render_view(&rig, &scene, 0.0, &dataset_scene(), String::new()).0.image.unwrap();
    (supervised_views(&rig, &img, 0.0, true, None).unwrap(), img, rig)
}

/// 200 steps of `instant`: the grid skips most samples once it is
/// updated, the canonical view is learned, and a run saved at step 120
/// (four grid updates in) and resumed ends bit for bit where a straight
/// run does, grid included.
#[test]
fn the_instant_preset_skips_empty_space_learns_and_resumes_bit_exact() {
    autodiff::set_threads(2);
    let (views, canonical, rig) = sweep_car_views();
    let cfg = FitConfig::preset(Preset::Instant);
    let mut straight = Trainer::new(cfg.clone());
    for _ in 0..120 {
        straight.step(&views).unwrap();
    }
    let dir = std::env::temp_dir().join(format!("svrf-occupancy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    straight.save(&dir).unwrap();
    let mut resumed = Trainer::load(&dir).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    straight.model.take_sample_counts();
    for _ in 120..200 {
        straight.step(&views).unwrap();
        resumed.step(&views).unwrap();
    }
    let (samples, rays) = straight.model.take_sample_counts();
    let per_ray = samples as f64 / rays as f64;
    let grid = straight.model.occupancy.as_ref().unwrap();
    let occupancy = grid.occupancy(&straight.model.params);
    assert!(
        per_ray < 0.5 * cfg.model.coarse_samples as f64,
        "{per_ray:.1} samples a ray of {}",
        cfg.model.coarse_samples
    );
    assert!(occupancy > 0.02 && occupancy < 0.5, "{occupancy:.3} of the cells occupied");
    for id in straight.model.params.ids() {
        let name = straight.model.params.name(id);
        let other = resumed.model.params.value(resumed.model.params.id(name).unwrap());
        let same = straight.model.params.value(id).iter().zip(other.iter()).all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "{name} differs after resuming");
    }
    // An all-black render scores ~11 dB here; 200 steps of the hash grid reach > 30.
    let render = straight.model.render(&rig.camera(0.0)).image;
    let p = psnr(&render, &canonical);
    assert!(p > 30.0, "canonical PSNR {p:.2} dB after 200 steps");
}

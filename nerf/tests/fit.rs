//! Fitting end to end: one view reproduces its image, five views
//! reconstruct a sixth, checkpoints resume exactly, and bad checkpoints are
//! clear errors.

use geometry::image::Image;
use geometry::metrics::{psnr, silhouette_iou};
use geometry::rig::Rig;
use nerf::config::{FitConfig, Preset};
use nerf::occupancy::OccupancyConfig;
use nerf::train::{FitError, Trainer};
use nerf::views::TrainView;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::PreparedMesh;
use std::path::PathBuf;

fn views_of(index: usize, angles: &[f32]) -> Vec<(geometry::camera::Camera, Image)> {
    let scene = PreparedMesh::new(car(11, index).1).unwrap();
    let rig = Rig::default();
    angles
        .iter()
        .map(|&a| (rig.camera(a), render_view(&rig, &scene, a, &dataset_scene(), String::new()).0.image.unwrap()))
        .collect()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("svrf-fit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The paper's first claim: a single-view, pixel-only fit at 32×32
/// replicates its input (we require ≥ 30 dB and a matching silhouette).
/// Measured on a 2-core AVX2 EPYC: 33.38 dB, IoU 0.991 after these 400
/// steps; 300 steps reach 30.87 dB, too close to the bar to keep.
#[test]
fn single_view_fit_replicates_the_canonical_view() {
    autodiff::set_threads_to_cores();
    let v = views_of(0, &[0.0]);
    let mut cfg = FitConfig::preset(Preset::Fast);
    cfg.train.steps = 400;
    let mut tr = Trainer::new(cfg);
    let train = vec![TrainView::new(&v[0].0, &v[0].1, None).unwrap()];
    for _ in 0..400 {
        tr.step(&train).unwrap();
    }
    let r = tr.model.render(&v[0].0);
    let (p, iou) = (psnr(&r.image, &v[0].1), silhouette_iou(&r.image, &v[0].1));
    println!("canonical PSNR {p:.2} dB, IoU {iou:.3}");
    assert!(p >= 30.0, "canonical PSNR {p:.2} dB");
    assert!(iou >= 0.95, "canonical IoU {iou:.3}");
}

/// The sanity check of the core: fitted on 5 of 6 views of a procedural
/// car, the field reconstructs the sixth (≥ 22.5 dB and 8 dB above an
/// all-black render, IoU ≥ 0.9). The fit runs with the occupancy grid
/// (`nerf::occupancy`, nerfacc-style, without early stopping), as a
/// multi-view fit can, so this is also the grid's end-to-end check: after
/// its warm-up it must skip more than half the samples. Measured on the
/// 2-core Zen 1 VM after these 500 steps: 23.52 dB, IoU 0.976, 14.4 of 64
/// samples a ray in steps 250–499, 44.7 s (every sample: 23.66 dB, IoU
/// 0.976, twice the time; 900 steps clear 25 dB).
#[test]
fn five_views_reconstruct_the_sixth() {
    autodiff::set_threads_to_cores();
    let v = views_of(2, &[0.0, 60.0, 120.0, 180.0, 240.0, 300.0]);
    let (held_cam, held_img) = v[3].clone();
    let train: Vec<TrainView> =
        v.iter().enumerate().filter(|(k, _)| *k != 3).map(|(_, (c, i))| TrainView::new(c, i, None).unwrap()).collect();
    let mut cfg = FitConfig::preset(Preset::Fast);
    cfg.train.steps = 500;
    cfg.model.occupancy = Some(OccupancyConfig { early_stop: 0.0, ..OccupancyConfig::default() });
    let mut tr = Trainer::new(cfg);
    for step in 0..500 {
        if step == 250 {
            tr.model.take_sample_counts();
        }
        tr.step(&train).unwrap();
    }
    let (samples, rays) = tr.model.take_sample_counts();
    let per_ray = samples as f64 / rays as f64;
    let r = tr.model.render(&held_cam);
    let (p, iou) = (psnr(&r.image, &held_img), silhouette_iou(&r.image, &held_img));
    let black = psnr(&Image::new(held_img.width, held_img.height), &held_img);
    println!("held-out view PSNR {p:.2} dB (all black: {black:.2} dB), IoU {iou:.3}; {per_ray:.1} samples a ray in steps 250-499");
    assert!(p >= 22.5 && p > black + 8.0, "held-out PSNR {p:.2} dB (all black: {black:.2} dB)");
    assert!(iou >= 0.9, "held-out IoU {iou:.3}");
    assert!(per_ray < 32.0, "the grid skipped too little: {per_ray:.1} of 64 samples a ray");
}

/// A run interrupted after a checkpoint and resumed ends with exactly the
/// weights of a run that was never interrupted.
#[test]
fn resume_reproduces_an_uninterrupted_run() {
    autodiff::set_threads_to_cores();
    let v = views_of(1, &[0.0]);
    let train = vec![TrainView::new(&v[0].0, &v[0].1, None).unwrap()];
    let mut cfg = FitConfig::preset(Preset::Fast);
    cfg.train.steps = 12;
    let mut straight = Trainer::new(cfg.clone());
    for _ in 0..12 {
        straight.step(&train).unwrap();
    }
    let dir = tmp("resume");
    let mut first = Trainer::new(cfg);
    for _ in 0..5 {
        first.step(&train).unwrap();
    }
    first.save(&dir).unwrap();
    drop(first);
    let mut resumed = Trainer::load(&dir).unwrap();
    assert_eq!(resumed.step, 5);
    for _ in 5..12 {
        resumed.step(&train).unwrap();
    }
    for id in straight.model.params.ids() {
        let name = straight.model.params.name(id);
        let twin = resumed.model.params.id(name).unwrap();
        assert_eq!(straight.model.params.value(id), resumed.model.params.value(twin), "{name}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_checkpoints_are_clear_errors() {
    autodiff::set_threads_to_cores();
    let dir = tmp("bad");
    let e = Trainer::load(&dir).err().unwrap().to_string();
    assert!(e.contains("nothing to resume"), "{e}");
    let mut cfg = FitConfig::preset(Preset::Fast);
    cfg.train.steps = 1;
    let tr = Trainer::new(cfg);
    let path = tr.save(&dir).unwrap();
    assert!(Trainer::load(&dir).is_ok());
    // A crash mid-write leaves a temporary file beside the checkpoint: the
    // checkpoint itself is untouched and still loads.
    std::fs::write(dir.join(".checkpoint.safetensors.12345.tmp"), b"half a checkpoint").unwrap();
    assert_eq!(Trainer::load(&dir).unwrap().step, 0);
    // Another preset's checkpoint.
    let e = nerf::checkpoint::load_model(&dir, Some(Preset::Paper)).err().unwrap().to_string();
    assert!(e.contains("preset fast, not paper"), "{e}");
    // Corrupt and truncated files.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let e = Trainer::load(&dir).err().unwrap().to_string();
    assert!(e.contains("checkpoint.safetensors") && e.contains("not a safetensors file"), "{e}");
    std::fs::write(&path, b"garbage").unwrap();
    assert!(Trainer::load(&dir).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A non-finite loss stops the step with a message naming it.
#[test]
fn non_finite_loss_is_reported_with_its_step() {
    autodiff::set_threads_to_cores();
    let v = views_of(0, &[0.0]);
    let mut bad = v[0].1.clone();
    bad.data[100][0] = f32::NAN;
    let mut tr = Trainer::new(FitConfig::preset(Preset::Fast));
    let e = tr.step(&[TrainView::new(&v[0].0, &bad, None).unwrap()]).err().unwrap();
    assert!(matches!(e, FitError::NonFinite { step: 0 }), "{e}");
    assert!(e.to_string().contains("step 0"));
}

/// Eq. (6): with β the non-black pixels weigh 1 + β times the black ones,
/// and the weights average to 1.
#[test]
fn weighted_loss_weights_follow_eq_6() {
    autodiff::set_threads_to_cores();
    let v = views_of(0, &[0.0]);
    let tv = TrainView::new(&v[0].0, &v[0].1, Some(9.0)).unwrap();
    let w = &tv.weights;
    assert!((w.mean().unwrap() - 1.0).abs() < 1e-5);
    let (lo, hi) = (w.iter().cloned().fold(f32::MAX, f32::min), w.iter().cloned().fold(0.0, f32::max));
    assert!((hi / lo - 10.0).abs() < 1e-4, "{hi} / {lo}");
}

/// The paper preset (JaxNeRF 8×256, coarse + fine with hierarchical
/// sampling) trains and renders.
#[test]
fn paper_preset_steps_and_renders() {
    autodiff::set_threads_to_cores();
    let v = views_of(0, &[0.0]);
    let mut cfg = FitConfig::preset(Preset::Paper);
    cfg.train.rays_per_step = 64;
    let mut tr = Trainer::new(cfg);
    let train = vec![TrainView::new(&v[0].0, &v[0].1, None).unwrap()];
    let a = tr.step(&train).unwrap();
    let b = tr.step(&train).unwrap();
    assert!(a.loss.is_finite() && b.loss.is_finite());
    let small = v[0].0.resized(8, 8);
    let r = tr.model.render(&small);
    assert!(r.image.data.iter().all(|p| p.iter().all(|c| c.is_finite())));
    assert_eq!(r.depth.len(), 64);
}

//! Across the crates, as a user's run goes: a dataset on disk (`scene::dataset`),
//! a single-view fit through the one run loop (`nerf::fit`), its checkpoint
//! reloaded and rendered (`nerf::checkpoint`, `svrf::output::write_views`),
//! and the one evaluator against the held-out ground truth (`nerf::eval`),
//! with thresholds a model that learned nothing misses.

use geometry::image::Image;
use geometry::metrics::{psnr, silhouette_iou};
use nerf::config::{FitConfig, Preset};
use nerf::fit::{fit, FitSource};
use nerf::run::Silent;
use nerf::train::Trainer;
use scene::dataset::cars::{canonical_view, eval_views, generate, DatasetConfig, Split};

#[test]
fn one_car_from_dataset_to_metrics() {
    autodiff::set_threads_to_cores();
    let dir = std::env::temp_dir().join(format!("svrf-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let data = dir.join("cars");
    generate(&data, &DatasetConfig { cars: 2, views: 2, held_out: 1, ..DatasetConfig::default() }, |_, _| {}).unwrap();
    let split = Split::load(&data).unwrap();
    let car = &split.held_out[0];
    let canonical = canonical_view(&data, car).unwrap();
    let truth = eval_views(&data, car).unwrap();
    let mut cfg = FitConfig::preset(Preset::Fast);
    cfg.train.steps = 300;
    let mut tr = Trainer::new(cfg);
    let source = FitSource::Image { image: canonical.clone(), pose_deg: 0.0, symmetry: true, rig: split.rig.clone() };
    let report = fit(&mut tr, &source, &dir.join("fit"), 100, &mut Silent).unwrap();
    assert_eq!(report.steps, 300);
    // The checkpoint on disk is the model: reload it and render the grid a user would look at.
    let model = nerf::checkpoint::load_model(&dir.join("fit"), Some(Preset::Fast)).unwrap();
    let png = dir.join("views.png");
    svrf::output::write_views(&model, &split.rig, &[0.0, 90.0, 180.0], &png, true, None, 2).unwrap();
    let grid = Image::load(&png).unwrap();
    assert_eq!((grid.width, grid.height), (3 * 32 * 2, 3 * 32 * 2));
    let e = nerf::eval::evaluate(&model, &truth, Some(&canonical), &nerf::eval::supervised_angles(true));
    assert_eq!(e.angles.len(), 6);
    // What a model that learned nothing scores: an all-black render.
    let black = Image::new(32, 32);
    let blank_psnr: f64 = truth.iter().map(|(_, t)| psnr(&black, t)).sum::<f64>() / truth.len() as f64;
    // The same baseline over the angles the novel-view mean covers (no loss saw them).
    let unseen: Vec<&Image> = truth
        .iter()
        .filter(|(c, _)| ![0.0, 180.0].iter().any(|a| (geometry::rig::ring_angle(c) - a).abs() < 0.5))
        .map(|(_, t)| t)
        .collect();
    let blank_novel: f64 = unseen.iter().map(|t| psnr(&black, t)).sum::<f64>() / unseen.len() as f64;
    let blank_iou = silhouette_iou(&black, &truth[0].1);
    println!(
        "canonical {:.2} dB, novel {:.2} dB, IoU {:.3}; blank {blank_psnr:.2} dB, on the novel angles {blank_novel:.2} dB",
        e.canonical_psnr, e.novel_psnr, e.novel_iou
    );
    // Measured after 300 steps: canonical 28.83 dB and IoU 0.63 on the unseen angles, where a
    // blank render scores 14.25 dB (all angles) and IoU 0. On the unseen angles alone the fit's
    // PSNR (15.35 dB) is *below* the blank render's (15.75 dB): one view leaves them free, and
    // PSNR there does not tell a fit from nothing; the silhouette does.
    assert!(e.canonical_psnr > 26.0 && e.canonical_psnr > blank_psnr + 12.0, "canonical {:.2} dB", e.canonical_psnr);
    assert!(e.supervised_psnr > blank_psnr + 10.0, "180° (mirror) {:.2} dB", e.supervised_psnr);
    assert!(e.novel_psnr > blank_novel - 3.0, "novel {:.2} dB vs blank {blank_novel:.2} dB", e.novel_psnr);
    assert!(e.novel_iou > 0.5 && blank_iou == 0.0, "novel IoU {:.3}", e.novel_iou);
    assert!(report.check_view_psnr.unwrap() > 26.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

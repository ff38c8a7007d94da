//! A short prior training (29 cars, a few hundred steps, as `svrf prior
//! train` runs it) already beats the per-scene pixel fit (the paper's (a):
//! canonical + mirrored view, 150 steps) on a held-out car's novel-view
//! silhouette IoU, the measure one view leaves free. A prior that learned
//! nothing renders nothing (IoU 0), so this can fail.

use nerf::config::{FitConfig, Preset};
use nerf::fit::{fit, FitSource};
use nerf::prior::data::{PriorData, Subset};
use nerf::prior::train::PriorTrainer;
use nerf::prior::{Conditioning, PriorConfig, PriorTrainConfig};
use nerf::run::Silent;
use nerf::train::Trainer;
use scene::dataset::cars::{canonical_view, eval_views, generate, DatasetConfig, Split};
use svrf::fit::prior::evaluate_feed_forward;

/// The prior is trained on the learning-rate schedule of a 600-step run, stopped after 400
/// steps, to keep the test short. Measured on a 2-core Zen 1 VM: the prior's novel
/// IoU on car0029-hatchback is 0.701 (21.44 dB) at step 400 (0.714 at 600); a schedule that
/// ends at step 400 anneals too soon: 0.670. The per-scene fit is as wide at 90° as at 0°
/// (ratio 1.00, truth 0.44) however long it runs: its novel IoU is 0.587 after 100 steps,
/// 0.598 after 150, 0.593 after 200 and 0.584 after 300, so the test fits the 150 steps that
/// score best. The margin asked is half the gap.
const SCHEDULE: u64 = 600;
const STEPS: u64 = 400;
const MARGIN: f64 = 0.06;
/// Steps of the per-scene fit (see above).
const PER_SCENE_STEPS: u64 = 150;

#[test]
fn a_short_prior_beats_the_per_scene_fit_on_novel_view_iou() {
    autodiff::set_threads_to_cores();
    let dir = std::env::temp_dir().join(format!("svrf-prior-learns-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let data_dir = dir.join("cars");
    generate(
        &data_dir,
        &DatasetConfig { cars: 30, held_out: 1, views: 6, seed: 0, ..DatasetConfig::default() },
        |_, _| {},
    )
    .unwrap();
    let split = Split::load(&data_dir).unwrap();
    let car = &split.held_out[0];
    // The prior: the shipped pixel-aligned layout, STEPS steps of SCHEDULE on the 29 train cars.
    let data = PriorData::train_cars(&data_dir, Subset::default()).unwrap();
    let train = PriorTrainConfig { steps: SCHEDULE, ..PriorTrainConfig::default() };
    let mut t = PriorTrainer::new(PriorConfig::fast(Conditioning::Pixel), train, &data).unwrap();
    for _ in 0..STEPS {
        t.step(&data).unwrap();
    }
    let prior = evaluate_feed_forward(&t.model, &data_dir, car).unwrap();
    // The per-scene fit of the same view.
    let mut cfg = FitConfig::preset(Preset::Fast);
    cfg.train.steps = PER_SCENE_STEPS;
    let mut tr = Trainer::new(cfg);
    let canonical = canonical_view(&data_dir, car).unwrap();
    let source = FitSource::Image { image: canonical.clone(), pose_deg: 0.0, symmetry: true, rig: split.rig.clone() };
    fit(&mut tr, &source, &dir.join("fit"), 1000, &mut Silent).unwrap();
    let truth = eval_views(&data_dir, car).unwrap();
    let per_scene = nerf::eval::evaluate(&tr.model, &truth, Some(&canonical), &[0.0, 180.0]);
    println!(
        "{car}: prior novel IoU {:.3} ({:.2} dB), per-scene {:.3} ({:.2} dB); width ratios {:.2} vs {:.2} (truth {:.2})",
        prior.novel_iou, prior.novel_psnr, per_scene.novel_iou, per_scene.novel_psnr, prior.width_ratio,
        per_scene.width_ratio, prior.true_width_ratio
    );
    assert!(
        prior.novel_iou > per_scene.novel_iou + MARGIN,
        "prior {:.3} vs per-scene {:.3}",
        prior.novel_iou,
        per_scene.novel_iou
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

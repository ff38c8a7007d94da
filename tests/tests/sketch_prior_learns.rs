//! A short sketch-prior training (29 cars' sketches, as `svrf prior train
//! --input sketch` runs it) already beats the per-scene pixel fit on a quick
//! drawing's front-view width: one view leaves depth free, so the per-scene
//! fit of the drawing's silhouette (canonical + mirrored, 150 steps) is as
//! wide from the front as from the side, while cars are about half as wide.

use nerf::config::{FitConfig, Preset};
use nerf::fit::{fit, FitSource};
use nerf::prior::data::{PriorData, Subset};
use nerf::prior::drawing::Drawing;
use nerf::prior::sketch::InputStyle;
use nerf::prior::train::PriorTrainer;
use nerf::prior::{Conditioning, PriorConfig, PriorTrainConfig};
use nerf::run::Silent;
use nerf::train::Trainer;
use scene::dataset::cars::{generate, DatasetConfig, Split};
use scene::doodle::Doodle;
use scene::sketch::SketchStyle;
use std::path::Path;
use svrf::fit::drawing::{drawing_fit, width_ratio};

/// The prior is trained on the learning-rate schedule of a 500-step run, stopped after 300 steps
/// to keep the test short. Measured on a 2-core Zen 1 VM: the prior 0.70 at step 300
/// (0.84 at 200, 0.70 at 500); a schedule that ends at step 300 anneals too soon (0.88). The
/// per-scene fit's ratio is 1.00 after 150 steps and 1.07 after 300 (its silhouette is as wide
/// from the front as from the side however long it runs), so the test fits the 150 steps whose
/// ratio is the harder bar. The prior must be this much below
/// the per-scene fit:
const SCHEDULE: u64 = 500;
const STEPS: u64 = 300;
const MARGIN: f64 = 0.2;
/// Steps of the per-scene fit (see above).
const PER_SCENE_STEPS: u64 = 150;

#[test]
fn a_short_sketch_prior_beats_the_per_scene_fit_on_a_drawings_front_width() {
    autodiff::set_threads_to_cores();
    let dir = std::env::temp_dir().join(format!("svrf-sketch-prior-learns-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let data_dir = dir.join("cars");
    let sketch = SketchStyle { fills: true, ..SketchStyle::default() };
    let cfg =
        DatasetConfig { cars: 30, held_out: 1, views: 6, seed: 0, sketch: Some(sketch), ..DatasetConfig::default() };
    generate(&data_dir, &cfg, |_, _| {}).unwrap();
    let rig = Split::load(&data_dir).unwrap().rig;
    let data = PriorData::train_cars_as(&data_dir, Subset::default(), InputStyle::Sketch).unwrap();
    let config = PriorConfig { input: InputStyle::Sketch, ..PriorConfig::fast(Conditioning::Pixel) };
    let train = PriorTrainConfig { steps: SCHEDULE, ..PriorTrainConfig::default() };
    let mut t = PriorTrainer::new(config, train, &data).unwrap();
    for _ in 0..STEPS {
        t.step(&data).unwrap();
    }
    // A drawing the renderer did not make, read and placed as `svrf fit` does.
    let seed = 1;
    let drawing = Drawing::of(&Doodle::random(seed).draw(seed), Path::new("doodle.png")).unwrap();
    let file = dir.join("prior-sketch.safetensors");
    t.save_prior(&file).unwrap();
    let (prior_fit, _, input) = drawing_fit(&file, &drawing, 0.0, None).unwrap();
    let prior = width_ratio(&prior_fit);
    // The per-scene fit of the drawing's silhouette, in neutral grey.
    let mut target = input.silhouette.clone();
    target.data.iter_mut().for_each(|p| *p = [0.75 * p[3], 0.75 * p[3], 0.75 * p[3], p[3]]);
    let mut cfg = FitConfig::preset(Preset::Fast);
    cfg.train.steps = PER_SCENE_STEPS;
    let mut tr = Trainer::new(cfg);
    let source = FitSource::Image { image: target, pose_deg: 0.0, symmetry: true, rig: rig.clone() };
    fit(&mut tr, &source, &dir.join("fit"), 1000, &mut Silent).unwrap();
    let per_scene = width_ratio(&tr.model);
    println!("front/side width: sketch prior ({STEPS} steps) {prior:.2}, per-scene fit {per_scene:.2}");
    assert!(prior.is_finite() && per_scene.is_finite(), "both render a car");
    assert!(prior < per_scene - MARGIN, "sketch prior {prior:.2} vs per-scene {per_scene:.2}");
    std::fs::remove_dir_all(&dir).unwrap();
}

//! The priors that ship in `models/`: each loads, is at most 20 MB, has a
//! card naming its data, turns one view of a car it never saw into a car
//! from every angle (far above what a prior that learned nothing scores),
//! and replaying its settings reproduces its logged losses. The priors in
//! `models/eval/`, which only the held-out evaluation uses (a prior that
//! never saw a van), get the same checks but the replay: they train as
//! `scripts/train-priors.sh` says, with the global prior's settings on other
//! data, and regenerating that data would double the replay's time.

use gan::prior::across_cars::{AcrossCars, AcrossCarsRun};
use geometry::image::Image;
use geometry::rig::{Rig, EVAL_ANGLES};
use nerf::eval::evaluate_with;
use nerf::prior::data::{PriorData, Subset};
use nerf::prior::drawing::Drawing;
use nerf::prior::model::InputView;
use nerf::prior::sketch::{DrawingInput, InputStyle};
use nerf::prior::train::{load_prior, PriorTrainer};
use nerf::run::Steps;
use scene::dataset::cars::{
    dataset_scene, dataset_sketch, draw_canonical_sketch, generate, render_view, DatasetConfig,
};
use scene::procedural;
use scene::render::PreparedMesh;
use std::path::{Path, PathBuf};

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

/// Every `models/*.safetensors`.
fn shipped() -> Vec<PathBuf> {
    priors_in(&models())
}

/// Every `*.safetensors` in `dir`, sorted.
fn priors_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e} (it ships with the repo)", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "safetensors"))
        .collect();
    v.sort();
    v
}

/// The shipped priors less byte-identical copies (`prior.safetensors` is
/// `prior-global.safetensors`, its card says): a copy's card and loss log
/// must match its original's, and then its evaluation and replay would only
/// repeat the original's.
fn distinct_shipped() -> Vec<PathBuf> {
    let mut seen: Vec<(Vec<u8>, PathBuf)> = Vec::new();
    for path in shipped() {
        let bytes = std::fs::read(&path).unwrap();
        match seen.iter().find(|(b, _)| *b == bytes) {
            Some((_, original)) => {
                let log = |p: &Path| std::fs::read_to_string(p.with_extension("losses.csv")).ok();
                assert_eq!(
                    log(&path),
                    log(original),
                    "{} copies {} but not its loss log",
                    path.display(),
                    original.display()
                );
                let card = std::fs::read_to_string(path.with_extension("md")).unwrap();
                let name = original.file_name().unwrap().to_string_lossy();
                assert!(
                    card.contains(&format!("a copy of `{name}`")),
                    "{}: its card does not name {name}",
                    path.display()
                );
            }
            None => seen.push((bytes, path)),
        }
    }
    seen.into_iter().map(|(_, p)| p).collect()
}

#[test]
fn every_shipped_prior_loads_has_a_card_and_sees_a_car_it_never_trained_on() {
    autodiff::set_threads_to_cores();
    assert!(shipped().iter().any(|p| p.ends_with("prior.safetensors")), "the default prior ships");
    for path in distinct_shipped().into_iter().chain(priors_in(&models().join("eval"))) {
        let bytes = std::fs::metadata(&path).unwrap().len();
        assert!(bytes <= 20 << 20, "{}: {bytes} bytes", path.display());
        let (model, meta) = load_prior(&path).unwrap_or_else(|e| panic!("{e}"));
        let card = std::fs::read_to_string(path.with_extension("md")).expect("a model card beside the prior");
        assert!(
            card.contains(&format!("{} train cars: {}", meta.cars.len(), meta.cars.join(", "))),
            "{}",
            path.display()
        );
        assert!(card.contains("Commit:") && card.contains("Command:"), "{}", path.display());
        // The first car after the last train car: the same seed, an index no train car has.
        let index = 1 + meta.cars.iter().map(|n| car_index(n)).max().expect("a prior has train cars");
        let mesh = procedural::car(meta.dataset_seed, index).1;
        assert!(!meta.cars.contains(&mesh.name), "{} trained on {}", path.display(), mesh.name);
        let scene = PreparedMesh::new(mesh).unwrap();
        let rig = Rig::default();
        let view = |deg: f32| render_view(&rig, &scene, deg, &dataset_scene(), String::new()).0;
        let truth: Vec<_> = EVAL_ANGLES.iter().map(|&a| (rig.camera(a), view(a).image.unwrap())).collect();
        // A sketch prior sees the car's canonical sketch, read as a drawing, as `svrf dataset --sketch` draws it.
        let image = match meta.config.input {
            InputStyle::Photo => truth[0].1.clone(),
            InputStyle::Sketch => {
                let sketch = draw_canonical_sketch(&rig, &scene, &dataset_sketch(meta.dataset_seed), &dataset_scene());
                let drawing = Drawing::of(&sketch.0.image.unwrap(), Path::new("canonical-sketch")).unwrap();
                DrawingInput::new(&drawing, rig.out_size, None).image
            }
        };
        let input = InputView { camera: rig.camera(0.0), image };
        let e = evaluate_with(&|cam| model.render(&input, cam).image, &truth, Some(&input.image), &[0.0, 180.0]);
        let blank = evaluate_with(&|_| Image::new(32, 32), &truth, None, &[0.0, 180.0]);
        println!(
            "{}: novel {:.2} dB (blank {:.2}), IoU {:.3}",
            path.display(),
            e.novel_psnr,
            blank.novel_psnr,
            e.novel_iou
        );
        // The CS236 variant's pixel loss sees only canonical views: its card measures a mean
        // novel IoU of 0.711 and canonical 19.6 dB, below the pixel-loss priors' 0.87-0.90 and 27-31 dB.
        let cs236 = meta.train.adversarial.is_some();
        let (min_iou, canonical_margin) = if cs236 { (0.70, 6.0) } else { (0.75, 8.0) };
        assert!(e.novel_iou > min_iou, "{}: novel IoU {:.3} (a blank render: 0)", path.display(), e.novel_iou);
        assert!(
            e.novel_psnr > blank.novel_psnr + 3.0,
            "{}: novel {:.2} dB vs blank {:.2} dB",
            path.display(),
            e.novel_psnr,
            blank.novel_psnr
        );
        // The global prior re-renders its input at 24.5 dB on this car (its card), a blank render at ~12 dB.
        assert!(
            e.canonical_psnr > blank.canonical_psnr + canonical_margin,
            "{}: canonical {:.2} dB vs blank {:.2} dB",
            path.display(),
            e.canonical_psnr,
            blank.canonical_psnr
        );
    }
}

/// The index `k` of the procedural car named `carKKKK-kind`.
fn car_index(name: &str) -> usize {
    name.strip_prefix("car")
        .and_then(|s| s.split('-').next())
        .and_then(|k| k.parse().ok())
        .unwrap_or_else(|| panic!("{name}: not a procedural car's name"))
}

/// Steps each replay compares. 50 steps of the four distinct priors matched
/// every loss of their logs exactly, and so did 25; these 10 do too. Most
/// of the test's time is rendering the 327-car dataset again.
const REPLAY_STEPS: usize = 10;

/// The first `steps` pixel losses of training the prior `meta` describes on `data`.
fn replay(meta: &nerf::prior::train::PriorMeta, data: &PriorData, steps: usize) -> Vec<f32> {
    let mut t = PriorTrainer::new(meta.config.clone(), meta.train.clone(), data).unwrap();
    // The CS236 variant steps with its discriminator, its pixel loss on the canonical views.
    let pixel = data.canonical_only();
    let mut cs236 = meta.train.adversarial.clone().map(|a| AcrossCars::new(a, data, meta.train.seed).unwrap());
    (0..steps)
        .map(|_| match cs236.as_mut() {
            Some(d) => AcrossCarsRun { trainer: &mut t, cs236: d, pixel: &pixel }.step().unwrap().0.loss,
            None => t.step(data).unwrap().loss,
        })
        .collect()
}

/// `svrf prior train` with a card's settings reproduces the first
/// [`REPLAY_STEPS`] logged losses to 1e-4 relative (in practice exactly:
/// the largest difference measured is 0): the dataset is regenerated from its settings in
/// `scripts/train-priors.sh` (327 cars, 10 held out, 6 views, seed 0) and its
/// train cars must be exactly the card's.
///
/// The logs were written by the reference kernels (`autodiff::kernels`),
/// so the replay selects them. The fast kernels change rounding, which 50
/// steps amplify (to 2e-4 for the global prior, 5 % for the adversarial
/// CS236 prior), so under them only the first step, before any update, is
/// compared (to 1e-5). The switch is process-wide, so the replay holds it
/// exclusively (`svrf_tests::with_reference_kernels`): the pinned tests,
/// whose bits need the default kernels, wait for it; the tests that check
/// thresholds do not mind which kernels they get.
#[test]
fn replaying_a_shipped_prior_reproduces_its_first_logged_losses() {
    autodiff::set_threads_to_cores();
    let clock = std::time::Instant::now();
    let dir = std::env::temp_dir().join(format!("svrf-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    generate(
        &dir,
        &DatasetConfig {
            cars: 327,
            held_out: 10,
            views: 6,
            seed: 0,
            sketch: Some(dataset_sketch(0)),
            ..DatasetConfig::default()
        },
        |_, _| {},
    )
    .unwrap();
    // The sketch prior's data: the same cars and renders, its inputs the canonical sketches
    // (`scripts/train-sketch-prior.sh`).
    let photo = PriorData::train_cars(&dir, Subset::default()).unwrap();
    let sketch = PriorData::train_cars_as(&dir, Subset::default(), InputStyle::Sketch).unwrap();
    eprintln!("the 327-car dataset rendered and read in {:.1} s", clock.elapsed().as_secs_f64());
    let mut replayed = 0;
    for path in distinct_shipped() {
        let log = path.with_extension("losses.csv");
        let Ok(text) = std::fs::read_to_string(&log) else { continue };
        let (_, meta) = load_prior(&path).unwrap();
        let data = match meta.config.input {
            InputStyle::Photo => &photo,
            InputStyle::Sketch => &sketch,
        };
        assert_eq!(data.names(), meta.cars, "{}: the regenerated train cars are not the card's", path.display());
        let logged: Vec<f32> =
            text.lines().skip(1).take(REPLAY_STEPS).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect();
        let first = {
            let _default = svrf_tests::default_kernels();
            replay(&meta, data, 1)[0]
        };
        assert!(
            ((first - logged[0]) / logged[0]).abs() < 1e-5,
            "{}: first step {first} vs {}",
            path.display(),
            logged[0]
        );
        let losses = svrf_tests::with_reference_kernels(|| replay(&meta, data, logged.len()));
        let mut worst = 0.0f32;
        for (k, (got, want)) in losses.iter().zip(&logged).enumerate() {
            worst = worst.max(((got - want) / want).abs());
            assert!(((got - want) / want).abs() < 1e-4, "{} step {}: {got} vs logged {want}", path.display(), k + 1);
        }
        eprintln!(
            "{}: largest relative difference from the log over {} steps {worst:e} ({:.1} s in)",
            path.display(),
            logged.len(),
            clock.elapsed().as_secs_f64()
        );
        replayed += 1;
    }
    assert!(replayed >= 1, "no shipped prior has a loss log");
    std::fs::remove_dir_all(&dir).unwrap();
}

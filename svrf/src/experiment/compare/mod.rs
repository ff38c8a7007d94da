//! `svrf experiment compare`: every way svrf turns one view into a car, on
//! the same held-out cars, with the same metrics over the same unseen angles
//! (45°, 90°, 225°, 270°; 0° is the input and 180° its mirror, which the
//! symmetric fits supervise).
//!
//! Methods: `pixel` (the paper's (a)), `adversarial` (the paper's (b)), and
//! the shipped priors feed-forward (`prior-global-feedforward`,
//! `prior-pixel-feedforward`). It refuses a held-out car that a prior in use
//! trained on. Writes `summary.json` (mean and std over cars × seeds),
//! `report.md`, and per car a grid (one row per method, plus the truth).

use super::paper::{adversarial_run, pixel_run, AdvRunInputs};
use super::PaperConfig;
use crate::error::{ExperimentError, Result};
use crate::experiment::paper_report::{evaluate_run, RunResult, Target};
use crate::output::{create_dir, upscale, write};
use baselines::Baselines;
use gan::config::AdvConfig;
use gan::prior::finetune::AdversarialFineTune;
use gan::reals::real_views;
use geometry::image::Image;
use geometry::rig::EVAL_ANGLES;
use nerf::prior::drawing::Drawing;
use nerf::prior::fitted::PriorFit;
use nerf::prior::sketch::{DrawingInput, InputStyle};
use nerf::prior::train::{load_prior, PriorMeta};
use nerf::render::Render as _;
use nerf::run::Progress;
use scene::dataset::cars::{canonical_sketch, input_view, DatasetConfig, Split};
use scene::import::Front;
use std::path::{Path, PathBuf};
use std::time::Instant;
use summary::report;
pub use summary::{CompareSummary, MethodSummary, Scores};

mod baselines;
mod summary;

/// A row of the comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Method {
    Pixel,
    Adversarial,
    PriorGlobalFeedforward,
    PriorPixelFeedforward,
    /// The CS236 variant (canonical pixel loss + adversarial across cars), feed-forward.
    PriorCs236,
    PriorFinetune,
    /// `prior-finetune` with the conditional adversarial loss (`gan::prior::finetune`).
    PriorFinetuneAdversarial,
    /// Baseline: the default prior given another test car's input at the same pose.
    ShuffledInput,
    /// Baseline: the training car whose view at the input pose is nearest the input.
    NearestTrainCar,
    /// Baseline: the per-pixel mean of the training cars' views.
    MeanCar,
}

impl Method {
    /// The name in `summary.json` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Pixel => "pixel",
            Method::Adversarial => "adversarial",
            Method::PriorGlobalFeedforward => "prior-global-feedforward",
            Method::PriorPixelFeedforward => "prior-pixel-feedforward",
            Method::PriorCs236 => "prior-cs236",
            Method::PriorFinetune => "prior-finetune",
            Method::PriorFinetuneAdversarial => "prior-finetune-adversarial",
            Method::ShuffledInput => "shuffled-input",
            Method::NearestTrainCar => "nearest-train-car",
            Method::MeanCar => "mean-car",
        }
    }

    /// A baseline that a prior must beat to show it reads its input.
    pub fn is_baseline(self) -> bool {
        matches!(self, Method::ShuffledInput | Method::NearestTrainCar | Method::MeanCar)
    }

    /// The three baselines.
    pub const BASELINES: [Method; 3] = [Method::ShuffledInput, Method::NearestTrainCar, Method::MeanCar];

    /// Every method, in report order.
    pub const ALL: [Method; 10] = [
        Method::Pixel,
        Method::Adversarial,
        Method::PriorGlobalFeedforward,
        Method::PriorPixelFeedforward,
        Method::PriorCs236,
        Method::PriorFinetune,
        Method::PriorFinetuneAdversarial,
        Method::ShuffledInput,
        Method::NearestTrainCar,
        Method::MeanCar,
    ];
}

/// What `svrf experiment compare` was asked.
#[derive(Clone, Debug)]
pub struct CompareConfig {
    /// Cars, dataset, steps and the adversarial settings of the per-scene rows.
    pub paper: PaperConfig,
    pub seeds: usize,
    pub methods: Vec<Method>,
    pub prior_global: PathBuf,
    pub prior_pixel: PathBuf,
    /// The CS236 variant's prior.
    pub prior_cs236: PathBuf,
    /// The prior `prior-finetune` starts from (the default prior).
    pub prior_finetune: PathBuf,
    pub finetune: nerf::prior::finetune::FineTuneConfig,
    /// Evaluate on these meshes (OBJ/glTF/GLB), rendered and normalised like
    /// our cars, in place of the procedural held-out cars.
    pub meshes: Vec<PathBuf>,
    /// Where the meshes' front points.
    pub front: Front,
    /// The input view's ring angle: 0° is the canonical view; other angles
    /// (the paper's future work 2) are for the prior methods, and read the
    /// dataset's `inputs/` views.
    pub input_pose: f32,
    /// Photo-style inputs (the canonical render), or each car's canonical
    /// sketch (`svrf dataset --sketch`), read as drawn, for the prior rows;
    /// every prior row then uses `prior_sketch`.
    pub input: InputStyle,
    pub prior_sketch: PathBuf,
}

/// The per-scene rows' settings in the comparison (ours; the CLI's flags
/// override them): the fast preset, (a) 500 pixel steps, (b) 150 steps at a
/// batch of 8. Per-scene novel views stop improving within a few hundred
/// steps (the discriminator findings' (a′) at 200 steps is within 0.2 dB of (a) at 2000,
/// `docs/results/adversarial-science`), and these settings keep `--cars 10`
/// with every row inside the 75-minute budget on 2 cores.
pub fn paper_defaults() -> PaperConfig {
    let adv = AdvConfig { batch: 8, ..AdvConfig::default() };
    PaperConfig { pixel_steps: 500, adv_steps: 150, adv, out: PathBuf::from("out/compare"), ..PaperConfig::default() }
}

/// Refuses a held-out car that a prior trained on (same dataset seed and car).
pub fn check_no_leak(prior: &Path, meta: &PriorMeta, split: &Split, cars: &[String]) -> Result<()> {
    if meta.dataset_seed != split.seed {
        return Ok(());
    }
    match cars.iter().find(|c| meta.cars.contains(c)) {
        Some(car) => Err(ExperimentError::Config(format!(
            "held-out car {car}: the prior {} trained on it (dataset seed {}); evaluate on cars it never saw",
            prior.display(),
            meta.dataset_seed
        ))),
        None => Ok(()),
    }
}

/// The extra input poses the held-out cars need.
fn input_poses(c: &CompareConfig) -> Vec<f32> {
    if c.input_pose == 0.0 {
        Vec::new()
    } else {
        vec![c.input_pose]
    }
}

/// The procedural dataset: the given one, or one regenerated from the
/// priors' card (same seed and car count, so its held-out cars are the ones
/// no prior saw).
fn dataset(c: &CompareConfig, metas: &[(PathBuf, PriorMeta)], progress: &mut dyn Progress) -> Result<PathBuf> {
    if let Some(d) = &c.paper.dataset {
        return Ok(d.clone());
    }
    let Some((_, meta)) = metas.first() else { return super::paper::dataset(&c.paper, progress) };
    let dir = c.paper.out.join("cars");
    let cfg = DatasetConfig {
        cars: meta.cars.len() + c.paper.cars,
        held_out: c.paper.cars,
        seed: meta.dataset_seed,
        input_poses: input_poses(c),
        sketch: (c.input == InputStyle::Sketch).then(|| scene::dataset::cars::dataset_sketch(meta.dataset_seed)),
        ..DatasetConfig::default()
    };
    super::paper::generate_once(&dir, &cfg, progress)?;
    Ok(dir)
}

/// The cars evaluated on: the `--meshes`, rendered into `OUT/meshes` (all
/// held out), or the procedural dataset's held-out cars.
fn eval_dataset(c: &CompareConfig, metas: &[(PathBuf, PriorMeta)], progress: &mut dyn Progress) -> Result<PathBuf> {
    if c.meshes.is_empty() {
        return dataset(c, metas, progress);
    }
    let dir = c.paper.out.join("meshes");
    let cfg = DatasetConfig {
        cars: 0,
        meshes: c.meshes.clone(),
        front: c.front,
        held_out: c.meshes.len(),
        input_poses: input_poses(c),
        ..DatasetConfig::default()
    };
    super::paper::generate_once(&dir, &cfg, progress)?;
    Ok(dir)
}

/// A held-out car's canonical sketch read as drawn, as a sketch prior's input.
fn sketch_input(data: &Path, car: &str, rig: &geometry::rig::Rig) -> Result<DrawingInput> {
    let path = data.join(car).join("canonical-sketch").join("canonical.png");
    let page = canonical_sketch(data, car).map_err(|e| {
        ExperimentError::Config(format!("{e} (--input sketch needs a dataset made with `svrf dataset --sketch`)"))
    })?;
    let drawing = Drawing::of(&page, &path)?;
    Ok(DrawingInput::new(&drawing, rig.out_size, None))
}

/// Runs the comparison.
pub fn run_compare(c: &CompareConfig, progress: &mut dyn Progress) -> Result<CompareSummary> {
    let a = &c.paper;
    if a.cars == 0 || c.seeds == 0 || c.methods.is_empty() {
        return Err(ExperimentError::Config("--cars, --seeds and --methods must not be empty".into()));
    }
    create_dir(&a.out)?;
    let sketch = c.input == InputStyle::Sketch;
    if sketch && c.methods.iter().any(|m| !matches!(m, Method::PriorPixelFeedforward | Method::PriorFinetune)) {
        return Err(ExperimentError::Config(
            "--input sketch runs the sketch prior's rows only: --methods prior-pixel-feedforward,prior-finetune".into(),
        ));
    }
    let priors: Vec<(Method, &PathBuf)> = c
        .methods
        .iter()
        .filter_map(|m| match m {
            _ if sketch => Some((*m, &c.prior_sketch)),
            Method::PriorGlobalFeedforward => Some((*m, &c.prior_global)),
            Method::PriorPixelFeedforward => Some((*m, &c.prior_pixel)),
            Method::PriorCs236 => Some((*m, &c.prior_cs236)),
            Method::PriorFinetune | Method::PriorFinetuneAdversarial => Some((*m, &c.prior_finetune)),
            _ => None,
        })
        .collect();
    let metas = priors
        .iter()
        .map(|(_, p)| Ok(((*p).clone(), load_prior(p).map_err(|e| ExperimentError::Config(e.to_string()))?.1)))
        .collect::<Result<Vec<_>>>()?;
    let per_scene = c.methods.iter().any(|m| matches!(m, Method::Pixel | Method::Adversarial));
    if !c.input_pose.is_finite() || (c.input_pose != 0.0 && per_scene) {
        return Err(ExperimentError::Config(format!(
            "--input-pose {}: the per-scene methods (pixel, adversarial) fit the canonical view at 0°; \
             other input poses are for the prior methods",
            c.input_pose
        )));
    }
    let data = eval_dataset(c, &metas, progress)?;
    let split = Split::load(&data)?;
    if split.held_out.len() < a.cars {
        return Err(ExperimentError::Config(format!(
            "{}: only {} held-out cars, --cars asks for {}",
            data.display(),
            split.held_out.len(),
            a.cars
        )));
    }
    let cars: Vec<String> = split.held_out.iter().take(a.cars).cloned().collect();
    for (p, m) in &metas {
        check_no_leak(p, m, &split, &cars)?;
    }
    let adv_cfg = AdvConfig { rig: split.rig.clone(), ..a.adv.clone() };
    // The discriminator's reals are procedural train cars, also when evaluating on meshes.
    let adversarial = [Method::Adversarial, Method::PriorFinetuneAdversarial];
    let reals = if c.methods.iter().any(|m| adversarial.contains(m)) {
        real_views(&if c.meshes.is_empty() { data.clone() } else { dataset(c, &metas, progress)? })?
    } else {
        Vec::new()
    };
    let mut rows: Vec<(Method, Vec<Scores>)> = c.methods.iter().map(|m| (*m, Vec::new())).collect();
    let baselines = Baselines::new(c, &split, &cars, &data)?;
    for (k, name) in cars.iter().enumerate() {
        let t = Target::load(&data, name, &split.rig)?;
        let drawing = if sketch { Some(sketch_input(&data, name, &split.rig)?) } else { None };
        let input = match &drawing {
            Some(d) => d.image.clone(),
            None => input_view(&data, name, c.input_pose)?,
        };
        let mut tiles: Vec<Image> = t.truth.iter().map(|(_, i)| upscale(&i.over([0.0; 3]), 4)).collect();
        for (method, results) in rows.iter_mut() {
            for s in 0..c.seeds {
                let seed = a.seed + k as u64 + 1000 * s as u64;
                let dir = a.out.join(name).join(format!("{}-s{s}", method.name()));
                let label = format!("car {}/{} ({name}) {}", k + 1, a.cars, method.name());
                let run =
                    MethodRun { target: &t, input: &input, drawing: drawing.as_ref(), dir: &dir, seed, label: &label };
                let r = match &baselines {
                    Some(b) if method.is_baseline() => b.run(*method, k, &run)?,
                    _ => run_method(c, *method, &run, &adv_cfg, &reals, progress)?,
                };
                if s == 0 {
                    let row = image_row(&dir)?;
                    tiles.extend(row);
                }
                results.push(Scores::of(&r));
            }
        }
        Image::grid(&tiles, EVAL_ANGLES.len()).save_png(&a.out.join(name).join("grid.png"))?;
    }
    let summary = CompareSummary::new(c, &rows);
    write(&a.out.join("summary.json"), serde_json::to_string_pretty(&summary).expect("serialisable").as_bytes())?;
    write(&a.out.join("report.md"), report(c, &cars, &summary)?.as_bytes())?;
    crate::report::html::write_report_html(&a.out, "svrf experiment compare")?;
    Ok(summary)
}

/// The Fig. 8 row a run wrote (`views.png`, first row), as tiles.
fn image_row(dir: &Path) -> Result<Vec<Image>> {
    let img = Image::load(&dir.join("views.png"))?;
    let w = img.width / EVAL_ANGLES.len() as u32;
    Ok((0..EVAL_ANGLES.len() as u32)
        .map(|k| {
            let mut t = Image::new(w, w);
            for y in 0..w {
                for x in 0..w {
                    t.data[(y * w + x) as usize] = img.at(k * w + x, y);
                }
            }
            t
        })
        .collect())
}

/// One run of one method on one car.
struct MethodRun<'a> {
    target: &'a Target,
    /// The input view, at `CompareConfig::input_pose`.
    input: &'a Image,
    /// With sketch inputs: the drawing (its silhouette is what fine-tuning fits).
    drawing: Option<&'a DrawingInput>,
    dir: &'a Path,
    seed: u64,
    label: &'a str,
}

fn run_method(
    c: &CompareConfig,
    m: Method,
    run: &MethodRun,
    adv_cfg: &AdvConfig,
    reals: &[gan::reals::RealView],
    progress: &mut dyn Progress,
) -> Result<RunResult> {
    let a = &c.paper;
    let MethodRun { target: t, input, drawing, dir, seed, label } = *run;
    match m {
        Method::ShuffledInput | Method::NearestTrainCar | Method::MeanCar => {
            unreachable!("baselines run in Baselines::run")
        }
        Method::Pixel => Ok(pixel_run(a, a.pixel_steps, t, dir, seed, label, progress)?.1),
        Method::Adversarial => {
            let inputs = AdvRunInputs { cfg: adv_cfg, target: t, reals, init: None, seed };
            Ok(adversarial_run(a, &inputs, dir, label, progress)?.1)
        }
        Method::PriorGlobalFeedforward
        | Method::PriorPixelFeedforward
        | Method::PriorCs236
        | Method::PriorFinetune
        | Method::PriorFinetuneAdversarial => {
            let path = match m {
                _ if c.input == InputStyle::Sketch => &c.prior_sketch,
                Method::PriorGlobalFeedforward => &c.prior_global,
                Method::PriorPixelFeedforward => &c.prior_pixel,
                Method::PriorCs236 => &c.prior_cs236,
                _ => &c.prior_finetune,
            };
            create_dir(dir)?;
            let t0 = Instant::now();
            let (model, meta) = load_prior(path)?;
            let mut fit = PriorFit::new(model, meta, input.clone(), c.input_pose, &t.rig)?;
            let fine = [Method::PriorFinetune, Method::PriorFinetuneAdversarial];
            if fine.contains(&m) {
                if nerf::run::finished(dir) {
                    fit = PriorFit::load(dir)?;
                } else {
                    progress.note(&format!("{label}: fine-tuning {} on the input", path.display()));
                    let ft = nerf::prior::finetune::FineTuneConfig { seed, ..c.finetune.clone() };
                    let mut adv = (m == Method::PriorFinetuneAdversarial)
                        .then(|| {
                            let cfg = nerf::prior::AdversarialPrior::default();
                            AdversarialFineTune::new(cfg, 4, reals, input, c.input_pose, &t.rig, seed)
                        })
                        .transpose()?;
                    if let Some(d) = drawing {
                        fit.target = Some(d.fine_tune_target(&fit.render(&fit.input.camera).image));
                    }
                    let extra = adv.as_mut().map(|a| a as &mut dyn nerf::prior::finetune::FineTuneTerm);
                    nerf::prior::finetune::fine_tune_with(&mut fit, &t.rig, &ft, extra)?;
                }
            }
            fit.save(dir)?;
            let seconds = match std::fs::read_to_string(dir.join("seconds.txt")) {
                Ok(s) if fine.contains(&m) => s.trim().parse().unwrap_or(f64::NAN),
                _ => t0.elapsed().as_secs_f64(),
            };
            write(&dir.join("seconds.txt"), seconds.to_string().as_bytes())?;
            write(&dir.join("done"), b"")?;
            // 180° is not supervised here, but is kept out of the novel means as for every method.
            evaluate_run(m.name(), dir, &fit, t, &[0.0, 180.0], seconds, 0)
        }
    }
}

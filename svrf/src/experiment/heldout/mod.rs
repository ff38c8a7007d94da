//! The held-out evaluation (`svrf experiment compare --set …`): the shipped
//! priors against three baselines a lazy prior cannot beat, on test sets
//! reported each on its own ([`sets`]), from inputs at any pose.
//!
//! * Truth: at every evaluation angle the car alone on black (its alpha),
//!   rendered as the dataset renders; novel means cover the angles that are
//!   neither the input's azimuth nor its mirror (Sec. 2.8).
//! * Width: `geometry::metrics::width_ratio` through framing cameras.
//! * Baselines ([`fleet`], all ours): `shuffled-input` is the default prior
//!   given the next test car's input at the same pose; `nearest-train-car`
//!   renders the training car whose view at the input pose is nearest the
//!   input (masked L2); `mean-car` is the per-pixel mean of the training
//!   cars' views.

pub mod fleet;
mod report;
pub mod sets;

use super::compare::{Method, MethodSummary, Scores};
use crate::error::{ExperimentError, Result};
use crate::output::{create_dir, write};
use fleet::{Fleet, ViewSpec};
use geometry::camera::Camera;
use geometry::image::Image;
use geometry::rig::{mirror_pose, ring_angle, Rig, EVAL_ANGLES, WIDTH_ANGLES, WIDTH_SIZE};
use nerf::eval::{evaluate_with, Evaluation};
use nerf::prior::fitted::PriorFit;
use nerf::prior::model::{InputView, PriorModel};
use nerf::prior::train::{load_prior, PriorMeta};
use nerf::render::Render as _;
use nerf::run::Progress;
use scene::dataset::cars::dataset_scene;
use scene::render::PreparedMesh;
use serde::Serialize;
use sets::{set_cars, SetCar, SetConfig, SetKind};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

pub use report::{HeldOutSummary, PoseRows, Targets};

/// The rows the held-out evaluation runs unless asked: the feed-forward
/// priors and the baselines.
pub const DEFAULT_METHODS: [Method; 6] = [
    Method::PriorGlobalFeedforward,
    Method::PriorPixelFeedforward,
    Method::PriorCs236,
    Method::ShuffledInput,
    Method::NearestTrainCar,
    Method::MeanCar,
];

/// An input pose: azimuth on the ring and elevation above it, degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pose {
    pub azimuth_deg: f32,
    pub elevation_deg: f32,
}

impl Pose {
    /// The canonical side view.
    pub const CANONICAL: Pose = Pose { azimuth_deg: 0.0, elevation_deg: 0.0 };

    /// The input poses of the pose sweep (ours): azimuths 0°, 30°, 60°, 90°,
    /// 135° and 180° at elevations 0°, 15° and 30°.
    pub fn sweep() -> Vec<Pose> {
        let mut poses = Vec::new();
        for elevation_deg in [0.0, 15.0, 30.0] {
            for azimuth_deg in [0.0, 30.0, 60.0, 90.0, 135.0, 180.0] {
                poses.push(Pose { azimuth_deg, elevation_deg });
            }
        }
        poses
    }

    /// The evaluation angles a fit from this pose saw: its azimuth and its
    /// mirror (kept out of the novel means).
    pub fn seen(self) -> Vec<f32> {
        let a = self.azimuth_deg.rem_euclid(360.0);
        EVAL_ANGLES.iter().copied().filter(|&e| angle_gap(e, a) < 0.5 || angle_gap(e, mirror_pose(a)) < 0.5).collect()
    }
}

fn angle_gap(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// The priors the rows use.
#[derive(Clone, Debug)]
pub struct PriorPaths {
    pub global: PathBuf,
    pub pixel: PathBuf,
    pub cs236: PathBuf,
    /// The default prior: `prior-finetune` starts from it, `shuffled-input`
    /// runs it, and its training cars are the baselines' fleet.
    pub default: PathBuf,
}

/// What the held-out evaluation was asked.
#[derive(Clone, Debug)]
pub struct HeldOutConfig {
    pub set: SetConfig,
    pub poses: Vec<Pose>,
    pub methods: Vec<Method>,
    pub priors: PriorPaths,
    pub finetune: nerf::prior::finetune::FineTuneConfig,
    pub out: PathBuf,
    /// The command line, for the result's provenance.
    pub command: String,
}

/// A test car ready to evaluate: its scene, truth and distance to the fleet.
struct EvalCar {
    name: String,
    group: String,
    scene: PreparedMesh,
    truth: Vec<(Camera, Image)>,
    width: Vec<Image>,
    /// The nearest training car and its mean silhouette IoU over the
    /// evaluation angles.
    nearest: (String, f64),
}

/// The per-car record of `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct CarRecord {
    pub name: String,
    /// The car's kind, or a mesh's model family.
    pub group: String,
    pub nearest_train_car: String,
    /// Mean silhouette IoU of the car and its nearest training car over
    /// the evaluation angles (1: a copy of a training car).
    pub nearest_train_iou: f64,
}

fn eval_specs() -> Vec<ViewSpec> {
    EVAL_ANGLES.iter().map(|&azimuth| ViewSpec::Rig { azimuth, elevation: 0.0 }).collect()
}

fn width_specs() -> Vec<ViewSpec> {
    WIDTH_ANGLES.iter().map(|&azimuth| ViewSpec::Framing { azimuth, size: WIDTH_SIZE }).collect()
}

/// The view a camera of the evaluation is: a framing camera (the plain
/// ring camera's field of view) or a rig camera (cropped, narrower).
fn spec_of(cam: &Camera, rig: &Rig) -> ViewSpec {
    let azimuth = ring_angle(cam);
    if (cam.fov_x - rig.render_camera(0.0).fov_x).abs() < 1e-6 {
        return ViewSpec::Framing { azimuth, size: cam.width };
    }
    let p = cam.position();
    ViewSpec::Rig { azimuth, elevation: (p.y / p.length()).asin().to_degrees() }
}

/// Loads a prior, naming the file.
fn prior(path: &std::path::Path) -> Result<(PriorModel, PriorMeta)> {
    load_prior(path).map_err(|e| ExperimentError::from(e).context(format!("loading the prior {}", path.display())))
}

/// Refuses a set car that a prior in use trained on, and a `kinds` set
/// whose kind a prior in use saw.
fn check_held_out(c: &SetConfig, cars: &[SetCar], priors: &[(&std::path::Path, &PriorMeta)]) -> Result<()> {
    for (path, meta) in priors {
        if c.kind == SetKind::Kinds {
            let suffix = format!("-{}", c.held_out_kind.name());
            if let Some(seen) = meta.cars.iter().find(|n| n.ends_with(&suffix)) {
                return Err(ExperimentError::Config(format!(
                    "--set kinds: the prior {} trained on {seen}, a {}; use a prior trained with `svrf dataset --hold-out-kind {}`",
                    path.display(),
                    c.held_out_kind.name(),
                    c.held_out_kind.name()
                )));
            }
        }
        if meta.dataset_seed == c.seed {
            if let Some(car) = cars.iter().find(|car| meta.cars.contains(&car.name)) {
                return Err(ExperimentError::Config(format!(
                    "held-out car {}: the prior {} trained on it",
                    car.name,
                    path.display()
                )));
            }
        }
    }
    Ok(())
}

/// Refuses what the evaluation cannot run.
fn validate(cfg: &HeldOutConfig) -> Result<()> {
    if cfg.methods.is_empty() || cfg.poses.is_empty() {
        return Err(ExperimentError::Config("--methods and --poses must not be empty".into()));
    }
    if let Some(m) =
        cfg.methods.iter().find(|m| matches!(m, Method::Pixel | Method::Adversarial | Method::PriorFinetuneAdversarial))
    {
        return Err(ExperimentError::Config(format!(
            "--set: {} runs only without --set (on the procedural cars, from the canonical view)",
            m.name()
        )));
    }
    if let Some(p) = cfg.poses.iter().find(|p| !(p.azimuth_deg.is_finite() && p.elevation_deg.abs() < 80.0)) {
        return Err(ExperimentError::Config(format!(
            "input pose {p:?}: the azimuth must be finite, the elevation within ±80°"
        )));
    }
    if cfg.methods.contains(&Method::PriorFinetune) && cfg.poses.iter().any(|p| p.elevation_deg != 0.0) {
        return Err(ExperimentError::Config("prior-finetune fits ring inputs only: use elevation 0 with it".into()));
    }
    Ok(())
}

/// Runs the held-out evaluation into `cfg.out`.
pub fn run_heldout(cfg: &HeldOutConfig, progress: &mut dyn Progress) -> Result<HeldOutSummary> {
    run_heldout_on(cfg, None, progress)
}

/// The training fleet of `cfg`'s default prior, built once for several
/// [`run_heldout_on`] runs whose priors trained on the same cars: its
/// renders are most of a short run's time.
pub fn training_fleet(cfg: &HeldOutConfig) -> Result<Fleet> {
    let (_, meta) = prior(&cfg.priors.default)?;
    fleet_of(cfg, &meta)
}

fn fleet_of(cfg: &HeldOutConfig, meta: &PriorMeta) -> Result<Fleet> {
    Fleet::procedural(meta.dataset_seed, &meta.cars, &Rig::with_out_size(meta.image_size as u32))
        .map_err(|e| ExperimentError::Config(format!("{}: {e}", cfg.priors.default.display())))
}

/// [`run_heldout`] on a fleet already built ([`training_fleet`]), or on a
/// new one when `fleet` is `None`. A fleet of other cars is an error.
pub fn run_heldout_on(
    cfg: &HeldOutConfig,
    fleet: Option<&Fleet>,
    progress: &mut dyn Progress,
) -> Result<HeldOutSummary> {
    validate(cfg)?;
    create_dir(&cfg.out)?;
    let (default_model, default_meta) = prior(&cfg.priors.default)?;
    let rig = Rig::with_out_size(default_meta.image_size as u32);
    let mut models: BTreeMap<Method, (PriorModel, PriorMeta)> = BTreeMap::new();
    let mut paths = vec![(cfg.priors.default.as_path(), Method::PriorFinetune)];
    for &m in &cfg.methods {
        let path = match m {
            Method::PriorGlobalFeedforward => &cfg.priors.global,
            Method::PriorPixelFeedforward => &cfg.priors.pixel,
            Method::PriorCs236 => &cfg.priors.cs236,
            _ => continue,
        };
        models.insert(m, prior(path)?);
        paths.push((path.as_path(), m));
    }
    let set = set_cars(&cfg.set)?;
    progress.note(&format!("{} {} set: {} cars", cfg.set.kind.name(), cfg.set.split.name(), set.len()));
    let in_use: Vec<_> = paths
        .iter()
        .map(|&(p, m)| (p, if m == Method::PriorFinetune { &default_meta } else { &models[&m].1 }))
        .collect();
    check_held_out(&cfg.set, &set, &in_use)?;
    progress.note(&format!("the training fleet: {} cars of {}", default_meta.cars.len(), cfg.priors.default.display()));
    let built;
    let fleet = match fleet {
        Some(f) if f.is_of(default_meta.dataset_seed, &default_meta.cars, &rig) => f,
        Some(_) => {
            return Err(ExperimentError::Config(format!(
                "{}: the fleet given is not the cars this prior trained on",
                cfg.priors.default.display()
            )))
        }
        None => {
            built = fleet_of(cfg, &default_meta)?;
            &built
        }
    };
    let cars = prepare_cars(set, &rig, fleet)?;
    let mut poses = Vec::new();
    for &pose in &cfg.poses {
        let run =
            PoseRun { cfg, rig: &rig, fleet, cars: &cars, default: (&default_model, &default_meta), models: &models };
        poses.push(run.rows(pose, progress)?);
    }
    let records = cars
        .iter()
        .map(|c| CarRecord {
            name: c.name.clone(),
            group: c.group.clone(),
            nearest_train_car: c.nearest.0.clone(),
            nearest_train_iou: c.nearest.1,
        })
        .collect();
    let summary = HeldOutSummary::new(cfg, records, poses);
    write(&cfg.out.join("summary.json"), serde_json::to_string_pretty(&summary).expect("serialisable").as_bytes())?;
    write(&cfg.out.join("report.md"), report::markdown(&summary)?.as_bytes())?;
    Ok(summary)
}

/// Renders each set car's truth and width views and finds its nearest training car.
fn prepare_cars(set: Vec<SetCar>, rig: &Rig, fleet: &Fleet) -> Result<Vec<EvalCar>> {
    let look = dataset_scene();
    let (eval, width) = (eval_specs(), width_specs());
    let mut cars = Vec::with_capacity(set.len());
    for car in set {
        let scene = PreparedMesh::new(car.mesh)?;
        let truth: Vec<(Camera, Image)> =
            eval.iter().map(|&s| (s.camera(rig), fleet::view_of(&scene, rig, &look, s))).collect();
        let width_views = width.iter().map(|&s| fleet::view_of(&scene, rig, &look, s)).collect();
        let views: Vec<Image> = truth.iter().map(|(_, i)| i.clone()).collect();
        let (k, iou) = fleet.nearest_iou(&views, &eval);
        cars.push(EvalCar {
            name: car.name,
            group: car.group,
            scene,
            truth,
            width: width_views,
            nearest: (fleet.names[k].clone(), iou),
        });
    }
    Ok(cars)
}

/// Everything one input pose's rows need.
struct PoseRun<'a> {
    cfg: &'a HeldOutConfig,
    rig: &'a Rig,
    fleet: &'a Fleet,
    cars: &'a [EvalCar],
    default: (&'a PriorModel, &'a PriorMeta),
    models: &'a BTreeMap<Method, (PriorModel, PriorMeta)>,
}

impl PoseRun<'_> {
    /// Every method on every car from inputs at `pose`.
    fn rows(&self, pose: Pose, progress: &mut dyn Progress) -> Result<PoseRows> {
        let look = dataset_scene();
        let spec = ViewSpec::Rig { azimuth: pose.azimuth_deg, elevation: pose.elevation_deg };
        let camera = spec.camera(self.rig);
        let inputs: Vec<Image> = self.cars.iter().map(|c| fleet::view_of(&c.scene, self.rig, &look, spec)).collect();
        let seen = pose.seen();
        let mut methods = BTreeMap::new();
        for &m in &self.cfg.methods {
            let mut runs = Vec::new();
            for (k, car) in self.cars.iter().enumerate() {
                progress.note(&format!(
                    "pose {}°/{}°: {} on {}",
                    pose.azimuth_deg,
                    pose.elevation_deg,
                    m.name(),
                    car.name
                ));
                let t0 = Instant::now();
                let shuffled = &inputs[(k + 1) % inputs.len()];
                let e = self.evaluate(m, car, &inputs[k], shuffled, &camera, pose, &seen)?;
                runs.push(Scores::of_evaluation(&e, t0.elapsed().as_secs_f64()));
            }
            let (mean, std) = Scores::mean_std(&runs);
            methods.insert(m.name(), MethodSummary { mean, std });
        }
        Ok(PoseRows { pose, seen, methods })
    }

    /// One method's evaluation of `car` from `input` (at `camera`).
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        m: Method,
        car: &EvalCar,
        input: &Image,
        shuffled: &Image,
        camera: &Camera,
        pose: Pose,
        seen: &[f32],
    ) -> Result<Evaluation> {
        let score = |render: &dyn Fn(&Camera) -> Image| {
            evaluate_with(render, &car.truth, Some(input), seen).with_widths(render, Some(&car.width))
        };
        let feed_forward = |model: &PriorModel, image: &Image| {
            let view = InputView { camera: *camera, image: image.clone() };
            score(&|cam| model.render(&view, cam).image)
        };
        Ok(match m {
            Method::PriorGlobalFeedforward | Method::PriorPixelFeedforward | Method::PriorCs236 => {
                feed_forward(&self.models[&m].0, input)
            }
            Method::PriorFinetune => {
                let dir = self.cfg.out.join(pose_dir(pose)).join(&car.name).join(m.name());
                let fit = if nerf::run::finished(&dir) {
                    PriorFit::load(&dir)?
                } else {
                    let (model, meta) = prior(&self.cfg.priors.default)?;
                    let mut fit = PriorFit::new(model, meta, input.clone(), pose.azimuth_deg, self.rig)?;
                    create_dir(&dir)?;
                    nerf::prior::finetune::fine_tune_with(&mut fit, self.rig, &self.cfg.finetune, None)?;
                    fit.save(&dir)?;
                    write(&dir.join("done"), b"")?;
                    fit
                };
                score(&|cam| fit.render(cam).image)
            }
            Method::ShuffledInput | Method::NearestTrainCar | Method::MeanCar => {
                let render = baseline_view(m, self.fleet, self.rig, self.default.0, input, shuffled, *camera);
                score(&*render)
            }
            Method::Pixel | Method::Adversarial | Method::PriorFinetuneAdversarial => {
                unreachable!("refused by run_heldout")
            }
        })
    }
}

/// A baseline's renderer (`m` one of `Method::BASELINES`), for an input
/// `input` seen by `camera`, and the next test car's input at the same
/// pose, `shuffled`.
pub(crate) fn baseline_view<'a>(
    m: Method,
    fleet: &'a Fleet,
    rig: &'a Rig,
    default: &'a PriorModel,
    input: &Image,
    shuffled: &Image,
    camera: Camera,
) -> Box<dyn Fn(&Camera) -> Image + 'a> {
    match m {
        Method::ShuffledInput => {
            let view = InputView { camera, image: shuffled.clone() };
            Box::new(move |cam| default.render(&view, cam).image)
        }
        Method::NearestTrainCar => {
            let k = fleet.nearest(input, spec_of(&camera, rig));
            Box::new(move |cam| fleet.views(spec_of(cam, rig))[k].clone())
        }
        Method::MeanCar => Box::new(move |cam| fleet.mean(spec_of(cam, rig))),
        other => panic!("{} is not a baseline", other.name()),
    }
}

/// The folder of a pose's fine-tuned fits, `az030-el15`.
fn pose_dir(p: Pose) -> String {
    format!("az{:03.0}-el{:02.0}", p.azimuth_deg, p.elevation_deg)
}

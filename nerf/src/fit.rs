//! `svrf fit` as one library call: a fit of one image (its canonical view,
//! optionally with the symmetry assumption) or of a folder of posed views,
//! through the one run loop, with a check view (the input, or a held-out
//! frame) measured at the end and `fit.json` written beside the checkpoint.

use crate::bound::SceneBound;
use crate::config::FitConfig;
use crate::run::{run_with, PixelRun, Progress, RunOptions};
use crate::train::{FitError, Trainer};
use crate::views::{supervised_views, TrainView};
use geometry::camera::Camera;
use geometry::image::Image;
use geometry::metrics::{psnr, silhouette_iou};
use geometry::rig::Rig;
use scene::dataset::nerf_synthetic;
use std::path::{Path, PathBuf};

/// What to fit.
pub enum FitSource {
    /// One prepared image at `pose_deg` on the rig (see `input::prepare_image`).
    Image { image: Image, pose_deg: f32, symmetry: bool, rig: Rig },
    /// A NeRF-synthetic folder of posed views, optionally holding one frame
    /// out, each view area-resized by `1/downscale` (its camera with it: the
    /// field of view stays, so the intrinsics scale). The scene bound's
    /// radius is `bound`, or derived from the poses
    /// ([`SceneBound::from_cameras`]); a resumed fit keeps its own.
    Views { dir: PathBuf, hold_out: Option<usize>, downscale: u32, bound: Option<f32> },
}

/// What a finished fit reports (also written to `fit.json`).
#[derive(Debug, serde::Serialize)]
pub struct FitReport {
    pub preset: String,
    pub steps: u64,
    pub seconds: f64,
    pub train_loss: Option<f32>,
    pub train_psnr: Option<f32>,
    /// PSNR and IoU of the check view (the input image, or the held-out frame).
    pub check_view_psnr: Option<f64>,
    pub check_view_iou: Option<f64>,
    /// The scene bound the rays and the field used.
    pub bound: SceneBound,
    #[serde(skip)]
    pub checkpoint: PathBuf,
    #[serde(skip)]
    pub check_view_png: Option<PathBuf>,
}

/// The training views of a fit and its check view (the input, or the held-out frame).
type FitViews = (Vec<TrainView>, Option<(Camera, Image)>);

/// The scene bound of a fit of posed `cameras`: a resumed fit's own
/// (`resumed`), else `radius` or the poses' default.
fn bound_of(cameras: &[Camera], radius: Option<f32>, resumed: Option<SceneBound>) -> Result<SceneBound, FitError> {
    match (resumed, radius) {
        (Some(b), Some(r)) if (b.radius - r).abs() > 1e-6 * r.abs() => Err(FitError::Config(format!(
            "--bound {r}: the checkpoint was fitted with a scene bound of radius {}; resume without --bound",
            b.radius
        ))),
        (Some(b), _) => Ok(b),
        (None, r) => SceneBound::of_cameras(cameras, r).map_err(|e| FitError::Config(e.to_string())),
    }
}

/// Training views and the check view of `source`; a fit of posed views
/// sets the model's scene bound (`bound`, when the fit is fresh).
fn views_of(source: &FitSource, beta: Option<f32>, bound: &mut SceneBound, fresh: bool) -> Result<FitViews, FitError> {
    match source {
        FitSource::Image { image, pose_deg, symmetry, rig } => {
            let views = supervised_views(rig, image, *pose_deg, *symmetry, beta)?;
            Ok((views, Some((rig.camera(*pose_deg), image.clone()))))
        }
        FitSource::Views { dir, hold_out, downscale, bound: radius } => {
            if *downscale == 0 {
                return Err(FitError::Config("--downscale must be at least 1".into()));
            }
            let all = nerf_synthetic::read(dir, true).map_err(|e| FitError::Config(e.to_string()))?;
            if let Some(k) = hold_out.filter(|&k| k >= all.len()) {
                return Err(FitError::Config(format!(
                    "--hold-out {k}: {} has only {} views",
                    dir.display(),
                    all.len()
                )));
            }
            let cameras: Vec<Camera> = all.iter().map(|v| v.camera()).collect();
            *bound = bound_of(&cameras, *radius, (!fresh).then_some(*bound))?;
            let (mut train, mut held) = (Vec::new(), None);
            for (k, v) in all.iter().enumerate() {
                let Some(img) = v.image.as_ref() else { continue };
                let (w, h) = ((img.width / downscale).max(1), (img.height / downscale).max(1));
                let (camera, img) = match *downscale {
                    1 => (v.camera(), img.clone()),
                    _ => (v.camera().resized(w, h), img.resize_area(w, h)),
                };
                if Some(k) == *hold_out {
                    held = Some((camera, img));
                } else {
                    train.push(TrainView::within(&camera, &img, beta, bound)?);
                }
            }
            if train.is_empty() {
                return Err(FitError::Config(format!("{}: no training views left", dir.display())));
            }
            Ok((train, held))
        }
    }
}

/// Fits `source` with `trainer` (fresh or resumed) to `steps`, writing into `out`.
pub fn fit(
    trainer: &mut Trainer,
    source: &FitSource,
    out: &Path,
    checkpoint_every: u64,
    progress: &mut dyn Progress,
) -> Result<FitReport, FitError> {
    let fresh = trainer.step == 0;
    let (views, check) = views_of(source, trainer.cfg.weighted_beta, &mut trainer.model.cfg.bound, fresh)?;
    std::fs::create_dir_all(out).map_err(|e| FitError::Config(format!("{}: {e}", out.display())))?;
    let opts = RunOptions { dir: Some(out.into()), steps: trainer.cfg.steps, checkpoint_every, mark_done: false };
    let summary = run_with(&mut PixelRun { trainer, views: &views }, &opts, "steps", progress)
        .map_err(|e| FitError::Config(e.to_string()))?;
    let checkpoint = trainer.save(out)?;
    let mut report = FitReport {
        preset: trainer.preset.to_string(),
        steps: trainer.step,
        seconds: summary.seconds,
        train_loss: summary.last.map(|s| s.loss),
        train_psnr: summary.last.map(|s| s.psnr),
        check_view_psnr: None,
        check_view_iou: None,
        bound: trainer.model.cfg.bound,
        checkpoint,
        check_view_png: None,
    };
    if let Some((cam, img)) = check {
        let r = trainer.model.render(&cam);
        // Truth and render on the same background (the model's), so the PSNR compares like with like.
        let truth = img.over(trainer.model.cfg.background);
        report.check_view_psnr = Some(psnr(&r.image, &truth));
        report.check_view_iou = Some(silhouette_iou(&r.image, &img));
        let png = out.join("check_view.png");
        Image::grid(&[truth, r.image], 2).save_png(&png)?;
        report.check_view_png = Some(png);
    }
    let json = serde_json::to_string_pretty(&report).expect("serialisable");
    autodiff::io::atomic_write(&out.join("fit.json"), json.as_bytes())?;
    Ok(report)
}

/// The fresh trainer of `cfg`, or the one resumed from `resume` (whose
/// preset must be `cfg`'s when `preset_given`; `steps` extends or keeps its total).
pub fn trainer(
    cfg: FitConfig,
    resume: Option<&Path>,
    preset_given: bool,
    steps: Option<u64>,
) -> Result<Trainer, FitError> {
    let Some(dir) = resume else { return Ok(Trainer::new(cfg)) };
    let mut tr = Trainer::load(dir)?;
    if preset_given && tr.preset != cfg.preset {
        return Err(FitError::Checkpoint {
            path: dir.join(crate::checkpoint::FILE),
            msg: format!("the checkpoint is of preset {}, not {}", tr.preset, cfg.preset),
        });
    }
    if let Some(s) = steps {
        tr.cfg.steps = s;
    }
    Ok(tr)
}

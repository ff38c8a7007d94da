//! `svrf fit` as one call: a [`Request`] says what to fit and how, [`run`]
//! fits it and returns the [`Outcome`]. The modes past a plain pixel fit
//! (`nerf::fit`) live beside it: with the adversarial loss
//! ([`adversarial`], Fig. 2), with a learned prior ([`prior`]) and from a
//! drawing ([`drawing`]).

pub mod adversarial;
pub mod drawing;
pub mod prior;

use crate::error::{ExperimentError, Result};
use crate::input::photo::{prepare_image_with, Framing, Hint};
use gan::config::AdvConfig;
use geometry::image::Image;
use geometry::rig::Rig;
use nerf::config::FitConfig;
use nerf::fit::{FitReport, FitSource};
use nerf::prior::finetune::FineTuneConfig;
use nerf::run::Progress;
use std::path::{Path, PathBuf};

/// Where the object is in a photo, and how the photo is framed (`None`:
/// the mode's default: `object` for per-scene fits, `keep` for a prior).
#[derive(Clone, Debug, Default)]
pub struct Photo {
    pub hint: Hint,
    pub framing: Option<Framing>,
}

/// What to fit.
pub enum Request {
    /// One image at `pose_deg`, the pixel loss alone (the paper's (a)).
    Image { image: PathBuf, pose_deg: f32, symmetry: bool, photo: Photo },
    /// A folder of posed views (NeRF-synthetic layout).
    Views { dir: PathBuf, hold_out: Option<usize>, downscale: u32, bound: Option<f32> },
    /// One image with the pixel and adversarial losses (the paper's (b)),
    /// the discriminator's real views from `dataset`'s train cars.
    Adversarial { image: PathBuf, dataset: PathBuf, adv: AdvConfig, photo: Photo },
    /// A learned prior on one image: feed-forward, or fine-tuned with
    /// `fine_tune` (with `adversarial`, also against `dataset`'s train
    /// cars' views); a sketch prior reads the image as a drawing.
    Prior {
        prior: PathBuf,
        image: PathBuf,
        pose_deg: f32,
        fine_tune: Option<FineTuneConfig>,
        adversarial: bool,
        dataset: Option<PathBuf>,
        photo: Photo,
    },
}

/// What every request shares: the configuration, where it resumes from
/// and where it writes.
pub struct Common {
    /// The preset with the user's settings applied.
    pub config: FitConfig,
    /// Whether the user named the preset (a resumed fit must then be of it).
    pub preset_given: bool,
    /// Training steps, overriding the preset's or the checkpoint's.
    pub steps: Option<u64>,
    pub resume: Option<PathBuf>,
    pub out: PathBuf,
    pub checkpoint_every: u64,
    /// Time every autodiff op of a pixel fit.
    pub profile_ops: bool,
}

/// What a fit reports.
pub enum Outcome {
    /// A pixel fit: its report, the step it started from, and the op
    /// profile when it was asked for.
    Pixel {
        report: FitReport,
        start: u64,
        from_image: bool,
        profile: Option<String>,
    },
    Adversarial(adversarial::AdvFitReport),
    Prior(prior::PriorFitReport),
    Drawing(drawing::DrawingFitReport),
}

fn resuming(resume: &Option<PathBuf>) -> String {
    resume.as_ref().map_or("starting".into(), |d| format!("resuming from {}", d.display()))
}

/// `image` made into a `size`-px view, the object found as `photo` says;
/// the mask used goes to `OUT/input_mask.png` at the photo's resolution.
fn prepare(
    photo: &Photo,
    image: &Path,
    size: u32,
    default: Framing,
    out: &Path,
    progress: &mut dyn Progress,
) -> Result<Image> {
    let p = prepare_image_with(image, size, photo.framing.unwrap_or(default), &photo.hint)?;
    p.notes.iter().for_each(|n| progress.note(&format!("input: {n}")));
    if let Some(mask) = &p.mask {
        crate::output::create_dir(out)?;
        let path = out.join("input_mask.png");
        mask.save_png(&path)?;
        progress.note(&format!("input: the mask used → {}", path.display()));
    }
    Ok(p.image)
}

/// Fits `request` as `common` says.
pub fn run(request: &Request, common: &Common, progress: &mut dyn Progress) -> Result<Outcome> {
    match request {
        Request::Image { image, pose_deg, symmetry, photo } => pixel(common, progress, true, |progress| {
            let rig = Rig::default();
            let image = prepare(photo, image, rig.out_size, Framing::Object, &common.out, progress)?;
            Ok(FitSource::Image { image, pose_deg: *pose_deg, symmetry: *symmetry, rig })
        }),
        Request::Views { dir, hold_out, downscale, bound } => pixel(common, progress, false, |_| {
            Ok(FitSource::Views { dir: dir.clone(), hold_out: *hold_out, downscale: *downscale, bound: *bound })
        }),
        Request::Adversarial { image, dataset, adv, photo } => {
            let mut tr = adversarial::adversarial_trainer(
                common.config.clone(),
                adv.clone(),
                dataset,
                common.resume.as_deref(),
                common.steps,
            )
            .map_err(|e| e.context(resuming(&common.resume)))?;
            let canonical = prepare(photo, image, tr.cfg.rig.out_size, Framing::Object, &common.out, progress)?;
            let r = adversarial::fit_adversarial(
                &mut tr,
                &canonical,
                dataset,
                &common.out,
                common.checkpoint_every,
                progress,
            )
            .map_err(|e| e.context("adversarial training stopped"))?;
            Ok(Outcome::Adversarial(r))
        }
        Request::Prior { prior, image, pose_deg, fine_tune, adversarial, dataset, photo } => {
            let adversarial = adversarial.then_some(dataset.as_deref());
            with_prior(prior, image, *pose_deg, fine_tune.as_ref(), adversarial, photo, &common.out, progress)
        }
    }
}

/// A pixel fit of the source `source` makes (after the trainer, so a bad
/// resume is reported before the input is read).
fn pixel(
    common: &Common,
    progress: &mut dyn Progress,
    from_image: bool,
    source: impl FnOnce(&mut dyn Progress) -> Result<FitSource>,
) -> Result<Outcome> {
    let mut trainer =
        nerf::fit::trainer(common.config.clone(), common.resume.as_deref(), common.preset_given, common.steps)
            .map_err(|e| ExperimentError::from(e).context(resuming(&common.resume)))?;
    let source = source(progress)?;
    trainer.set_op_profiling(common.profile_ops);
    let start = trainer.step;
    let report = nerf::fit::fit(&mut trainer, &source, &common.out, common.checkpoint_every, progress)?;
    let profile = trainer.op_profile().map(|p| p.to_string());
    Ok(Outcome::Pixel { report, start, from_image, profile })
}

#[allow(clippy::too_many_arguments)]
fn with_prior(
    prior: &Path,
    image: &Path,
    pose_deg: f32,
    fine: Option<&FineTuneConfig>,
    adversarial: Option<Option<&Path>>,
    photo: &Photo,
    out: &Path,
    progress: &mut dyn Progress,
) -> Result<Outcome> {
    if !pose_deg.is_finite() {
        return Err(ExperimentError::Config("--pose must be a finite angle".into()));
    }
    let (_, meta) = nerf::prior::train::load_prior(prior)
        .map_err(|e| ExperimentError::from(e).context(format!("loading the prior {}", prior.display())))?;
    if meta.config.input == nerf::prior::sketch::InputStyle::Sketch {
        // The car is found from the strokes: the photo options do not apply.
        if photo.hint != Hint::None || photo.framing.is_some() || adversarial.is_some() {
            return Err(ExperimentError::Config(format!(
                "{} is a sketch prior: a drawing's car is found from its strokes (no --box, --mask, --framing or --adversarial)",
                prior.display()
            )));
        }
        let r = drawing::fit_drawing(prior, image, pose_deg, fine, out)
            .map_err(|e| e.context(format!("applying the sketch prior {} to {}", prior.display(), image.display())))?;
        return Ok(Outcome::Drawing(r));
    }
    let canonical = prepare(photo, image, meta.image_size as u32, Framing::Keep, out, progress)?;
    // `--adversarial --dataset DIR` with --fine-tune: prior-finetune-adversarial, against DIR's train-car views.
    let reals = match adversarial {
        None => None,
        Some(Some(d)) if fine.is_some() => Some(
            gan::reals::real_views(d)
                .map_err(|e| ExperimentError::from(e).context(format!("reading the real views of {}", d.display())))?,
        ),
        Some(_) => {
            return Err(ExperimentError::Config(
                "--adversarial with --prior needs --fine-tune and --dataset DIR (the discriminator's real views)"
                    .into(),
            ))
        }
    };
    let r = prior::fit_with_prior(prior, canonical, pose_deg, fine, reals.as_deref(), out)
        .map_err(|e| e.context(format!("applying the prior {}", prior.display())))?;
    Ok(Outcome::Prior(r))
}

impl Outcome {
    /// The lines that tell the user what the fit did and wrote.
    pub fn summary(&self, out: &Path) -> String {
        let written = || {
            format!(
                "views {}, turntable {}, checkpoint in {}",
                out.join("views.png").display(),
                out.join("turntable.gif").display(),
                out.display()
            )
        };
        match self {
            Outcome::Pixel { report: r, start, from_image, profile } => {
                let mut lines = Vec::new();
                if let (Some(p), Some(iou), Some(png)) = (r.check_view_psnr, r.check_view_iou, &r.check_view_png) {
                    let what = if *from_image { "input view" } else { "held-out view" };
                    lines.push(format!("{what}: PSNR {p:.2} dB, IoU {iou:.3} (truth | render in {})", png.display()));
                }
                if !from_image {
                    let c = r.bound.centre;
                    lines.push(format!(
                        "scene bound: radius {:.3} around ({:.3}, {:.3}, {:.3})",
                        r.bound.radius, c[0], c[1], c[2]
                    ));
                }
                lines.push(format!(
                    "fitted {} steps in {:.1} s; checkpoint {}",
                    r.steps - start,
                    r.seconds,
                    r.checkpoint.display()
                ));
                if let Some(p) = profile {
                    lines.push(format!(
                        "time per op over the fit's steps (forward: since the previous op; backward: the op's closure):\n{p}"
                    ));
                }
                lines.join("\n")
            }
            Outcome::Adversarial(r) => format!(
                "input view: PSNR {:.2} dB after {} adversarial steps in {:.1} s; checkpoint {}, losses {}",
                r.input_psnr,
                r.steps,
                r.seconds,
                r.checkpoint.display(),
                r.losses.display()
            ),
            Outcome::Prior(r) => format!(
                "{} in {:.2} s: input view re-rendered at PSNR {:.2} dB, IoU {:.3}; {}",
                r.mode,
                r.seconds,
                r.input_psnr,
                r.input_iou,
                written()
            ),
            Outcome::Drawing(r) => format!(
                "{} in {:.2} s ({} colours): silhouette IoU {:.3}, width ratio {:.2}; {}",
                r.mode,
                r.seconds,
                r.colours,
                r.silhouette_iou,
                r.width_ratio,
                written()
            ),
        }
    }
}

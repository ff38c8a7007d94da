//! `svrf fit --adversarial` as one library call: a target image fitted with
//! the pixel and adversarial losses against a dataset's real views, through
//! the one run loop (CSV, checkpoints, resume), with the input view
//! measured at the end.

use crate::error::Result;
use gan::checkpoint::AdversarialRun;
use gan::config::AdvConfig;
use gan::reals::real_views;
use gan::train::AdversarialTrainer;
use geometry::image::Image;
use geometry::metrics::psnr;
use nerf::config::FitConfig;
use nerf::run::{run_with, Progress, RunOptions, CSV};
use scene::dataset::cars::Split;
use std::path::{Path, PathBuf};

/// What a finished adversarial fit reports.
pub struct AdvFitReport {
    pub steps: u64,
    pub seconds: f64,
    pub input_psnr: f64,
    pub checkpoint: PathBuf,
    pub losses: PathBuf,
}

/// A fresh trainer (its rig taken from the dataset's `split.json`) or the one resumed from `resume`.
pub fn adversarial_trainer(
    fit: FitConfig,
    adv: AdvConfig,
    dataset: &Path,
    resume: Option<&Path>,
    steps: Option<u64>,
) -> Result<AdversarialTrainer> {
    let mut tr = match resume {
        Some(dir) => AdversarialTrainer::load(dir)?,
        None => AdversarialTrainer::new(fit, AdvConfig { rig: Split::load(dataset)?.rig, ..adv })?,
    };
    if let Some(s) = steps {
        tr.train.steps = s;
    }
    Ok(tr)
}

/// Fits `canonical` (at pose 0) with `tr` against the real views of `dataset`'s train cars.
pub fn fit_adversarial(
    tr: &mut AdversarialTrainer,
    canonical: &Image,
    dataset: &Path,
    out: &Path,
    checkpoint_every: u64,
    progress: &mut dyn Progress,
) -> Result<AdvFitReport> {
    let reals = real_views(dataset)?;
    crate::output::create_dir(out)?;
    let opts = RunOptions { dir: Some(out.into()), steps: tr.train.steps, checkpoint_every, mark_done: false };
    let summary = run_with(&mut AdversarialRun { trainer: tr, canonical, reals: &reals }, &opts, "steps", progress)?;
    let checkpoint = tr.save(out)?;
    let r = tr.model.render(&tr.cfg.rig.camera(0.0));
    Ok(AdvFitReport {
        steps: tr.step,
        seconds: summary.seconds,
        input_psnr: psnr(&r.image, canonical),
        checkpoint,
        losses: out.join(CSV),
    })
}

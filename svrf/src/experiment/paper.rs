//! The paper's experiment (Sec. 2.11, Figs. 8–11) on K held-out cars where
//! the paper had time for one.
//!
//! For every held-out car: (a) the pixel loss alone (canonical + mirrored
//! 180° view), 2000 steps; (b) pixel plus adversarial loss, 400 steps, from
//! scratch as in the paper (or fine-tuning (a), [`AdvInit::Pixel`]); and a
//! control (a′), the pixel loss alone for as many steps as (b), which the
//! paper did not run: (b) against (a′) is the adversarial loss's own effect.
//! Each run goes through the one run loop, so it resumes from its checkpoint
//! (a finished run is only re-evaluated). The rig is the dataset's.

use super::PaperConfig;
use crate::error::{ExperimentError, Result};
use crate::experiment::paper_report::{evaluate_run, write_car_report, write_summary, CarResult, RunResult, Target};
use crate::output::create_dir;
use gan::checkpoint::AdversarialRun;
use gan::config::{AdvConfig, AdvInit};
use gan::reals::{real_views, RealView};
use gan::train::AdversarialTrainer;
use nerf::config::FitConfig;
use nerf::model::Model;
use nerf::run::{run_with, PixelRun, Progress, RunOptions};
use nerf::train::Trainer;
use nerf::views::supervised_views;
use scene::dataset::cars::{generate, DatasetConfig, Split};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a finished experiment produced.
pub struct PaperSummary {
    pub cars: Vec<CarResult>,
    pub verdict: String,
}

/// The dataset to use: the given one, or one generated into OUT/cars.
pub(crate) fn dataset(a: &PaperConfig, progress: &mut dyn Progress) -> Result<PathBuf> {
    if let Some(d) = &a.dataset {
        return Ok(d.clone());
    }
    let dir = a.out.join("cars");
    let cfg = DatasetConfig {
        cars: a.dataset_cars.max(a.cars + 1),
        held_out: a.cars,
        seed: a.seed,
        ..DatasetConfig::default()
    };
    generate_once(&dir, &cfg, progress)?;
    Ok(dir)
}

/// Renders the dataset `cfg` into `dir` unless one is already there.
pub(crate) fn generate_once(dir: &Path, cfg: &DatasetConfig, progress: &mut dyn Progress) -> Result<()> {
    if let Ok(s) = Split::load(dir) {
        if (s.seed, s.views_per_car, &s.input_poses) == (cfg.seed, cfg.views, &cfg.input_poses) {
            return Ok(());
        }
        progress.note(&format!("{}: made with other settings; rendering it again", dir.display()));
    }
    let cars = scene::dataset::cars::plan(cfg).len();
    progress.note(&format!(
        "rendering a dataset of {cars} cars ({} held out, seed {}) into {} …",
        cfg.held_out,
        cfg.seed,
        dir.display()
    ));
    progress.start("cars", cars as u64);
    generate(dir, cfg, |d, _| progress.update(d as u64, ""))?;
    progress.finish();
    Ok(())
}

/// Runs the experiment (`svrf experiment paper` and `svrf demo`).
pub fn run_paper(a: &PaperConfig, title: &str, progress: &mut dyn Progress) -> Result<PaperSummary> {
    if a.cars == 0 {
        return Err(ExperimentError::Config("--cars must be at least 1".into()));
    }
    a.adv.validate()?;
    let t0 = Instant::now();
    create_dir(&a.out)?;
    let data = dataset(a, progress)?;
    let split = Split::load(&data)?;
    if split.held_out.len() < a.skip_cars + a.cars {
        return Err(ExperimentError::Config(format!(
            "{}: only {} held-out cars, --skip-cars {} and --cars {} ask for {}",
            data.display(),
            split.held_out.len(),
            a.skip_cars,
            a.cars,
            a.skip_cars + a.cars
        )));
    }
    let adv_cfg = AdvConfig { rig: split.rig.clone(), ..a.adv.clone() };
    let reals = real_views(&data)?;
    progress.note(&format!("discriminator reals: {} views of {} train cars", reals.len(), split.train.len()));
    let mut results = Vec::new();
    for (k, name) in split.held_out.iter().enumerate().skip(a.skip_cars).take(a.cars) {
        let t = Target::load(&data, name, &split.rig)?;
        let dir = a.out.join(name);
        let label = format!("car {}/{} ({name})", k + 1, a.skip_cars + a.cars);
        let seed = a.seed + k as u64;
        let (pixel_model, pixel) = pixel_run(a, a.pixel_steps, &t, &dir.join("pixel"), seed, &label, progress)?;
        // The control: pixel loss alone for as many steps as (b), so that (b)
        // against it shows what the adversarial loss does, not what fewer steps do.
        let control = if a.adv_steps != a.pixel_steps && a.adv_init == AdvInit::Scratch {
            Some(pixel_run(a, a.adv_steps, &t, &dir.join("pixel_same_steps"), seed, &label, progress)?.1)
        } else {
            None
        };
        let init = (a.adv_init == AdvInit::Pixel).then_some(&pixel_model);
        let runs = AdvRunInputs { cfg: &adv_cfg, target: &t, reals: &reals, init, seed };
        let (adv_model, adv) = adversarial_run(a, &runs, &dir.join("adversarial"), &label, progress)?;
        let car = CarResult { name: t.name.clone(), pixel, control, adversarial: adv };
        write_car_report(&dir, &car, &t, &pixel_model, &adv_model)?;
        results.push(car);
    }
    let verdict = write_summary(a, title, &results, reals.len(), split.train.len(), t0.elapsed().as_secs_f64())?;
    Ok(PaperSummary { cars: results, verdict })
}

fn run_options(a: &PaperConfig, dir: &Path, steps: u64) -> RunOptions {
    RunOptions { dir: Some(dir.into()), steps, checkpoint_every: a.checkpoint_every, mark_done: true }
}

/// Run (a): the pixel loss on the canonical and mirrored 180° views.
pub(crate) fn pixel_run(
    a: &PaperConfig,
    steps: u64,
    t: &Target,
    dir: &Path,
    seed: u64,
    label: &str,
    progress: &mut dyn Progress,
) -> Result<(Model, RunResult)> {
    create_dir(dir)?;
    let mut tr = if dir.join(nerf::checkpoint::FILE).is_file() {
        Trainer::load(dir)?
    } else {
        let mut fit = FitConfig::preset(a.preset);
        fit.seed = seed;
        fit.train.steps = steps;
        Trainer::new(fit)
    };
    let views = supervised_views(&t.rig, &t.canonical, 0.0, true, tr.cfg.weighted_beta)?;
    if !nerf::run::finished(dir) {
        progress.note(&format!("{label}: pixel loss, {steps} steps → {}", dir.display()));
    }
    let mut run = PixelRun { trainer: &mut tr, views: &views };
    run_with(&mut run, &run_options(a, dir, steps), label, progress)?;
    let seen = nerf::eval::supervised_angles(true);
    let result = evaluate_run("pixel", dir, &tr.model, t, &seen, nerf::run::elapsed_before(dir), tr.step)?;
    Ok((tr.model, result))
}

/// What run (b) trains on.
pub(crate) struct AdvRunInputs<'a> {
    pub cfg: &'a AdvConfig,
    pub target: &'a Target,
    pub reals: &'a [RealView],
    pub init: Option<&'a Model>,
    pub seed: u64,
}

/// Run (b): pixel + adversarial loss.
pub(crate) fn adversarial_run(
    a: &PaperConfig,
    r: &AdvRunInputs,
    dir: &Path,
    label: &str,
    progress: &mut dyn Progress,
) -> Result<(Model, RunResult)> {
    create_dir(dir)?;
    let mut tr = if dir.join(nerf::checkpoint::FILE).is_file() {
        AdversarialTrainer::load(dir)?
    } else {
        let mut fit = FitConfig::preset(a.preset);
        fit.seed = r.seed;
        fit.train.steps = a.adv_steps;
        let mut tr = AdversarialTrainer::new(fit, r.cfg.clone())?;
        if let Some(m) = r.init {
            tr.init_generator_from(m)?;
        }
        tr
    };
    if !nerf::run::finished(dir) {
        progress.note(&format!("{label}: (b) pixel + adversarial loss, {} steps, batch {}", a.adv_steps, r.cfg.batch));
    }
    let mut run = AdversarialRun { trainer: &mut tr, canonical: &r.target.canonical, reals: r.reals };
    run_with(&mut run, &run_options(a, dir, a.adv_steps), label, progress)?;
    let seen = nerf::eval::supervised_angles(tr.cfg.symmetry);
    let result = evaluate_run("adversarial", dir, &tr.model, r.target, &seen, nerf::run::elapsed_before(dir), tr.step)?;
    Ok((tr.model, result))
}

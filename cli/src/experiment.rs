//! `svrf experiment paper`: the paper's experiment (Sec. 2.11, Figs. 8–11)
//! as one command, on K held-out cars where the paper had time for one.
//!
//! For every held-out car: (a) the pixel loss alone (canonical + mirrored
//! 180° view), 2000 steps; (b) pixel plus adversarial loss, 400 steps, from
//! scratch as in the paper (or fine-tuning (a) with `--adv-init pixel`, the
//! paper's future work 4); and a control (a′), the pixel loss alone for as
//! many steps as (b), which the paper did not run: (b) against (a′) is the
//! adversarial loss's own effect. Each run resumes from its checkpoint if the
//! command is run again (a finished run is only re-evaluated), so a killed
//! experiment loses at most `--checkpoint-every` steps. Outputs per car:
//! Fig. 8 grid (truth / (a) / (b)), each run's colour/depth/opacity grid and
//! GIF turntable, loss CSVs and the Figs. 9–11 plots, per-angle metrics; and
//! for all cars: mean metrics, `summary.json` and `report.md`.

use crate::fit::{adv_csv_row, real_views, AdvArgs, ADV_CSV_HEADER};
use crate::report::{evaluate_run, write_car_report, write_summary, CarResult, RunResult};
use anyhow::{bail, Context, Result};
use nerf::dataset::cars::{generate, DatasetConfig, ImagePipeline, Split};
use nerf::dataset::nerf_synthetic;
use nerf::fit::{FitConfig, TrainView, Trainer};
use nerf::image::Image;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    which: Which,
}

#[derive(clap::Subcommand)]
enum Which {
    /// Sec. 2.11: pixel loss (2000 steps) against pixel + adversarial loss (400 steps) on K held-out cars.
    Paper(PaperArgs),
}

#[derive(clap::Args, Clone)]
pub struct PaperArgs {
    /// Held-out cars to fit (the paper: 1); metrics are averaged over them.
    #[arg(long, default_value_t = 3)]
    pub cars: usize,
    /// A dataset from `svrf dataset` (default: generate one into OUT/cars).
    #[arg(long)]
    pub dataset: Option<PathBuf>,
    /// Cars to generate when no --dataset is given (train + held out; the paper: 317).
    #[arg(long, default_value_t = 60)]
    pub dataset_cars: usize,
    /// Generator preset: quick, fast (4×64), balanced (4×128) or paper (JaxNeRF 8×256, coarse + fine).
    #[arg(long, default_value = "fast")]
    pub preset: String,
    /// Steps of run (a), pixel loss only.
    #[arg(long, default_value_t = 2000)]
    pub pixel_steps: u64,
    /// Steps of run (b), pixel + adversarial loss.
    #[arg(long, default_value_t = 400)]
    pub adv_steps: u64,
    /// Where run (b) starts: scratch (the paper) or pixel (fine-tune run (a)).
    #[arg(long, default_value = "scratch")]
    pub adv_init: String,
    #[command(flatten)]
    pub adv: AdvArgs,
    /// Steps between checkpoints.
    #[arg(long, default_value_t = 100)]
    pub checkpoint_every: u64,
    /// Random seed (car k uses seed + k).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder.
    #[arg(long, default_value = "out/experiment")]
    pub out: PathBuf,
}

pub fn run(a: &Args) -> Result<()> {
    match &a.which {
        Which::Paper(p) => {
            let summary = run_paper(p, "svrf experiment paper")?;
            println!("{}", summary.verdict);
            println!("report: {}", p.out.join("report.md").display());
            Ok(())
        }
    }
}

/// What a finished experiment produced.
pub struct PaperSummary {
    pub cars: Vec<CarResult>,
    pub verdict: String,
}

/// The held-out car's inputs: its canonical view and its ground-truth views.
pub struct Target {
    pub name: String,
    pub canonical: Image,
    pub truth: Vec<nerf::dataset::View>,
}

/// Runs the experiment (used by `svrf experiment paper` and `svrf demo`).
pub fn run_paper(a: &PaperArgs, title: &str) -> Result<PaperSummary> {
    if a.cars == 0 {
        bail!("--cars must be at least 1");
    }
    if !matches!(a.adv_init.as_str(), "scratch" | "pixel") {
        bail!("--adv-init must be scratch or pixel, not {:?}", a.adv_init);
    }
    FitConfig::preset(&a.preset)?;
    let adv_cfg = a.adv.config(true)?;
    let t0 = Instant::now();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let data = match &a.dataset {
        Some(d) => d.clone(),
        None => {
            let dir = a.out.join("cars");
            if Split::load(&dir).is_err() {
                let cfg = DatasetConfig {
                    cars: a.dataset_cars.max(a.cars + 1),
                    held_out: a.cars,
                    seed: a.seed,
                    ..DatasetConfig::default()
                };
                eprintln!("rendering a dataset of {} cars ({} held out) into {} …", cfg.cars, a.cars, dir.display());
                let bar = crate::progress::bar(cfg.cars as u64, "cars");
                generate(&dir, &cfg, |d, _| bar.set_position(d as u64))
                    .with_context(|| format!("writing {}", dir.display()))?;
                bar.finish_and_clear();
            }
            dir
        }
    };
    let split = Split::load(&data)?;
    if split.held_out.len() < a.cars {
        bail!("{}: only {} held-out cars, --cars asks for {}", data.display(), split.held_out.len(), a.cars);
    }
    let reals = real_views(&data)?;
    eprintln!("discriminator reals: {} views of {} train cars", reals.len(), split.train.len());
    let mut results = Vec::new();
    for (k, name) in split.held_out.iter().take(a.cars).enumerate() {
        let t = Target {
            name: name.clone(),
            canonical: nerf_synthetic::read(&data.join(name).join("canonical"), true)?.remove(0).image.expect("loaded"),
            truth: nerf_synthetic::read(&data.join(name).join("eval"), true)?,
        };
        let dir = a.out.join(name);
        let label = format!("car {}/{} ({name})", k + 1, a.cars);
        let seed = a.seed + k as u64;
        let (pixel_model, pixel) = pixel_run(a, a.pixel_steps, &t, &dir.join("pixel"), seed, &label)?;
        // The control: pixel loss alone for as many steps as (b), so that (b)
        // against it shows what the adversarial loss does, not what fewer steps do.
        let control = if a.adv_steps != a.pixel_steps && a.adv_init == "scratch" {
            Some(pixel_run(a, a.adv_steps, &t, &dir.join("pixel_same_steps"), seed, &label)?.1)
        } else {
            None
        };
        let init = (a.adv_init == "pixel").then_some(&pixel_model);
        let (adv_model, adv) = adversarial_run(a, &adv_cfg, &t, &reals, init, &dir.join("adversarial"), seed, &label)?;
        let car = CarResult { name: t.name.clone(), pixel, control, adversarial: adv };
        write_car_report(&dir, &car, &t, &pixel_model, &adv_model)?;
        results.push(car);
    }
    let verdict = write_summary(a, title, &results, reals.len(), split.train.len(), t0.elapsed().as_secs_f64())?;
    Ok(PaperSummary { cars: results, verdict })
}

/// Seconds spent in a run so far (kept across resumes in `time.txt`).
fn elapsed_before(dir: &Path) -> f64 {
    std::fs::read_to_string(dir.join("time.txt")).ok().and_then(|s| s.trim().parse().ok()).unwrap_or(0.0)
}

/// The loss CSV and the run's seconds so far, written before each checkpoint.
fn write_progress(dir: &Path, csv_path: &Path, csv: &str, seconds: f64) -> Result<()> {
    autodiff::io::atomic_write(csv_path, csv.as_bytes())?;
    autodiff::io::atomic_write(&dir.join("time.txt"), seconds.to_string().as_bytes())?;
    Ok(())
}

fn finished(dir: &Path) -> bool {
    dir.join("done").is_file()
}

/// The CSV so far, cut back to the checkpoint's step (rows after it were lost with the process).
fn csv_upto(path: &Path, header: &str, step: u64) -> String {
    match std::fs::read_to_string(path) {
        Ok(old) if old.starts_with(header.trim_end()) => old
            .lines()
            .filter(|l| l.split(',').next().and_then(|v| v.parse::<u64>().ok()).is_none_or(|s| s <= step))
            .map(|l| format!("{l}\n"))
            .collect(),
        _ => header.to_string(),
    }
}

/// Run (a): the pixel loss on the canonical and mirrored 180° views.
fn pixel_run(
    a: &PaperArgs,
    steps: u64,
    t: &Target,
    dir: &Path,
    seed: u64,
    label: &str,
) -> Result<(nerf::fit::Model, RunResult)> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut tr = if dir.join("checkpoint.safetensors").is_file() {
        Trainer::load(dir).with_context(|| format!("resuming {}", dir.display()))?
    } else {
        let mut fit = FitConfig::preset(&a.preset)?;
        fit.seed = seed;
        fit.steps = steps;
        Trainer::new(fit)
    };
    let pipe = ImagePipeline::default();
    let views = vec![
        TrainView::new(&pipe.final_camera(0.0), &t.canonical, None),
        TrainView::new(&pipe.final_camera(180.0), &t.canonical.mirrored(), None),
    ];
    let csv_path = dir.join("losses.csv");
    let header = "step,pixel_loss\n";
    let before = elapsed_before(dir);
    let t0 = Instant::now();
    if !finished(dir) {
        let mut csv = csv_upto(&csv_path, header, tr.step);
        let bar = crate::progress::bar(steps, "steps");
        bar.set_prefix(label.to_string());
        bar.set_position(tr.step);
        eprintln!("{label}: pixel loss, {steps} steps → {}", dir.display());
        while tr.step < steps {
            let s = tr.step(&views).with_context(|| format!("{}: pixel run stopped", dir.display()))?;
            csv += &format!("{},{}\n", tr.step, s.loss);
            bar.set_position(tr.step);
            bar.set_message(format!("pixel loss {:.5}", s.loss));
            if tr.step % a.checkpoint_every == 0 || tr.step == steps {
                write_progress(dir, &csv_path, &csv, before + t0.elapsed().as_secs_f64())?;
                tr.save(dir)?;
            }
        }
        bar.finish_and_clear();
        autodiff::io::atomic_write(&dir.join("done"), b"")?;
    }
    let seconds = elapsed_before(dir);
    let result = evaluate_run("pixel", dir, &tr.model, t, seconds, tr.step)?;
    Ok((tr.model, result))
}

/// Run (b): pixel + adversarial loss.
#[allow(clippy::too_many_arguments)]
fn adversarial_run(
    a: &PaperArgs,
    cfg: &gan::train::AdvConfig,
    t: &Target,
    reals: &[gan::train::RealView],
    init: Option<&nerf::fit::Model>,
    dir: &Path,
    seed: u64,
    label: &str,
) -> Result<(nerf::fit::Model, RunResult)> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut tr = if dir.join("checkpoint.safetensors").is_file() {
        gan::train::AdversarialTrainer::load(dir).with_context(|| format!("resuming {}", dir.display()))?
    } else {
        let mut fit = FitConfig::preset(&a.preset)?;
        fit.seed = seed;
        fit.steps = a.adv_steps;
        let mut tr = gan::train::AdversarialTrainer::new(fit, cfg.clone())?;
        if let Some(m) = init {
            tr.init_generator_from(m)?;
        }
        tr
    };
    let csv_path = dir.join("losses.csv");
    let before = elapsed_before(dir);
    let t0 = Instant::now();
    if !finished(dir) {
        let mut csv = csv_upto(&csv_path, ADV_CSV_HEADER, tr.step);
        let bar = crate::progress::bar(a.adv_steps, "steps");
        bar.set_prefix(label.to_string());
        bar.set_position(tr.step);
        eprintln!("{label}: (b) pixel + adversarial loss, {} steps, batch {}", a.adv_steps, cfg.batch);
        while tr.step < a.adv_steps {
            let s =
                tr.step(&t.canonical, reals).with_context(|| format!("{}: adversarial run stopped", dir.display()))?;
            csv += &adv_csv_row(tr.step, &s);
            bar.set_position(tr.step);
            bar.set_message(format!("pixel {:.4} G {:.2} D {:.2}", s.pixel, s.generator, s.discriminator));
            if tr.step % a.checkpoint_every == 0 || tr.step == a.adv_steps {
                write_progress(dir, &csv_path, &csv, before + t0.elapsed().as_secs_f64())?;
                tr.save(dir)?;
            }
        }
        bar.finish_and_clear();
        autodiff::io::atomic_write(&dir.join("done"), b"")?;
    }
    let seconds = elapsed_before(dir);
    let result = evaluate_run("adversarial", dir, &tr.model, t, seconds, tr.step)?;
    Ok((tr.model, result))
}

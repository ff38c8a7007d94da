//! `svrf prior train` as one library call: the train cars of a dataset, a
//! fresh or resumed [`PriorTrainer`] stepped through the one run loop in the
//! run folder `<stem>.run/` (checkpoint, loss CSV, wall time), then the
//! weights-only prior file, its loss plot and its model card, with the
//! feed-forward metrics on the dataset's held-out cars.

use crate::error::{ExperimentError, Result};
use crate::output::write;
use crate::report::plot::{lines, Scale, Series};
use gan::prior::across_cars::{across_cars_trainers, AcrossCarsRun};
use geometry::camera::Camera;
use geometry::image::Image;
use geometry::rig::Rig;
use nerf::eval::{evaluate_with, finite_mean, Evaluation};
use nerf::prior::data::{PriorData, Subset};
use nerf::prior::drawing::Drawing;
use nerf::prior::model::{InputView, PriorModel};
use nerf::prior::sketch::{DrawingInput, InputStyle};
use nerf::prior::train::{PriorMeta, PriorRun, PriorTrainer, CHECKPOINT};
use nerf::prior::{PriorConfig, PriorTrainConfig};
use nerf::run::{run_with, Progress, RunOptions, CSV};
use scene::dataset::cars::{canonical_sketch, canonical_view, eval_views, width_views, Split};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `svrf prior train` was asked.
#[derive(Clone, Debug)]
pub struct PriorTrainOptions {
    pub dataset: PathBuf,
    /// The prior file to write (`.safetensors`); its card and plot go beside it.
    pub out: PathBuf,
    pub config: PriorConfig,
    pub train: PriorTrainConfig,
    /// Train on the first N train cars and M random views per car only (default: all).
    pub subset: Subset,
    pub checkpoint_every: u64,
    /// Held-out cars to measure at the end (0: none).
    pub eval_cars: usize,
    /// The command line, for the card.
    pub command: String,
    /// The commit, for the card.
    pub commit: String,
}

/// What a finished training reports (also in the card).
#[derive(Clone, Debug, serde::Serialize)]
pub struct PriorTrainReport {
    pub steps: u64,
    pub seconds: f64,
    pub last_loss: Option<f32>,
    /// Feed-forward metrics on held-out cars, input at 0°.
    pub held_out: Vec<CarMetrics>,
    pub novel_psnr: f64,
    pub novel_iou: f64,
    pub canonical_psnr: f64,
}

/// One held-out car's feed-forward metrics.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CarMetrics {
    pub car: String,
    pub canonical_psnr: f64,
    pub novel_psnr: f64,
    pub novel_ssim: f64,
    pub novel_iou: f64,
    pub width_ratio: f64,
    pub true_width_ratio: f64,
}

/// The run folder of a prior file: `models/prior.safetensors` → `models/prior.run/`.
pub fn run_dir(out: &Path) -> PathBuf {
    out.with_extension("run")
}

/// The card beside a prior file: `models/prior.safetensors` → `models/prior.md`.
pub fn card_path(out: &Path) -> PathBuf {
    out.with_extension("md")
}

/// Trains (or resumes) the prior of `opts`.
pub fn train_prior(opts: &PriorTrainOptions, progress: &mut dyn Progress) -> Result<PriorTrainReport> {
    if opts.train.adversarial.is_some() && opts.config.input == InputStyle::Sketch {
        return Err(ExperimentError::Config("the CS236 variant takes photo-style inputs only".into()));
    }
    let data = PriorData::train_cars_as(&opts.dataset, opts.subset, opts.config.input)?;
    let dir = run_dir(&opts.out);
    crate::output::create_dir(&dir)?;
    let mut checkpoint = None;
    let trainer = if dir.join(CHECKPOINT).is_file() {
        let (t, file) = PriorTrainer::resume_with(&dir)?;
        checkpoint = Some(file);
        let want = (&opts.config, &opts.train, &data.names(), data.views_per_car);
        if (&t.meta.config, &t.meta.train, &t.meta.cars, t.meta.views_per_car) != want {
            return Err(ExperimentError::Config(format!(
                "{}: this run was started with other settings or cars; remove the folder to start afresh",
                dir.display()
            )));
        }
        t
    } else {
        PriorTrainer::new(opts.config.clone(), opts.train.clone(), &data)?
    };
    let run_opts = RunOptions {
        dir: Some(dir.clone()),
        steps: opts.train.steps,
        checkpoint_every: opts.checkpoint_every,
        mark_done: false,
    };
    let (trainer, summary) = if opts.train.adversarial.is_some() {
        // The CS236 variant: the pixel loss on the canonical views, D on the rest.
        let ckpt_path = dir.join(CHECKPOINT);
        let (mut trainer, mut cs236) =
            across_cars_trainers(trainer, &data, checkpoint.as_ref().map(|f| (f, ckpt_path.as_path())))?;
        let pixel = data.canonical_only();
        let mut run = AcrossCarsRun { trainer: &mut trainer, cs236: &mut cs236, pixel: &pixel };
        let summary = run_with(&mut run, &run_opts, "prior (cs236)", progress)?;
        (trainer, (summary.total_seconds, summary.last.map(|s| s.0.loss)))
    } else {
        let mut trainer = trainer;
        let summary = run_with(&mut PriorRun { trainer: &mut trainer, data: &data }, &run_opts, "prior", progress)?;
        (trainer, (summary.total_seconds, summary.last.map(|s| s.loss)))
    };
    let (total_seconds, last_loss) = summary;
    trainer.save_prior(&opts.out)?;
    let held = Split::load(&opts.dataset)?.held_out;
    let held_out = held
        .iter()
        .take(opts.eval_cars)
        .map(|car| Ok(car_metrics(car, &evaluate_feed_forward(&trainer.model, &opts.dataset, car)?)))
        .collect::<Result<Vec<_>>>()?;
    let mean = |f: fn(&CarMetrics) -> f64| finite_mean(held_out.iter().map(f));
    let report = PriorTrainReport {
        steps: trainer.meta.step,
        seconds: total_seconds,
        last_loss,
        novel_psnr: mean(|m| m.novel_psnr),
        novel_iou: mean(|m| m.novel_iou),
        canonical_psnr: mean(|m| m.canonical_psnr),
        held_out,
    };
    plot_losses(&dir.join(CSV), &opts.out.with_extension("losses.png"))?;
    // The loss log ships beside the prior (the run folder does not): a test replays its first steps.
    let csv =
        std::fs::read(dir.join(CSV)).map_err(|e| ExperimentError::File { path: dir.join(CSV), msg: e.to_string() })?;
    write(&opts.out.with_extension("losses.csv"), &csv)?;
    write(&card_path(&opts.out), card(opts, &trainer.meta, &report)?.as_bytes())?;
    Ok(report)
}

/// The metrics the card and the comparison keep of an evaluation.
pub fn car_metrics(car: &str, e: &Evaluation) -> CarMetrics {
    CarMetrics {
        car: car.into(),
        canonical_psnr: e.canonical_psnr,
        novel_psnr: e.novel_psnr,
        novel_ssim: e.novel_ssim,
        novel_iou: e.novel_iou,
        width_ratio: e.width_ratio,
        true_width_ratio: e.true_width_ratio,
    }
}

/// Feed-forward on a held-out car of `dataset`: its canonical view (0°) is
/// the input — for a sketch prior, the car's canonical sketch, as drawn —;
/// every truth angle is rendered from it; 0° is the supervised angle.
pub fn evaluate_feed_forward(model: &PriorModel, dataset: &Path, car: &str) -> Result<Evaluation> {
    let rig = Split::load(dataset)?.rig;
    let input = feed_forward_input(model, &rig, dataset, car)?;
    let truth = eval_views(dataset, car)?;
    let render = |cam: &Camera| -> Image { model.render(&input, cam).image };
    // The canonical metrics compare with the render (a sketch is not a picture of the car).
    let canonical = canonical_view(dataset, car)?;
    // 180° is left out of the novel means as well, as for every method the comparison
    // reports (the symmetric fits supervise it): novel = 45°, 90°, 225°, 270°.
    let width = width_views(dataset, car)?;
    Ok(evaluate_with(&render, &truth, Some(&canonical), &[0.0, 180.0]).with_widths(&render, width.as_deref()))
}

/// A held-out car's input at 0° for `model`: its canonical render, or for a
/// sketch prior its canonical sketch read as a drawing (as drawn, in its own colours).
pub fn feed_forward_input(model: &PriorModel, rig: &Rig, dataset: &Path, car: &str) -> Result<InputView> {
    let camera = rig.camera(0.0);
    let image = match model.cfg.input {
        InputStyle::Photo => canonical_view(dataset, car)?,
        InputStyle::Sketch => {
            let path = dataset.join(car).join("canonical-sketch").join("canonical.png");
            let drawing = Drawing::of(&canonical_sketch(dataset, car)?, &path)
                .map_err(|e| ExperimentError::Config(e.to_string()))?;
            DrawingInput::new(&drawing, camera.width, None).image
        }
    };
    Ok(InputView { camera, image })
}

fn plot_losses(csv: &Path, png: &Path) -> Result<()> {
    let text =
        std::fs::read_to_string(csv).map_err(|e| ExperimentError::File { path: csv.into(), msg: e.to_string() })?;
    let points: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut c = l.split(',');
            Some((c.next()?.parse().ok()?, c.next()?.parse().ok()?))
        })
        .collect();
    let series = [Series { name: "multi-view pixel loss".into(), points, ..Series::default() }];
    lines(png, "Prior training", "step", "L2 (random background)", &series, Scale::Log)
}

/// The model card: data (dataset seed, exact cars), command, seed, commit, wall time, metrics.
fn card(opts: &PriorTrainOptions, meta: &PriorMeta, r: &PriorTrainReport) -> Result<String> {
    let mut s = String::new();
    let name = opts.out.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    writeln!(s, "# Model card: `{name}`\n")?;
    let loss = if meta.train.adversarial.is_some() {
        "as the paper's CS236 baseline (Sec. 2.10): the canonical-view pixel loss plus a conditional adversarial loss on generated views at other poses"
    } else {
        "with the multi-view pixel loss"
    };
    writeln!(
        s,
        "A car prior for svrf: a radiance field conditioned on one input view ({} conditioning), trained {loss}.\n",
        meta.config.conditioning.name()
    )?;
    writeln!(s, "- Command: `{}`", opts.command)?;
    writeln!(s, "- Commit: {}", opts.commit)?;
    writeln!(s, "- Seed: {} (weights and training stream)", meta.train.seed)?;
    writeln!(s, "- Steps: {}; wall time {:.0} s on this machine", r.steps, r.seconds)?;
    writeln!(s, "- Last training loss: {}", r.last_loss.map_or("-".into(), |l| format!("{l:.5}")))?;
    writeln!(s, "- Input size: {0}×{0}", meta.image_size)?;
    writeln!(s, "\n## Data\n")?;
    writeln!(
        s,
        "- Dataset: `{}`, seed {} (procedural cars are deterministic per (seed, index))",
        opts.dataset.display(),
        meta.dataset_seed
    )?;
    let views = meta.views_per_car.map_or("all".into(), |v| v.to_string());
    writeln!(s, "- Views per car: the canonical view and {views} random views")?;
    writeln!(s, "- {} train cars: {}", meta.cars.len(), meta.cars.join(", "))?;
    writeln!(
        s,
        "\n## Settings\n\n```json\n{}\n```",
        serde_json::to_string_pretty(&(&meta.config, &meta.train)).expect("serialisable")
    )?;
    let input = match meta.config.input {
        InputStyle::Photo => "the canonical view at 0°",
        InputStyle::Sketch => "the canonical sketch at 0°, as drawn; canonical PSNR against the render",
    };
    writeln!(s, "\n## Feed-forward on held-out cars (input: {input})\n")?;
    writeln!(s, "Novel angles: 45°, 90°, 225°, 270° (no loss saw any view of these cars; 180° is left out as in every comparison, where the symmetric fits supervise it).\n")?;
    writeln!(s, "| car | canonical PSNR | novel PSNR | novel SSIM | novel IoU | width ratio (truth) |")?;
    writeln!(s, "|---|---|---|---|---|---|")?;
    for m in &r.held_out {
        writeln!(
            s,
            "| {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.2} ({:.2}) |",
            m.car, m.canonical_psnr, m.novel_psnr, m.novel_ssim, m.novel_iou, m.width_ratio, m.true_width_ratio
        )?;
    }
    writeln!(s, "| **mean** | {:.2} | {:.2} | | {:.3} | |", r.canonical_psnr, r.novel_psnr, r.novel_iou)?;
    writeln!(
        s,
        "\n![losses]({})",
        opts.out
            .with_extension("losses.png")
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    )?;
    Ok(s)
}

/// What `svrf fit --prior` reports (also `fit.json`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct PriorFitReport {
    pub mode: &'static str,
    pub prior: PathBuf,
    pub pose_deg: f32,
    pub seconds: f64,
    /// The input view re-rendered from the prior.
    pub input_psnr: f64,
    pub input_iou: f64,
}

/// Applies the prior in `prior` to `image` seen at `pose_deg` (feed-forward,
/// or fine-tuned on the image with `fine_tune`):
/// writes the fit folder `out` (checkpoint for `svrf render`/`eval`, the
/// Fig. 8 row with depth and opacity, a turntable GIF, `fit.json`).
pub fn fit_with_prior(
    prior: &Path,
    image: Image,
    pose_deg: f32,
    fine_tune: Option<&nerf::prior::finetune::FineTuneConfig>,
    reals: Option<&[gan::reals::RealView]>,
    out: &Path,
) -> Result<PriorFitReport> {
    let t0 = std::time::Instant::now();
    let (model, meta) = nerf::prior::train::load_prior(prior)?;
    let rig = geometry::rig::Rig::with_out_size(meta.image_size as u32);
    let mut fit = nerf::prior::fitted::PriorFit::new(model, meta, image, pose_deg, &rig)?;
    if let Some(cfg) = fine_tune {
        // With reals: `prior-finetune-adversarial`, the conditional adversarial loss beside the pixel loss.
        let mut adv = reals
            .map(|r| {
                let a = nerf::prior::AdversarialPrior::default();
                gan::prior::finetune::AdversarialFineTune::new(a, 4, r, &fit.input.image, pose_deg, &rig, cfg.seed)
            })
            .transpose()?;
        let extra = adv.as_mut().map(|a| a as &mut dyn nerf::prior::finetune::FineTuneTerm);
        nerf::prior::finetune::fine_tune_with(&mut fit, &rig, cfg, extra)?;
    }
    crate::output::create_dir(out)?;
    fit.save(out)?;
    let seconds = t0.elapsed().as_secs_f64();
    let back = nerf::render::Render::render(&fit, &fit.input.camera).image;
    let truth = fit.input.image.over(fit.model.cfg.background);
    let report = PriorFitReport {
        mode: match (fine_tune.is_some(), reals.is_some()) {
            (true, true) => "fine-tuned with the adversarial loss",
            (true, false) => "fine-tuned",
            _ => "feed-forward",
        },
        prior: prior.into(),
        pose_deg,
        seconds,
        input_psnr: geometry::metrics::psnr(&back, &truth),
        input_iou: geometry::metrics::silhouette_iou(&back, &fit.input.image),
    };
    let angles: Vec<f32> = geometry::rig::EVAL_ANGLES.iter().map(|a| a + pose_deg).collect();
    crate::output::write_views(&fit, &rig, &angles, &out.join("views.png"), true, Some(&out.join("turntable.gif")), 4)?;
    write(&out.join("fit.json"), serde_json::to_string_pretty(&report).expect("serialisable").as_bytes())?;
    Ok(report)
}

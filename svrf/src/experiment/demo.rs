//! `svrf demo`, the main job: the paper's experiment (a) against (b) on one
//! held-out car, and beside it the answer svrf gives today, the default
//! prior feed-forward and fine-tuned on the same car. The report leads with
//! that comparison.
//!
//! The held-out car is the first held-out car of the shipped priors' dataset
//! (seed 0, car 317), so no prior in use trained on it (the comparison
//! checks); the discriminator's reals are the first train cars of the same
//! fleet (`DatasetConfig::train_cars`).

use super::compare::{run_compare, CompareConfig, CompareSummary, Method};
use super::paper::{generate_once, run_paper, PaperSummary};
use super::PaperConfig;
use crate::error::{ExperimentError, Result};
use crate::fit::drawing::{fit_drawing, DrawingFitReport};
use crate::output::write;
use nerf::prior::finetune::FineTuneConfig;
use nerf::run::Progress;
use scene::dataset::cars::DatasetConfig;
use scene::doodle::Doodle;
use std::fmt::Write as _;
use std::path::PathBuf;

/// The demo's settings.
#[derive(Clone, Debug)]
pub struct DemoConfig {
    /// The experiment (a) vs (b); its `dataset` is made here.
    pub paper: PaperConfig,
    /// Train cars whose views the discriminator sees.
    pub train_cars: usize,
    /// The fleet index of the held-out car (the priors' first held-out car).
    pub held_out_index: usize,
    /// The default prior.
    pub prior: PathBuf,
    pub finetune: FineTuneConfig,
    /// The sketch prior, applied to one quick drawing (`drawing::doodle`, seed
    /// `drawing_seed`) and fine-tuned on its silhouette; None: no drawing.
    pub sketch_prior: Option<PathBuf>,
    pub drawing_seed: u64,
}

/// What the demo measured.
pub struct DemoSummary {
    pub paper: PaperSummary,
    /// The prior rows (`OUT/prior/summary.json`).
    pub prior: CompareSummary,
    /// The drawing's fit (`OUT/drawing/`).
    pub drawing: Option<DrawingFitReport>,
}

/// Runs the demo into `cfg.paper.out`.
pub fn run_demo(cfg: &DemoConfig, progress: &mut dyn Progress) -> Result<DemoSummary> {
    if !cfg.prior.is_file() {
        return Err(ExperimentError::Config(format!(
            "{}: the default prior is missing; run from the repository's root, or pass --prior FILE",
            cfg.prior.display()
        )));
    }
    let out = &cfg.paper.out;
    crate::output::create_dir(out)?;
    let data = out.join("cars");
    let dataset = DatasetConfig {
        cars: cfg.held_out_index + 1,
        held_out: 1,
        train_cars: Some(cfg.train_cars),
        seed: 0,
        ..DatasetConfig::default()
    };
    generate_once(&data, &dataset, progress)?;
    let paper_cfg = PaperConfig { cars: 1, dataset: Some(data.clone()), ..cfg.paper.clone() };
    let paper = run_paper(&paper_cfg, "svrf demo", progress)?;
    let compare = CompareConfig {
        paper: PaperConfig { cars: 1, dataset: Some(data), out: out.join("prior"), ..cfg.paper.clone() },
        seeds: 1,
        methods: vec![Method::PriorGlobalFeedforward, Method::PriorFinetune],
        prior_global: cfg.prior.clone(),
        prior_pixel: cfg.prior.clone(),
        prior_cs236: cfg.prior.clone(),
        prior_finetune: cfg.prior.clone(),
        finetune: cfg.finetune.clone(),
        meshes: Vec::new(),
        front: scene::import::Front::PlusZ,
        input_pose: 0.0,
        input: nerf::prior::sketch::InputStyle::Photo,
        prior_sketch: cfg.prior.clone(),
    };
    let prior = run_compare(&compare, progress)?;
    let drawing = match &cfg.sketch_prior {
        Some(p) => Some(draw_a_car(cfg, p, progress)?),
        None => None,
    };
    lead_report(cfg, &paper, &prior, drawing.as_ref())?;
    Ok(DemoSummary { paper, prior, drawing })
}

/// One quick drawing (`OUT/drawing/drawing.png`) to a car with the sketch prior.
fn draw_a_car(cfg: &DemoConfig, prior: &std::path::Path, progress: &mut dyn Progress) -> Result<DrawingFitReport> {
    if !prior.is_file() {
        return Err(ExperimentError::Config(format!(
            "{}: the sketch prior is missing; run from the repository's root, or pass --sketch-prior FILE",
            prior.display()
        )));
    }
    let dir = cfg.paper.out.join("drawing");
    crate::output::create_dir(&dir)?;
    let page = Doodle::random(cfg.drawing_seed).draw(cfg.drawing_seed);
    page.save_png(&dir.join("drawing.png"))?;
    progress.note(&format!("a drawing to a car: fine-tuning {} on its silhouette", prior.display()));
    fit_drawing(prior, &dir.join("drawing.png"), 0.0, Some(&cfg.finetune), &dir)
}

/// Puts the four-way comparison at the top of `report.md`.
fn lead_report(
    cfg: &DemoConfig,
    paper: &PaperSummary,
    prior: &CompareSummary,
    drawing: Option<&DrawingFitReport>,
) -> Result<()> {
    let path = cfg.paper.out.join("report.md");
    let rest =
        std::fs::read_to_string(&path).map_err(|e| ExperimentError::File { path: path.clone(), msg: e.to_string() })?;
    let car = &paper.cars[0];
    let mut s = String::new();
    writeln!(s, "# svrf demo: one view of {} to a car\n", car.name)?;
    writeln!(s, "The same held-out car four ways. Novel views: 45°, 90°, 225°, 270°, which no loss saw.\n")?;
    writeln!(
        s,
        "| method | canonical PSNR | novel PSNR | novel SSIM | novel IoU | width ratio (truth {:.2}) | seconds |",
        car.pixel.eval.true_width_ratio
    )?;
    writeln!(s, "|---|---|---|---|---|---|---|")?;
    let per_scene =
        [("(a) pixel loss, per scene", &car.pixel), ("(b) pixel + adversarial, per scene", &car.adversarial)];
    for (label, r) in per_scene {
        let e = &r.eval;
        writeln!(
            s,
            "| {label} | {:.2} | {:.2} | {:.3} | {:.3} | {:.2} | {:.0} |",
            e.canonical_psnr, e.novel_psnr, e.novel_ssim, e.novel_iou, e.width_ratio, r.seconds
        )?;
    }
    let rows = [("prior, feed-forward", Method::PriorGlobalFeedforward), ("prior, fine-tuned", Method::PriorFinetune)];
    for (label, m) in rows {
        let f = prior.mean(m);
        writeln!(
            s,
            "| {label} (`{}`) | {:.2} | {:.2} | {:.3} | {:.3} | {:.2} | {:.1} |",
            cfg.prior.display(),
            f.canonical_psnr,
            f.novel_psnr,
            f.novel_ssim,
            f.novel_iou,
            f.width_ratio,
            f.seconds_per_car
        )?;
    }
    writeln!(s, "\n![the prior's views](prior/{0}/grid.png)\n\nRows: truth, the prior feed-forward, fine-tuned; columns 0°, 45°, 90°, 180°, 225°, 270°.\n", car.name)?;
    if let (Some(d), Some(p)) = (drawing, &cfg.sketch_prior) {
        writeln!(s, "## A quick drawing to a car (the paper's Fig. 1 goal)\n")?;
        writeln!(
            s,
            "`{}`, {} in {:.1} s ({} colours): the side view follows the drawing's silhouette (IoU {:.3}); \
             from the front the car is {:.2} of its side width.\n",
            p.display(),
            d.mode,
            d.seconds,
            d.colours,
            d.silhouette_iou,
            d.width_ratio
        )?;
        writeln!(s, "![the drawing](drawing/drawing.png) ![turntable](drawing/turntable.gif)\n")?;
        writeln!(s, "![its views](drawing/views.png)\n\nColumns 0°, 45°, 90°, 180°, 225°, 270°; rows: colour, depth, opacity.\n")?;
    }
    writeln!(s, "The paper's runs follow.\n")?;
    write(&path, format!("{s}\n{rest}").as_bytes())?;
    crate::report::html::write_report_html(&cfg.paper.out, "svrf demo")
}

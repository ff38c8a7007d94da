//! `svrf experiment paper`: the paper's experiment (Sec. 2.11, Figs. 8–11)
//! on K held-out cars (`svrf::experiment::paper`). Parses arguments and calls it.

use crate::adv_args::AdvArgs;
use crate::progress::Bars;
use anyhow::{Context, Result};
use gan::config::AdvInit;
use nerf::config::Preset;
use nerf::prior::sketch::InputStyle;
use scene::procedural::CarKind;
use std::path::PathBuf;
use svrf::experiment::compare::{run_compare, CompareConfig, Method};
use svrf::experiment::heldout::sets::{SetConfig, SetKind, SetSplit};
use svrf::experiment::heldout::{run_heldout, HeldOutConfig, Pose, PriorPaths, DEFAULT_METHODS};
use svrf::experiment::paper::run_paper;
use svrf::experiment::PaperConfig;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    which: Which,
}

#[derive(clap::Subcommand)]
// One value a process, parsed once: its size does not matter.
#[allow(clippy::large_enum_variant)]
enum Which {
    /// Sec. 2.11: pixel loss (2000 steps) against pixel + adversarial loss (400 steps) on K held-out cars.
    Paper(PaperArgs),
    /// Every method that turns one view into a car (per-scene fits and the shipped priors) on the same held-out cars,
    /// beside the baselines; with --set, the held-out test sets.
    Compare(CompareArgs),
}

#[derive(clap::Args)]
struct CompareArgs {
    #[command(flatten)]
    paper: PaperArgs,
    /// Seeds per car of the per-scene methods (the feed-forward priors are deterministic).
    #[arg(long, default_value_t = 1)]
    seeds: usize,
    /// The rows to run [default: all].
    #[arg(long, value_enum, value_delimiter = ',')]
    methods: Vec<Method>,
    /// The global-conditioning prior.
    #[arg(long, default_value = "models/prior-global.safetensors")]
    prior_global: PathBuf,
    /// The pixel-aligned prior.
    #[arg(long, default_value = "models/prior-pixel.safetensors")]
    prior_pixel: PathBuf,
    /// The CS236 variant's prior (`svrf prior train --loss cs236`).
    #[arg(long, default_value = "models/prior-cs236.safetensors")]
    prior_cs236: PathBuf,
    /// The prior `prior-finetune` starts from.
    #[arg(long, default_value = "models/prior.safetensors")]
    prior_finetune: PathBuf,
    /// Evaluate on these meshes (OBJ, glTF, GLB), rendered like our cars, instead of procedural cars [--cars: all of them].
    #[arg(long, num_args = 1..)]
    meshes: Vec<PathBuf>,
    /// Where the meshes' front points: +z, -z, +x or -x.
    #[arg(long, default_value = "+z")]
    front: scene::import::Front,
    /// The input view's ring angle (0: the canonical side view); other angles are for the prior methods.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    input_pose: f32,
    /// The prior rows' input: the canonical render (photo), or the car's canonical sketch (sketch: the sketch prior's rows).
    #[arg(long, value_enum, default_value_t = InputStyle::Photo)]
    input: InputStyle,
    /// The sketch prior (`svrf prior train --input sketch`), for --input sketch.
    #[arg(long, default_value = "models/prior-sketch.safetensors")]
    prior_sketch: PathBuf,
    /// A held-out test set instead of the per-scene comparison: the priors and the
    /// baselines on procedural cars, a held-out kind, or real meshes (`svrf::experiment::heldout`).
    #[arg(long, value_enum)]
    set: Option<SetKind>,
    /// With --set: which part (validation: for choosing settings; test: once per shipped prior; ood: meshes that are not cars).
    #[arg(long, value_enum, default_value_t = SetSplit::Validation, requires = "set")]
    split: SetSplit,
    /// With --set kinds: the kind no prior in use trained on.
    #[arg(long, value_enum, default_value_t = CarKind::Van, requires = "set")]
    kind: CarKind,
    /// With --set: input poses, AZIMUTH[:ELEVATION] in degrees (e.g. 0,30:15), or `sweep`
    /// (azimuths 0, 30, 60, 90, 135, 180 at elevations 0, 15, 30) [default: 0].
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, requires = "set")]
    poses: Vec<String>,
    /// With --set meshes: the folder the mesh list's paths are relative to.
    #[arg(long, default_value = "../shared/data/real")]
    real_data: PathBuf,
    /// With --set meshes: the committed list of real meshes, by family and split.
    #[arg(long, default_value = "eval/real-meshes.toml")]
    mesh_list: PathBuf,
}

/// `--poses`: `sweep`, or AZIMUTH[:ELEVATION] each.
fn parse_poses(items: &[String]) -> Result<Vec<Pose>> {
    if items.is_empty() {
        return Ok(vec![Pose::CANONICAL]);
    }
    let mut poses = Vec::new();
    for item in items {
        if item == "sweep" {
            poses.extend(Pose::sweep());
            continue;
        }
        let (az, el) = item.split_once(':').unwrap_or((item, "0"));
        let num = |t: &str| t.trim().parse::<f32>().with_context(|| format!("--poses {item:?}: {t:?} is not a number"));
        poses.push(Pose { azimuth_deg: num(az)?, elevation_deg: num(el)? });
    }
    Ok(poses)
}

/// Each flag overrides `PaperConfig::default()` only when given.
#[derive(clap::Args)]
struct PaperArgs {
    /// Held-out cars to fit (the paper: 1) [default: 3].
    #[arg(long)]
    cars: Option<usize>,
    /// Held-out cars to pass over first (car k keeps seed + k): run a larger experiment one car at a time [default: 0].
    #[arg(long)]
    skip_cars: Option<usize>,
    /// A dataset from `svrf dataset` (default: generate one into OUT/cars).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Cars to generate when no --dataset is given [default: 60].
    #[arg(long)]
    dataset_cars: Option<usize>,
    /// Generator preset [default: fast].
    #[arg(long, value_enum)]
    preset: Option<Preset>,
    /// Steps of run (a), pixel loss only [default: 2000; compare: 500].
    #[arg(long)]
    pixel_steps: Option<u64>,
    /// Steps of run (b), pixel + adversarial loss [default: 400; compare: 150].
    #[arg(long)]
    adv_steps: Option<u64>,
    /// Where run (b) starts [default: scratch, the paper's].
    #[arg(long, value_enum)]
    adv_init: Option<AdvInit>,
    #[command(flatten)]
    adv: AdvArgs,
    /// Steps between checkpoints [default: 100].
    #[arg(long)]
    checkpoint_every: Option<u64>,
    /// Random seed (car k uses seed + k) [default: 0].
    #[arg(long)]
    seed: Option<u64>,
    /// Output folder [default: out/experiment; compare: out/compare].
    #[arg(long)]
    out: Option<PathBuf>,
}

impl PaperArgs {
    fn config(&self) -> Result<PaperConfig> {
        self.config_over(PaperConfig::default())
    }

    /// `d` with the given flags applied.
    fn config_over(&self, d: PaperConfig) -> Result<PaperConfig> {
        Ok(PaperConfig {
            cars: self.cars.unwrap_or(d.cars),
            skip_cars: self.skip_cars.unwrap_or(d.skip_cars),
            dataset: self.dataset.clone(),
            dataset_cars: self.dataset_cars.unwrap_or(d.dataset_cars),
            preset: self.preset.unwrap_or(d.preset),
            pixel_steps: self.pixel_steps.unwrap_or(d.pixel_steps),
            adv_steps: self.adv_steps.unwrap_or(d.adv_steps),
            adv_init: self.adv_init.unwrap_or(d.adv_init),
            adv: self.adv.config_over(d.adv.clone())?,
            checkpoint_every: self.checkpoint_every.unwrap_or(d.checkpoint_every),
            seed: self.seed.unwrap_or(d.seed),
            out: self.out.clone().unwrap_or(d.out),
        })
    }
}

pub fn run(a: &Args) -> Result<()> {
    let p = match &a.which {
        Which::Paper(p) => p,
        Which::Compare(c) => return compare(c),
    };
    let cfg = p.config()?;
    let _lock = svrf::lock::OutLock::acquire(&cfg.out)?;
    let summary = run_paper(&cfg, "svrf experiment paper", &mut Bars::default())?;
    println!("{}", summary.verdict);
    println!("report: {}", cfg.out.join("report.md").display());
    Ok(())
}

fn compare(c: &CompareArgs) -> Result<()> {
    anyhow::ensure!(c.paper.skip_cars.is_none(), "--skip-cars is an option of `svrf experiment paper`");
    if let Some(set) = c.set {
        return heldout(c, set);
    }
    let mut paper = c.paper.config_over(svrf::experiment::compare::paper_defaults())?;
    if !c.meshes.is_empty() && c.paper.cars.is_none() {
        paper.cars = c.meshes.len();
    }
    let methods = match (c.methods.is_empty(), c.input) {
        (false, _) => c.methods.clone(),
        (true, InputStyle::Photo) => Method::ALL.to_vec(),
        (true, InputStyle::Sketch) => vec![Method::PriorPixelFeedforward, Method::PriorFinetune],
    };
    let cfg = CompareConfig {
        paper,
        seeds: c.seeds,
        methods,
        prior_global: crate::models::resolve(&c.prior_global),
        prior_pixel: crate::models::resolve(&c.prior_pixel),
        prior_cs236: crate::models::resolve(&c.prior_cs236),
        prior_finetune: crate::models::resolve(&c.prior_finetune),
        finetune: nerf::prior::finetune::FineTuneConfig::default(),
        meshes: c.meshes.clone(),
        front: c.front,
        input_pose: c.input_pose,
        input: c.input,
        prior_sketch: crate::models::resolve(&c.prior_sketch),
    };
    let _lock = svrf::lock::OutLock::acquire(&cfg.paper.out)?;
    let summary = run_compare(&cfg, &mut Bars::default())?;
    for &m in &cfg.methods {
        let r = summary.mean(m);
        println!(
            "{:<26} novel PSNR {:.2} dB  novel IoU {:.3}  canonical {:.2} dB  {:.1} s/car",
            m.name(),
            r.novel_psnr,
            r.novel_iou,
            r.canonical_psnr,
            r.seconds_per_car
        );
    }
    println!("report: {}", cfg.paper.out.join("report.md").display());
    Ok(())
}

fn heldout(c: &CompareArgs, set: SetKind) -> Result<()> {
    anyhow::ensure!(
        c.paper.dataset.is_none() && c.meshes.is_empty() && c.input == InputStyle::Photo && c.input_pose == 0.0,
        "--set makes its own cars and inputs: drop --dataset, --meshes, --input and --input-pose (use --poses)"
    );
    let out = c.paper.out.clone().unwrap_or_else(|| PathBuf::from(format!("out/heldout-{}", set.name())));
    let cfg = HeldOutConfig {
        set: SetConfig {
            kind: set,
            split: c.split,
            cars: c.paper.cars,
            seed: c.paper.seed.unwrap_or(0),
            held_out_kind: c.kind,
            mesh_list: c.mesh_list.clone(),
            real_data: c.real_data.clone(),
        },
        poses: parse_poses(&c.poses)?,
        methods: if c.methods.is_empty() { DEFAULT_METHODS.to_vec() } else { c.methods.clone() },
        priors: PriorPaths {
            global: crate::models::resolve(&c.prior_global),
            pixel: crate::models::resolve(&c.prior_pixel),
            cs236: crate::models::resolve(&c.prior_cs236),
            default: crate::models::resolve(&c.prior_finetune),
        },
        finetune: nerf::prior::finetune::FineTuneConfig::default(),
        out,
        command: std::env::args().collect::<Vec<_>>().join(" "),
    };
    let _lock = svrf::lock::OutLock::acquire(&cfg.out)?;
    let s = run_heldout(&cfg, &mut Bars::default())?;
    for (k, p) in s.poses.iter().enumerate() {
        for &m in &cfg.methods {
            if let Some(r) = s.at(k, m) {
                println!(
                    "{:>4}°/{:>2}° {:<26} novel PSNR {:.2} dB  novel IoU {:.3}  width {:.2} (truth {:.2})",
                    p.pose.azimuth_deg,
                    p.pose.elevation_deg,
                    m.name(),
                    r.mean.novel_psnr,
                    r.mean.novel_iou,
                    r.mean.width_ratio,
                    r.mean.truth_width_ratio
                );
            }
        }
    }
    println!("report: {}", cfg.out.join("report.md").display());
    Ok(())
}

//! `svrf fit`: its arguments, their mapping to a [`svrf::fit::Request`],
//! and one call to [`svrf::fit::run`].

use crate::adv_args::AdvArgs;
use crate::progress::Bars;
use anyhow::Result;
use nerf::config::{FitConfig, Preset};
use nerf::prior::finetune::FineTuneConfig;
use std::path::PathBuf;
use svrf::fit::{Common, Photo, Request};
use svrf::input::photo::{Framing, Hint};

/// The background the training images are composited on.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Background {
    /// Our renders.
    Black,
    /// SRN and NeRF-synthetic scenes.
    White,
}

#[derive(clap::Args)]
pub struct Args {
    /// One image of the object (its canonical view): one of our renders, or a photo on any background (the object is found from alpha, --mask, --box or automatically).
    #[arg(long, conflicts_with = "views")]
    image: Option<PathBuf>,
    /// The image's pose on the ring, degrees (0: the canonical side view).
    #[arg(long, default_value_t = 0.0)]
    pose: f32,
    /// A NeRF-synthetic folder (transforms.json) of posed views to fit instead.
    #[arg(long)]
    views: Option<PathBuf>,
    /// With --views: leave out this frame (by index) and report its PSNR.
    #[arg(long)]
    hold_out: Option<usize>,
    /// With --views: area-resize every view (and its camera) to 1/N of its size.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    downscale: u32,
    /// With --views: the radius of the sphere around the scene, in the poses'
    /// units; each camera samples its distance to the centre ± this
    /// [default: from the poses, the sphere through the image corners].
    #[arg(long)]
    bound: Option<f32>,
    /// The generator preset [default: fast].
    #[arg(long, value_enum)]
    preset: Option<Preset>,
    #[arg(long, value_enum, default_value = "black")]
    background: Background,
    /// How --image is framed: `object` crops around the object (default for
    /// per-scene fits); `keep` keeps the photo's framing (default with
    /// --prior, whose training views frame a car at the ring's distance).
    #[arg(long, value_enum)]
    framing: Option<Framing>,
    /// The object lies in this box of --image, in pixels: x0,y0,x1,y1 (GrabCut starts from it).
    #[arg(long, value_delimiter = ',', conflicts_with = "mask")]
    r#box: Option<Vec<u32>>,
    /// A mask of --image's size: the object is where it is bright (or opaque).
    #[arg(long)]
    mask: Option<PathBuf>,
    /// Training steps (default: the preset's, twice that with --views; on --resume, the checkpoint's).
    #[arg(long)]
    steps: Option<u64>,
    /// Weighted L2 of eqs. (5)–(6) with this β (the paper tried 9).
    #[arg(long)]
    beta: Option<f32>,
    /// Random seed [default: the preset's, 0].
    #[arg(long)]
    seed: Option<u64>,
    /// Learning rates and sampling (default: the preset's).
    #[arg(long)]
    lr_init: Option<f64>,
    #[arg(long)]
    lr_final: Option<f64>,
    /// Rays per step, drawn from all training pixels (0: all).
    #[arg(long)]
    rays_per_step: Option<usize>,
    /// Samples per ray of the coarse network (at least 2).
    #[arg(long, value_parser = at_least_two)]
    samples: Option<usize>,
    /// Skip samples in empty space with an occupancy grid (nerfacc-style, `nerf::occupancy`):
    /// a multi-view fit takes about half the time for the same quality (docs/perf/journal.md, "Fewer samples").
    #[arg(long, conflicts_with_all = ["adversarial", "prior"])]
    occupancy_grid: bool,
    /// Output folder (checkpoint, check view, fit.json, losses.csv).
    #[arg(long)]
    out: PathBuf,
    /// Continue from the checkpoint in this folder.
    #[arg(long)]
    resume: Option<PathBuf>,
    #[arg(long, default_value_t = 250)]
    checkpoint_every: u64,
    /// Time every autodiff op of the fit and print where the steps' time went.
    #[arg(long, conflicts_with_all = ["adversarial", "prior"])]
    profile_ops: bool,
    /// Add the adversarial loss (Fig. 2): needs --image and --dataset.
    #[arg(long, requires = "dataset", requires = "image")]
    adversarial: bool,
    /// A dataset from `svrf dataset`: the discriminator's real views come from its train cars.
    #[arg(long)]
    dataset: Option<PathBuf>,
    #[command(flatten)]
    adv: AdvArgs,
    /// Apply a trained prior (`svrf prior train`, e.g. models/prior.safetensors) to --image instead of fitting from scratch.
    #[arg(long, requires = "image", conflicts_with_all = ["views", "adversarial", "resume"])]
    prior: Option<PathBuf>,
    /// With --prior: fine-tune it on the image (latent code, then weights; the mirrored view too unless --symmetry false).
    #[arg(long, requires = "prior")]
    fine_tune: bool,
    /// With --fine-tune: λ of the L2 pull to the prior's weights (0: none).
    #[arg(long, requires = "fine_tune")]
    pull: Option<f64>,
    /// With --fine-tune: steps on the latent code alone, then on the weights [default: the FineTuneConfig's].
    #[arg(long, requires = "fine_tune")]
    latent_steps: Option<u64>,
    #[arg(long, requires = "fine_tune")]
    weight_steps: Option<u64>,
    #[arg(long, requires = "fine_tune")]
    lr_latent: Option<f64>,
    /// With --fine-tune: weight of the prior's own renders at the unsupervised angles (0: none).
    #[arg(long, requires = "fine_tune")]
    render_pull: Option<f64>,
}

/// The preset's configuration with the given flags applied.
fn config(a: &Args) -> FitConfig {
    let preset = a.preset.unwrap_or_default();
    let mut c = if a.views.is_some() { FitConfig::preset_for_views(preset) } else { FitConfig::preset(preset) };
    c.seed = a.seed.unwrap_or(c.seed);
    c.model.background = match a.background {
        Background::Black => [0.0; 3],
        Background::White => [1.0; 3],
    };
    c.train.weighted_beta = a.beta;
    let t = &mut c.train;
    (t.steps, t.lr_init, t.lr_final) =
        (a.steps.unwrap_or(t.steps), a.lr_init.unwrap_or(t.lr_init), a.lr_final.unwrap_or(t.lr_final));
    t.rays_per_step = a.rays_per_step.unwrap_or(t.rays_per_step);
    c.model.coarse_samples = a.samples.unwrap_or(c.model.coarse_samples);
    if a.occupancy_grid {
        // Without early stopping, which buys almost nothing on our fields (docs/perf/journal.md).
        c.model.occupancy = Some(nerf::occupancy::OccupancyConfig { early_stop: 0.0, ..Default::default() });
    }
    c
}

/// Where the object is in --image, as --box and --mask say.
fn photo(a: &Args) -> Result<Photo> {
    let hint = match (&a.r#box, &a.mask) {
        (Some(b), _) => {
            anyhow::ensure!(b.len() == 4, "--box needs four numbers x0,y0,x1,y1, not {}", b.len());
            Hint::Box([b[0], b[1], b[2], b[3]])
        }
        (None, Some(m)) => Hint::Mask(m.clone()),
        (None, None) => Hint::None,
    };
    Ok(Photo { hint, framing: a.framing })
}

/// --fine-tune's settings over the FineTuneConfig's defaults.
fn fine_tune(a: &Args) -> Option<FineTuneConfig> {
    a.fine_tune.then(|| {
        let d = FineTuneConfig::default();
        FineTuneConfig {
            symmetry: a.adv.symmetry.unwrap_or(d.symmetry),
            pull: a.pull.unwrap_or(d.pull),
            render_pull: a.render_pull.unwrap_or(d.render_pull),
            latent_steps: a.latent_steps.unwrap_or(d.latent_steps),
            weight_steps: a.weight_steps.unwrap_or(d.weight_steps),
            lr_latent: a.lr_latent.unwrap_or(d.lr_latent),
            seed: a.seed.unwrap_or(d.seed),
            ..d
        }
    })
}

/// The request the arguments make.
fn request(a: &Args) -> Result<Request> {
    anyhow::ensure!(a.downscale == 1 || a.views.is_some(), "--downscale resizes the views of --views DIR");
    anyhow::ensure!(
        a.bound.is_none() || a.views.is_some(),
        "--bound is the scene bound of --views DIR (an image is framed as our normalised object)"
    );
    Ok(match (&a.prior, &a.image, &a.views) {
        (Some(prior), Some(image), _) => Request::Prior {
            prior: crate::models::resolve(prior),
            image: image.clone(),
            pose_deg: a.pose,
            fine_tune: fine_tune(a),
            adversarial: a.adversarial,
            dataset: a.dataset.clone(),
            photo: photo(a)?,
        },
        (None, Some(image), _) if a.adversarial => Request::Adversarial {
            image: image.clone(),
            dataset: a.dataset.clone().ok_or_else(|| anyhow::anyhow!("--adversarial needs --dataset DIR"))?,
            adv: a.adv.config()?,
            photo: photo(a)?,
        },
        (None, Some(image), _) => Request::Image {
            image: image.clone(),
            pose_deg: a.pose,
            symmetry: a.adv.symmetry.unwrap_or(false),
            photo: photo(a)?,
        },
        (None, None, Some(dir)) => {
            Request::Views { dir: dir.clone(), hold_out: a.hold_out, downscale: a.downscale, bound: a.bound }
        }
        _ => anyhow::bail!("give --image IMG or --views DIR"),
    })
}

pub fn run(a: &Args) -> Result<()> {
    let request = request(a)?;
    let common = Common {
        config: config(a),
        preset_given: a.preset.is_some(),
        steps: a.steps,
        resume: a.resume.clone(),
        out: a.out.clone(),
        checkpoint_every: a.checkpoint_every,
        profile_ops: a.profile_ops,
    };
    let _lock = svrf::lock::OutLock::acquire(&common.out)?;
    let outcome = svrf::fit::run(&request, &common, &mut Bars::default())?;
    println!("{}", outcome.summary(&a.out));
    Ok(())
}

fn at_least_two(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 2 => Ok(n),
        _ => Err("must be a whole number ≥ 2".into()),
    }
}

//! `svrf fit`: fits a radiance field to one image (its canonical view) or to
//! a folder of posed views with the pixel loss, or with `--adversarial` the
//! paper's pixel + adversarial loss. Parses arguments and calls
//! `nerf::fit` / `svrf::fit::adversarial`.

use crate::adv_args::AdvArgs;
use crate::progress::Bars;
use anyhow::{Context, Result};
use geometry::rig::Rig;
use nerf::config::{FitConfig, Preset};
use nerf::fit::FitSource;
use std::path::PathBuf;
use svrf::input::photo::{prepare_image_with, Framing, Hint};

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

/// `image` made into a `size`-px view (framing `--framing`, else
/// `default`), the object found as `--box`/`--mask` say; the mask used is
/// written to `OUT/input_mask.png` at the photo's resolution.
fn prepare(a: &Args, image: &std::path::Path, size: u32, default: Framing) -> Result<geometry::image::Image> {
    let hint = match (&a.r#box, &a.mask) {
        (Some(b), _) => {
            anyhow::ensure!(b.len() == 4, "--box needs four numbers x0,y0,x1,y1, not {}", b.len());
            Hint::Box([b[0], b[1], b[2], b[3]])
        }
        (None, Some(m)) => Hint::Mask(m.clone()),
        (None, None) => Hint::None,
    };
    let p = prepare_image_with(image, size, a.framing.unwrap_or(default), &hint)?;
    p.notes.iter().for_each(|n| eprintln!("input: {n}"));
    if let Some(mask) = &p.mask {
        std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
        let path = a.out.join("input_mask.png");
        mask.save_png(&path)?;
        eprintln!("input: the mask used → {}", path.display());
    }
    Ok(p.image)
}

fn run_adversarial(a: &Args, image: &std::path::Path, dataset: &std::path::Path) -> Result<()> {
    let mut tr =
        svrf::fit::adversarial::adversarial_trainer(config(a), a.adv.config()?, dataset, a.resume.as_deref(), a.steps)
            .with_context(|| {
                a.resume.as_ref().map_or("starting".into(), |d| format!("resuming from {}", d.display()))
            })?;
    let canonical = prepare(a, image, tr.cfg.rig.out_size, Framing::Object)?;
    let r = svrf::fit::adversarial::fit_adversarial(
        &mut tr,
        &canonical,
        dataset,
        &a.out,
        a.checkpoint_every,
        &mut Bars::default(),
    )
    .context("adversarial training stopped")?;
    println!(
        "input view: PSNR {:.2} dB after {} adversarial steps in {:.1} s; checkpoint {}, losses {}",
        r.input_psnr,
        r.steps,
        r.seconds,
        r.checkpoint.display(),
        r.losses.display()
    );
    Ok(())
}

fn run_prior(a: &Args, prior: &std::path::Path, image: &std::path::Path) -> Result<()> {
    anyhow::ensure!(a.pose.is_finite(), "--pose must be a finite angle");
    let (_, meta) =
        nerf::prior::train::load_prior(prior).with_context(|| format!("loading the prior {}", prior.display()))?;
    let fine = a.fine_tune.then(|| {
        let d = nerf::prior::finetune::FineTuneConfig::default();
        nerf::prior::finetune::FineTuneConfig {
            symmetry: a.adv.symmetry.unwrap_or(d.symmetry),
            pull: a.pull.unwrap_or(d.pull),
            render_pull: a.render_pull.unwrap_or(d.render_pull),
            latent_steps: a.latent_steps.unwrap_or(d.latent_steps),
            weight_steps: a.weight_steps.unwrap_or(d.weight_steps),
            lr_latent: a.lr_latent.unwrap_or(d.lr_latent),
            seed: a.seed.unwrap_or(d.seed),
            ..d
        }
    });
    if meta.config.input == nerf::prior::sketch::InputStyle::Sketch {
        return run_drawing(a, prior, image, fine.as_ref());
    }
    let canonical = prepare(a, image, meta.image_size as u32, Framing::Keep)?;
    // `--adversarial --dataset DIR` with --fine-tune: prior-finetune-adversarial, against DIR's train-car views.
    let reals = match (a.adversarial, &a.dataset) {
        (false, _) => None,
        (true, Some(d)) if a.fine_tune => {
            Some(gan::reals::real_views(d).with_context(|| format!("reading the real views of {}", d.display()))?)
        }
        (true, _) => anyhow::bail!(
            "--adversarial with --prior needs --fine-tune and --dataset DIR (the discriminator's real views)"
        ),
    };
    let r = svrf::fit::prior::fit_with_prior(prior, canonical, a.pose, fine.as_ref(), reals.as_deref(), &a.out)
        .with_context(|| format!("applying the prior {}", prior.display()))?;
    println!(
        "{} in {:.2} s: input view re-rendered at PSNR {:.2} dB, IoU {:.3}; {}",
        r.mode,
        r.seconds,
        r.input_psnr,
        r.input_iou,
        written(&a.out)
    );
    Ok(())
}

/// A sketch prior on a drawing: the car is found from the strokes, so the
/// photo options (--box, --mask, --framing, --adversarial) do not apply.
fn run_drawing(
    a: &Args,
    prior: &std::path::Path,
    image: &std::path::Path,
    fine: Option<&nerf::prior::finetune::FineTuneConfig>,
) -> Result<()> {
    anyhow::ensure!(
        a.r#box.is_none() && a.mask.is_none() && a.framing.is_none() && !a.adversarial,
        "{} is a sketch prior: a drawing's car is found from its strokes (no --box, --mask, --framing or --adversarial)",
        prior.display()
    );
    let r = svrf::fit::drawing::fit_drawing(prior, image, a.pose, fine, &a.out)
        .with_context(|| format!("applying the sketch prior {} to {}", prior.display(), image.display()))?;
    println!(
        "{} in {:.2} s ({} colours): silhouette IoU {:.3}, width 90°/270° ÷ 0° {:.2}; {}",
        r.mode,
        r.seconds,
        r.colours,
        r.silhouette_iou,
        r.width_ratio,
        written(&a.out)
    );
    Ok(())
}

/// What a prior fit wrote into `out`, for its closing line.
fn written(out: &std::path::Path) -> String {
    format!(
        "views {}, turntable {}, checkpoint in {}",
        out.join("views.png").display(),
        out.join("turntable.gif").display(),
        out.display()
    )
}

pub fn run(a: &Args) -> Result<()> {
    anyhow::ensure!(a.downscale == 1 || a.views.is_some(), "--downscale resizes the views of --views DIR");
    anyhow::ensure!(
        a.bound.is_none() || a.views.is_some(),
        "--bound is the scene bound of --views DIR (an image is framed as our normalised object)"
    );
    if let (Some(prior), Some(image)) = (&a.prior, &a.image) {
        return run_prior(a, &crate::models::resolve(prior), image);
    }
    if let (true, Some(image), Some(dataset)) = (a.adversarial, &a.image, &a.dataset) {
        return run_adversarial(a, image, dataset);
    }
    let mut trainer = nerf::fit::trainer(config(a), a.resume.as_deref(), a.preset.is_some(), a.steps)
        .with_context(|| a.resume.as_ref().map_or("starting".into(), |d| format!("resuming from {}", d.display())))?;
    let source = match (&a.image, &a.views) {
        (Some(path), _) => {
            let rig = Rig::default();
            let image = prepare(a, path, rig.out_size, Framing::Object)?;
            FitSource::Image { image, pose_deg: a.pose, symmetry: a.adv.symmetry.unwrap_or(false), rig }
        }
        (None, Some(dir)) => {
            FitSource::Views { dir: dir.clone(), hold_out: a.hold_out, downscale: a.downscale, bound: a.bound }
        }
        (None, None) => anyhow::bail!("give --image IMG or --views DIR"),
    };
    trainer.set_op_profiling(a.profile_ops);
    let start = trainer.step;
    let r = nerf::fit::fit(&mut trainer, &source, &a.out, a.checkpoint_every, &mut Bars::default())?;
    if let (Some(p), Some(iou), Some(png)) = (r.check_view_psnr, r.check_view_iou, &r.check_view_png) {
        let what = if a.image.is_some() { "input view" } else { "held-out view" };
        println!("{what}: PSNR {p:.2} dB, IoU {iou:.3} (truth | render in {})", png.display());
    }
    if a.views.is_some() {
        let c = r.bound.centre;
        println!("scene bound: radius {:.3} around ({:.3}, {:.3}, {:.3})", r.bound.radius, c[0], c[1], c[2]);
    }
    println!("fitted {} steps in {:.1} s; checkpoint {}", r.steps - start, r.seconds, r.checkpoint.display());
    if let Some(profile) = trainer.op_profile() {
        println!(
            "time per op over the fit's steps (forward: since the previous op; backward: the op's closure):\n{profile}"
        );
    }
    Ok(())
}

fn at_least_two(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 2 => Ok(n),
        _ => Err("must be a whole number ≥ 2".into()),
    }
}

//! `svrf fit`: fits a radiance field to one image (its canonical view,
//! optionally with the symmetry assumption) or to a folder of posed views,
//! with the pixel loss. Progress shows loss, PSNR and steps/s; checkpoints
//! are written atomically and `--resume` continues from one.

use anyhow::{bail, Context, Result};
use nerf::dataset::cars::ImagePipeline;
use nerf::dataset::nerf_synthetic;
use nerf::fit::{FitConfig, TrainView, Trainer};
use nerf::image::Image;
use nerf::metrics::psnr;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// One image of the object (its canonical view): one of our renders or a photo/drawing on a plain background.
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
    /// quick, fast (4×64), balanced (4×128) or paper (JaxNeRF 8×256, coarse + fine); default fast.
    #[arg(long)]
    preset: Option<String>,
    /// Background the images are composited on: black (our renders) or white (SRN, NeRF-synthetic).
    #[arg(long, default_value = "black")]
    background: String,
    /// Training steps (default: the preset's).
    #[arg(long)]
    steps: Option<u64>,
    /// Use the mirrored canonical image as the ground truth at pose + 180° (Sec. 2.8).
    #[arg(long)]
    symmetry: bool,
    /// Weighted L2 of eqs. (5)–(6) with this β (the paper tried 9).
    #[arg(long)]
    beta: Option<f32>,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Initial learning rate (default: the preset's).
    #[arg(long)]
    lr_init: Option<f64>,
    /// Final learning rate (default: the preset's).
    #[arg(long)]
    lr_final: Option<f64>,
    /// Rays per step, drawn from all training pixels (0: all; default: the preset's).
    #[arg(long)]
    rays_per_step: Option<usize>,
    /// Samples per ray of the coarse network (default: the preset's).
    #[arg(long)]
    samples: Option<usize>,
    /// Output folder (checkpoint, renders, summary).
    #[arg(long)]
    out: PathBuf,
    /// Continue from the checkpoint in this folder.
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Steps between checkpoints.
    #[arg(long, default_value_t = 250)]
    checkpoint_every: u64,
    /// Add the adversarial loss (Fig. 2): needs --image and --dataset.
    #[arg(long, requires = "dataset", requires = "image")]
    adversarial: bool,
    /// A dataset from `svrf dataset`: the discriminator's real views come from its train cars.
    #[arg(long)]
    dataset: Option<PathBuf>,
    #[command(flatten)]
    adv: AdvArgs,
}

/// The adversarial settings on the command line (defaults: `gan::train::AdvConfig`).
#[derive(clap::Args, Clone)]
pub struct AdvArgs {
    /// Generated views per step for the discriminator (the paper: 16).
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Weight λ of the adversarial generator loss, eq. (1).
    #[arg(long, default_value_t = 0.01)]
    pub adv_weight: f64,
    /// Steps over which λ ramps up linearly from 0.
    #[arg(long, default_value_t = 50)]
    pub adv_warmup: u64,
    /// D steps per G step (the D:G update ratio).
    #[arg(long, default_value_t = 1)]
    pub d_steps: usize,
    /// Discriminator learning rate.
    #[arg(long, default_value_t = 2e-4)]
    pub d_lr: f64,
    /// R1 penalty weight γ on real views (0: off).
    #[arg(long, default_value_t = 1.0)]
    pub r1: f64,
    /// Draw adversarial poses at least this many degrees from the supervised ones.
    #[arg(long, default_value_t = 20.0)]
    pub pose_margin: f32,
    /// Discriminator normalisation: batch (the paper), instance (GRAF) or none.
    #[arg(long, default_value = "batch")]
    pub disc_norm: String,
    /// Spectral normalisation in the discriminator.
    #[arg(long)]
    pub spectral: bool,
}

impl Default for AdvArgs {
    /// The command line's defaults.
    fn default() -> Self {
        let d = gan::train::AdvConfig::default();
        AdvArgs {
            batch: d.batch,
            adv_weight: d.adv_weight,
            adv_warmup: d.adv_warmup,
            d_steps: d.d_steps,
            d_lr: d.d_lr,
            r1: d.r1_gamma,
            pose_margin: d.pose_margin_deg,
            disc_norm: "batch".into(),
            spectral: false,
        }
    }
}

impl AdvArgs {
    pub fn config(&self, symmetry: bool) -> Result<gan::train::AdvConfig> {
        use gan::discriminator::Norm;
        let norm = match self.disc_norm.as_str() {
            "batch" => Norm::Batch,
            "instance" => Norm::Instance,
            "none" => Norm::None,
            other => bail!("--disc-norm must be batch, instance or none, not {other:?}"),
        };
        let d = gan::train::AdvConfig::default();
        let cfg = gan::train::AdvConfig {
            batch: self.batch,
            adv_weight: self.adv_weight,
            adv_warmup: self.adv_warmup,
            d_steps: self.d_steps,
            d_lr: self.d_lr,
            r1_gamma: self.r1,
            pose_margin_deg: self.pose_margin,
            symmetry,
            disc: gan::discriminator::DiscConfig { norm, spectral: self.spectral, ..d.disc.clone() },
            ..d
        };
        cfg.validate()?;
        Ok(cfg)
    }
}

/// The CSV header of adversarial loss curves and one row of it.
pub const ADV_CSV_HEADER: &str = "step,pixel_loss,generator_loss,discriminator_loss,r1,d_real,d_fake\n";

pub fn adv_csv_row(step: u64, s: &gan::train::AdvStats) -> String {
    let f = |v: f32| if v.is_finite() { v.to_string() } else { String::new() };
    format!("{step},{},{},{},{},{},{}\n", s.pixel, s.generator, f(s.discriminator), f(s.r1), f(s.d_real), f(s.d_fake))
}

/// Real views for the discriminator: every view of every train car of
/// `dir/split.json` (never a held-out car), each with its car's canonical view.
pub fn real_views(dir: &Path) -> Result<Vec<gan::train::RealView>> {
    let split = nerf::dataset::cars::Split::load(dir)?;
    let mut out = Vec::new();
    for car in &split.train {
        let canon = nerf_synthetic::read(&dir.join(car).join("canonical"), true)?;
        let canonical = canon[0].image.clone().expect("loaded");
        for v in nerf_synthetic::read(&dir.join(car), true)? {
            out.push(gan::train::RealView { image: v.image.expect("loaded"), canonical: canonical.clone() });
        }
    }
    anyhow::ensure!(!out.is_empty(), "{}: no train cars in split.json", dir.display());
    Ok(out)
}

fn run_adversarial(a: &Args) -> Result<()> {
    let image = a.image.as_ref().expect("clap requires --image");
    let dataset = a.dataset.as_ref().expect("clap requires --dataset");
    let mut tr = match &a.resume {
        Some(dir) => {
            gan::train::AdversarialTrainer::load(dir).with_context(|| format!("resuming from {}", dir.display()))?
        }
        None => {
            let mut fit = FitConfig::preset(a.preset.as_deref().unwrap_or("fast"))?;
            fit.seed = a.seed;
            fit.weighted_beta = a.beta;
            if let Some(s) = a.steps {
                fit.steps = s;
            }
            gan::train::AdversarialTrainer::new(fit, a.adv.config(a.symmetry)?)?
        }
    };
    if let (Some(s), Some(_)) = (a.steps, &a.resume) {
        tr.model.cfg.steps = s;
    }
    let steps = tr.model.cfg.steps;
    let reals = real_views(dataset)?;
    let (canonical, notes) = prepare_image(image, 32)?;
    notes.iter().for_each(|n| eprintln!("input: {n}"));
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let csv_path = a.out.join("losses.csv");
    // On resume keep the curve up to the checkpoint's step (later rows were lost with the process).
    let mut csv = match (&a.resume, std::fs::read_to_string(&csv_path)) {
        (Some(_), Ok(old)) => old
            .lines()
            .take_while(|l| l.split(',').next().and_then(|v| v.parse::<u64>().ok()).is_none_or(|k| k <= tr.step))
            .map(|l| format!("{l}\n"))
            .collect(),
        _ => ADV_CSV_HEADER.to_string(),
    };
    let bar = crate::progress::bar(steps, "steps");
    bar.set_position(tr.step);
    let t0 = Instant::now();
    while tr.step < steps {
        let s = tr.step(&canonical, &reals).context("adversarial training stopped")?;
        csv += &adv_csv_row(tr.step, &s);
        bar.set_position(tr.step);
        bar.set_message(format!("pixel {:.5} G {:.3} D {:.3}", s.pixel, s.generator, s.discriminator));
        if tr.step % a.checkpoint_every == 0 {
            autodiff::io::atomic_write(&csv_path, csv.as_bytes())?;
            tr.save(&a.out)?;
        }
    }
    bar.finish_and_clear();
    autodiff::io::atomic_write(&csv_path, csv.as_bytes())?;
    let path = tr.save(&a.out)?;
    let r = tr.model.render(&ImagePipeline::default().final_camera(a.pose));
    println!(
        "input view: PSNR {:.2} dB after {steps} adversarial steps in {:.1} s; checkpoint {}, losses {}",
        psnr(&r.image, &canonical),
        t0.elapsed().as_secs_f64(),
        path.display(),
        csv_path.display()
    );
    Ok(())
}

/// Prepares a user image: if it is not already a 32×32 render with alpha,
/// the background is taken from the border (or the alpha channel), the
/// object is cropped to a square with a 20 % margin, resized to 32×32 and
/// put on black with its mask as alpha. Returns the image and what was done.
pub fn prepare_image(path: &Path, size: u32) -> Result<(Image, Vec<String>)> {
    let img = Image::load(path)?;
    let has_alpha = img.data.iter().any(|p| p[3] < 0.99);
    if (img.width, img.height) == (size, size) && has_alpha {
        return Ok((img, vec![format!("used {} as is ({size}×{size} with alpha)", path.display())]));
    }
    let mut notes = Vec::new();
    let (w, h) = (img.width, img.height);
    let mask: Vec<bool> = if has_alpha {
        notes.push("object mask from the alpha channel".into());
        img.data.iter().map(|p| p[3] > 0.5).collect()
    } else {
        let mut border: Vec<[f32; 4]> = Vec::new();
        for x in 0..w {
            border.push(img.at(x, 0));
            border.push(img.at(x, h - 1));
        }
        for y in 0..h {
            border.push(img.at(0, y));
            border.push(img.at(w - 1, y));
        }
        let median = |c: usize| {
            let mut v: Vec<f32> = border.iter().map(|p| p[c]).collect();
            v.sort_by(f32::total_cmp);
            v[v.len() / 2]
        };
        let bg = [median(0), median(1), median(2)];
        notes.push(format!("background colour {:.2} {:.2} {:.2} detected from the border", bg[0], bg[1], bg[2]));
        img.data.iter().map(|p| (0..3).map(|c| (p[c] - bg[c]).abs()).fold(0.0, f32::max) > 0.08).collect()
    };
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    let mut count = 0;
    for y in 0..h {
        for x in 0..w {
            if mask[(y * w + x) as usize] {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                count += 1;
            }
        }
    }
    if count < 16 {
        bail!("{}: no object found (it looks like a plain background)", path.display());
    }
    // A square crop around the object with a 20 % margin, clamped to the image.
    let side = ((x1 - x0 + 1).max(y1 - y0 + 1) as f32 * 1.2).ceil() as u32;
    let side = side.min(w.max(h));
    let cx = (x0 + x1) / 2;
    let cy = (y0 + y1) / 2;
    let mut sq = Image::new(side, side);
    for y in 0..side {
        for x in 0..side {
            let (sx, sy) = ((cx + x) as i64 - (side / 2) as i64, (cy + y) as i64 - (side / 2) as i64);
            if sx >= 0 && sy >= 0 && (sx as u32) < w && (sy as u32) < h {
                let k = (sy as u32 * w + sx as u32) as usize;
                let p = img.data[k];
                sq.data[(y * side + x) as usize] = if mask[k] { [p[0], p[1], p[2], 1.0] } else { [0.0; 4] };
            }
        }
    }
    notes.push(format!("cropped to the object: {side}×{side} px around ({cx}, {cy}) with a 20 % margin, resized to {size}×{size}, on black"));
    Ok((sq.resize_area(size, size), notes))
}

pub fn run(a: &Args) -> Result<()> {
    if a.adversarial {
        return run_adversarial(a);
    }
    let background = match a.background.as_str() {
        "black" => [0.0; 3],
        "white" => [1.0; 3],
        other => bail!("--background must be black or white, not {other:?}"),
    };
    let mut trainer = match &a.resume {
        Some(dir) => {
            let tr = Trainer::load(dir).with_context(|| format!("resuming from {}", dir.display()))?;
            if let Some(p) = a.preset.as_deref().filter(|p| *p != tr.model.cfg.preset) {
                bail!(
                    "{}: the checkpoint is of preset {}, not {p}",
                    dir.join("checkpoint.safetensors").display(),
                    tr.model.cfg.preset
                );
            }
            tr
        }
        None => {
            let mut cfg = FitConfig::preset(a.preset.as_deref().unwrap_or("fast"))?;
            cfg.seed = a.seed;
            cfg.background = background;
            cfg.weighted_beta = a.beta;
            if let Some(s) = a.steps {
                cfg.steps = s;
            }
            if let Some(lr) = a.lr_init {
                cfg.lr_init = lr;
            }
            if let Some(lr) = a.lr_final {
                cfg.lr_final = lr;
            }
            if let Some(n) = a.rays_per_step {
                cfg.rays_per_step = n;
            }
            if let Some(n) = a.samples {
                anyhow::ensure!(n >= 2, "--samples must be at least 2");
                cfg.coarse_samples = n;
            }
            Trainer::new(cfg)
        }
    };
    if let (Some(s), Some(_)) = (a.steps, &a.resume) {
        trainer.model.cfg.steps = s;
    }
    let pipe = ImagePipeline::default();
    let beta = trainer.model.cfg.weighted_beta;
    let (views, held): (Vec<TrainView>, Option<(nerf::camera::Camera, Image)>) = if let Some(path) = &a.image {
        let (img, notes) = prepare_image(path, pipe.out_size)?;
        notes.iter().for_each(|n| eprintln!("input: {n}"));
        let cam = pipe.final_camera(a.pose);
        let mut v = vec![TrainView::new(&cam, &img, beta)];
        if a.symmetry {
            v.push(TrainView::new(&pipe.final_camera(a.pose + 180.0), &img.mirrored(), beta));
        }
        (v, Some((cam, img)))
    } else if let Some(dir) = &a.views {
        let all = nerf_synthetic::read(dir, true)?;
        if let Some(k) = a.hold_out {
            anyhow::ensure!(k < all.len(), "--hold-out {k}: {} has only {} views", dir.display(), all.len());
        }
        let mut train = Vec::new();
        let mut held = None;
        for (k, v) in all.iter().enumerate() {
            let img = v.image.as_ref().expect("loaded");
            if Some(k) == a.hold_out {
                held = Some((v.camera(), img.clone()));
            } else {
                train.push(TrainView::new(&v.camera(), img, beta));
            }
        }
        anyhow::ensure!(!train.is_empty(), "no training views left");
        (train, held)
    } else {
        bail!("give --image IMG or --views DIR");
    };
    let steps = trainer.model.cfg.steps;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let bar = crate::progress::bar(steps, "steps");
    bar.set_position(trainer.step);
    let t0 = Instant::now();
    let start = trainer.step;
    let mut last = None;
    while trainer.step < steps {
        let s = trainer.step(&views).with_context(|| format!("step {}", trainer.step))?;
        let rate = (trainer.step - start) as f64 / t0.elapsed().as_secs_f64();
        bar.set_position(trainer.step);
        bar.set_message(format!("loss {:.5} PSNR {:.2} dB, {rate:.1} steps/s", s.loss, s.psnr));
        if trainer.step % a.checkpoint_every == 0 {
            trainer.save(&a.out)?;
        }
        last = Some(s);
    }
    bar.finish_and_clear();
    let path = trainer.save(&a.out)?;
    let secs = t0.elapsed().as_secs_f64();
    let mut summary = serde_json::json!({
        "preset": trainer.model.cfg.preset, "steps": trainer.step, "seconds": secs,
        "train_loss": last.map(|s| s.loss), "train_psnr": last.map(|s| s.psnr),
    });
    if let Some((cam, img)) = held {
        let r = trainer.model.render(&cam);
        let p = psnr(&r.image, &img);
        let iou = nerf::metrics::silhouette_iou(&r.image, &img);
        summary["check_view_psnr"] = p.into();
        summary["check_view_iou"] = iou.into();
        Image::grid(&[img, r.image], 2).save_png(&a.out.join("check_view.png"))?;
        println!(
            "{}: PSNR {p:.2} dB, IoU {iou:.3} (truth | render in {})",
            if a.image.is_some() { "input view" } else { "held-out view" },
            a.out.join("check_view.png").display()
        );
    }
    autodiff::io::atomic_write(&a.out.join("fit.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    println!("fitted {} steps in {secs:.1} s; checkpoint {}", trainer.step - start, path.display());
    Ok(())
}

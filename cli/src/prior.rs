//! `svrf prior train`: trains a car prior (a field conditioned on one view)
//! on a dataset's train cars, resumable, with a loss plot and a model card.

use anyhow::{Context, Result};
use nerf::prior::data::Subset;
use nerf::prior::sketch::InputStyle;
use nerf::prior::{AdversarialPrior, Conditioning, EncoderNorm, PriorConfig, PriorTrainConfig};
use std::path::PathBuf;
use svrf::fit::prior::{card_path, train_prior, PriorTrainOptions};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand)]
enum Command {
    /// Train a prior on the train cars of a dataset (`svrf dataset`); kill it and run it again to resume.
    Train(TrainArgs),
}

/// The training losses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Loss {
    /// The multi-view pixel loss (rays of random views of random train cars).
    Pixel,
    /// The paper's CS236 baseline (Sec. 2.10): the canonical-view pixel loss plus a conditional adversarial loss on other views.
    Cs236,
}

#[derive(clap::Args)]
struct TrainArgs {
    /// The dataset folder (with split.json).
    #[arg(long)]
    dataset: PathBuf,
    /// How the input view conditions the field.
    #[arg(long, value_enum, default_value_t = Conditioning::Pixel)]
    conditioning: Conditioning,
    #[arg(long, value_enum, default_value_t = Loss::Pixel)]
    loss: Loss,
    /// What the prior takes: renders or photos, or drawings (`sketch`: the
    /// dataset's canonical sketches, from `svrf dataset --sketch --sketch-fills`).
    #[arg(long, value_enum, default_value_t = InputStyle::Photo)]
    input: InputStyle,
    /// The prior file to write (safetensors); the card (.md), loss plot and run folder (.run/) go beside it.
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = PriorTrainConfig::default().steps)]
    steps: u64,
    /// Train on the first N train cars only (default: all).
    #[arg(long)]
    cars: Option<usize>,
    /// Use each car's first N random views only (default: all; the canonical view comes on top).
    #[arg(long)]
    views: Option<usize>,
    #[arg(long, default_value_t = PriorTrainConfig::default().cars_per_step)]
    cars_per_step: usize,
    #[arg(long, default_value_t = PriorTrainConfig::default().rays_per_car)]
    rays_per_car: usize,
    #[arg(long, default_value_t = PriorTrainConfig::default().lr_init)]
    lr: f64,
    #[arg(long, value_enum, default_value_t = EncoderNorm::None)]
    encoder_norm: EncoderNorm,
    /// Seeds the weights and the training stream.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value_t = 200)]
    checkpoint_every: u64,
    /// With --loss cs236: λ of the generator loss [default: 0.05, ours].
    #[arg(long)]
    adv_weight: Option<f64>,
    /// With --loss cs236: samples per ray of the generated views [default: 16].
    #[arg(long)]
    fake_samples: Option<usize>,
    /// Held-out cars measured (feed-forward) for the card.
    #[arg(long, default_value_t = 10)]
    eval_cars: usize,
}

pub fn run(a: &Args) -> Result<()> {
    match &a.command {
        Command::Train(t) => train(t),
    }
}

fn train(a: &TrainArgs) -> Result<()> {
    anyhow::ensure!(
        a.steps > 0 && a.cars_per_step > 0 && a.rays_per_car > 0,
        "--steps, --cars-per-step and --rays-per-car must be positive"
    );
    anyhow::ensure!(a.lr.is_finite() && a.lr > 0.0, "--lr must be a positive number");
    let mut config = PriorConfig::fast(a.conditioning);
    config.encoder.norm = a.encoder_norm;
    config.input = a.input;
    let d = PriorTrainConfig::default();
    let train = PriorTrainConfig {
        steps: a.steps,
        lr_init: a.lr,
        // The default schedule's decay ratio, at the given starting rate.
        lr_final: a.lr * d.lr_final / d.lr_init,
        cars_per_step: a.cars_per_step,
        rays_per_car: a.rays_per_car,
        seed: a.seed,
        adversarial: (a.loss == Loss::Cs236).then(|| {
            let ad = AdversarialPrior::default();
            AdversarialPrior {
                adv_weight: a.adv_weight.unwrap_or(ad.adv_weight),
                fake_samples: a.fake_samples.unwrap_or(ad.fake_samples),
                ..ad
            }
        }),
        ..d
    };
    if let Some(ad) = &train.adversarial {
        anyhow::ensure!(ad.adv_weight.is_finite() && ad.adv_weight >= 0.0, "--adv-weight must be a number ≥ 0");
        anyhow::ensure!(ad.fake_samples >= 2, "--fake-samples must be at least 2");
    } else {
        anyhow::ensure!(
            a.adv_weight.is_none() && a.fake_samples.is_none(),
            "--adv-weight and --fake-samples need --loss cs236"
        );
    }
    if let Some(parent) = a.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    }
    // The run folder beside the prior holds its checkpoints: one trainer at a time.
    let _lock = svrf::lock::OutLock::acquire(&a.out.with_extension("run"))?;
    let opts = PriorTrainOptions {
        dataset: a.dataset.clone(),
        out: a.out.clone(),
        config,
        train,
        subset: Subset { cars: a.cars, views: a.views },
        checkpoint_every: a.checkpoint_every,
        eval_cars: a.eval_cars,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        commit: svrf::output::git_commit(),
    };
    let mut bars = crate::progress::Bars::default();
    let r = train_prior(&opts, &mut bars).with_context(|| format!("training the prior {}", a.out.display()))?;
    println!(
        "{} steps in {:.0} s; feed-forward on {} held-out cars: canonical {:.2} dB, novel {:.2} dB, IoU {:.3}",
        r.steps,
        r.seconds,
        r.held_out.len(),
        r.canonical_psnr,
        r.novel_psnr,
        r.novel_iou
    );
    println!("wrote {} and its card {}", a.out.display(), card_path(&a.out).display());
    Ok(())
}

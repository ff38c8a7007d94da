//! `svrf demo`: the main job on built-in defaults, nothing to download
//! (`svrf::experiment::demo`): the default prior, feed-forward and
//! fine-tuned, beside the paper's experiment on the same held-out car — 1500
//! pixel steps against 150 pixel + adversarial steps at the paper's batch of
//! 16 (and the 150-step control; 200 before the prior joined, to stay
//! within 10 minutes) — with the Fig. 8 grids, GIF turntables, Figs. 9–11
//! plots and CSVs, per-angle metrics and a report that leads with the
//! comparison.

use crate::progress::Bars;
use anyhow::Result;
use gan::config::AdvConfig;
use nerf::prior::finetune::FineTuneConfig;
use std::path::PathBuf;
use svrf::experiment::compare::Method;
use svrf::experiment::demo::{run_demo, DemoConfig};
use svrf::experiment::PaperConfig;

#[derive(clap::Args)]
pub struct Args {
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Train cars whose views the discriminator sees.
    #[arg(long, default_value_t = 39)]
    cars: usize,
    /// Steps of the pixel-loss run.
    #[arg(long, default_value_t = 1500)]
    steps: u64,
    /// Steps of the pixel + adversarial run.
    #[arg(long, default_value_t = 150)]
    adv_steps: u64,
    /// Generated views per adversarial step [default: 16, the paper's].
    #[arg(long)]
    batch: Option<usize>,
    /// Weight λ of the adversarial generator loss, eq. (1) [default: AdvConfig's].
    #[arg(long)]
    adv_weight: Option<f64>,
    /// The default prior, applied feed-forward and fine-tuned to the held-out car.
    #[arg(long, default_value = "models/prior.safetensors")]
    prior: PathBuf,
    /// The sketch prior the demo applies to one quick drawing.
    #[arg(long, default_value = "models/prior-sketch.safetensors")]
    sketch_prior: PathBuf,
    /// A tiny run for smoke tests (3 train cars, 30 + 4 steps, batch 2, 4 + 4 fine-tuning steps).
    #[arg(long)]
    quick: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(a: &Args) -> Result<()> {
    let d = AdvConfig::default();
    let (cars, steps, adv_steps, batch) =
        if a.quick { (3, 30, 4, 2) } else { (a.cars.max(1), a.steps, a.adv_steps, a.batch.unwrap_or(d.batch)) };
    let adv = AdvConfig { batch, adv_weight: a.adv_weight.unwrap_or(d.adv_weight), ..d };
    let p = PaperConfig {
        cars: 1,
        pixel_steps: steps,
        adv_steps,
        adv,
        checkpoint_every: 50,
        seed: a.seed,
        out: a.out.clone(),
        ..PaperConfig::default()
    };
    let f = FineTuneConfig::default();
    let finetune = if a.quick { FineTuneConfig { latent_steps: 4, weight_steps: 4, ..f } } else { f };
    let cfg = DemoConfig {
        paper: p,
        train_cars: cars,
        held_out_index: 317,
        prior: crate::models::resolve(&a.prior),
        finetune,
        sketch_prior: Some(crate::models::resolve(&a.sketch_prior)),
        drawing_seed: 0,
    };
    let _lock = svrf::lock::OutLock::acquire(&a.out)?;
    let demo = run_demo(&cfg, &mut Bars::default())?;
    let s = &demo.paper;
    let car = &s.cars[0];
    let dir = a.out.join(&car.name);
    let (pe, ae) = (&car.pixel.eval, &car.adversarial.eval);
    println!("{}", s.verdict);
    println!(
        "(a) pixel loss: canonical {:.2} dB, novel views {:.2} dB; (b) + adversarial: canonical {:.2} dB, novel views {:.2} dB",
        pe.canonical_psnr, pe.novel_psnr, ae.canonical_psnr, ae.novel_psnr
    );
    let ft = demo.prior.mean(Method::PriorFinetune);
    println!(
        "the prior, fine-tuned in {:.0} s: canonical {:.2} dB, novel views {:.2} dB, IoU {:.3}",
        ft.seconds_per_car, ft.canonical_psnr, ft.novel_psnr, ft.novel_iou
    );
    if let Some(d) = &demo.drawing {
        println!(
            "a drawing to a car in {:.1} s: side IoU {:.3}, front/side width {:.2}; {}",
            d.seconds,
            d.silhouette_iou,
            d.width_ratio,
            a.out.join("drawing/turntable.gif").display()
        );
    }
    println!("report: {}", a.out.join("report.md").display());
    println!("Fig. 8 grid: {}", dir.join("fig8.png").display());
    println!(
        "turntables: {} and {}",
        dir.join("pixel/turntable.gif").display(),
        dir.join("adversarial/turntable.gif").display()
    );
    println!("loss plots: {}", dir.join("fig9_pixel_loss.png").display());
    Ok(())
}

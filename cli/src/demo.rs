//! `svrf demo`: the main job on built-in defaults, nothing to download: the
//! paper's experiment (`gan::experiment::paper`) on one held-out car of a
//! 40-car dataset, 1500 pixel steps against 200 pixel + adversarial steps
//! at the paper's batch of 16 (and the 200-step control), with the Fig. 8
//! grid, GIF turntables, Figs. 9–11 plots and CSVs, per-angle metrics and a
//! report. About 9 minutes on 2 cores.

use crate::progress::Bars;
use anyhow::Result;
use gan::config::AdvConfig;
use gan::experiment::paper::run_paper;
use gan::experiment::PaperConfig;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Procedural cars in the dataset (the last one is held out).
    #[arg(long, default_value_t = 40)]
    cars: usize,
    /// Steps of the pixel-loss run.
    #[arg(long, default_value_t = 1500)]
    steps: u64,
    /// Steps of the pixel + adversarial run.
    #[arg(long, default_value_t = 200)]
    adv_steps: u64,
    /// Generated views per adversarial step [default: 16, the paper's].
    #[arg(long)]
    batch: Option<usize>,
    /// Weight λ of the adversarial generator loss, eq. (1) [default: AdvConfig's].
    #[arg(long)]
    adv_weight: Option<f64>,
    /// A tiny run for smoke tests (4 cars, 30 + 4 steps, batch 2).
    #[arg(long)]
    quick: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(a: &Args) -> Result<()> {
    let d = AdvConfig::default();
    let (cars, steps, adv_steps, batch) =
        if a.quick { (4, 30, 4, 2) } else { (a.cars.max(2), a.steps, a.adv_steps, a.batch.unwrap_or(d.batch)) };
    let adv = AdvConfig { batch, adv_weight: a.adv_weight.unwrap_or(d.adv_weight), ..d };
    let p = PaperConfig {
        cars: 1,
        dataset_cars: cars,
        pixel_steps: steps,
        adv_steps,
        adv,
        checkpoint_every: 50,
        seed: a.seed,
        out: a.out.clone(),
        ..PaperConfig::default()
    };
    let s = run_paper(&p, "svrf demo", &mut Bars::default())?;
    let car = &s.cars[0];
    let dir = a.out.join(&car.name);
    let (pe, ae) = (&car.pixel.eval, &car.adversarial.eval);
    println!("{}", s.verdict);
    println!(
        "(a) pixel loss: canonical {:.2} dB, novel views {:.2} dB; (b) + adversarial: canonical {:.2} dB, novel views {:.2} dB",
        pe.canonical_psnr, pe.novel_psnr, ae.canonical_psnr, ae.novel_psnr
    );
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

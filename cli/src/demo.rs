//! `svrf demo`: the main job on built-in defaults, nothing to download.
//! Generates a small car dataset, holds one car out, fits it from its single
//! canonical view with the pixel loss alone and with the adversarial loss
//! added (the paper's experiment, `svrf experiment paper`, on one car), and
//! writes the Fig. 8 grid, GIF turntables, Figs. 9–11 loss plots and CSVs,
//! per-angle metrics and a short report. About 10 minutes on 2 cores.

use crate::experiment::{run_paper, PaperArgs};
use crate::fit::AdvArgs;
use anyhow::Result;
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
    /// Generated views per adversarial step (the paper: 16).
    #[arg(long, default_value_t = 16)]
    batch: usize,
    /// Weight λ of the adversarial generator loss, eq. (1).
    #[arg(long, default_value_t = 0.01)]
    adv_weight: f64,
    /// A tiny run for smoke tests (4 cars, 30 + 4 steps, batch 2).
    #[arg(long)]
    quick: bool,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(a: &Args) -> Result<()> {
    let (cars, steps, adv_steps, batch) =
        if a.quick { (4, 30, 4, 2) } else { (a.cars.max(2), a.steps, a.adv_steps, a.batch) };
    let p = PaperArgs {
        cars: 1,
        dataset: None,
        dataset_cars: cars,
        preset: "fast".into(),
        pixel_steps: steps,
        adv_steps,
        adv_init: "scratch".into(),
        adv: AdvArgs { batch, adv_weight: a.adv_weight, ..AdvArgs::default() },
        checkpoint_every: 50,
        seed: a.seed,
        out: a.out.clone(),
    };
    let s = run_paper(&p, "svrf demo")?;
    let car = &s.cars[0];
    let dir = a.out.join(&car.name);
    println!("{}", s.verdict);
    println!(
        "(a) pixel loss: canonical {:.2} dB, novel views {:.2} dB; (b) + adversarial: canonical {:.2} dB, novel views {:.2} dB",
        car.pixel.canonical_psnr, car.pixel.novel_psnr, car.adversarial.canonical_psnr, car.adversarial.novel_psnr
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

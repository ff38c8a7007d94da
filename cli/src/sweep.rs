//! `svrf sweep`: what accuracy costs in time (`svrf::experiment::sweep`).

use crate::progress::Bars;
use anyhow::Result;
use std::path::PathBuf;
use svrf::experiment::sweep::{run_sweep, SweepConfig};

#[derive(clap::Args)]
pub struct Args {
    /// A small grid (about 1–2 minutes) instead of the full one (about 25 minutes on 2 cores).
    #[arg(long)]
    quick: bool,
    /// Output folder.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// Seed of the car and of every fit.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Only these knobs (comma-separated, as the table names them: `preset`,
    /// `steps`, `coarse samples`, …), beside the base point; the renderer's
    /// trade-off table is skipped. Unknown names are an error.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
}

pub fn run(a: &Args) -> Result<()> {
    let cfg = SweepConfig { quick: a.quick, out: a.out.clone(), seed: a.seed, only: a.only.clone() };
    let _lock = svrf::lock::OutLock::acquire(&cfg.out)?;
    run_sweep(&cfg, &mut Bars::default())?;
    println!("sweep → {}", cfg.out.join("sweep.md").display());
    for key in ["canonical_psnr", "novel_psnr", "novel_ssim", "novel_iou"] {
        println!("  {}", cfg.out.join(format!("pareto_{key}.png")).display());
    }
    Ok(())
}

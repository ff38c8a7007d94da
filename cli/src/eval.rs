//! `svrf eval`: metrics of a fitted field against ground-truth views, per
//! angle (`svrf::eval`): PSNR, SSIM, silhouette IoU and width. Writes JSON
//! and a markdown table.

use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Folder holding checkpoint.safetensors (a fit, an adversarial run, or `svrf fit --prior`).
    #[arg(long)]
    checkpoint: PathBuf,
    /// Ground truth: a NeRF-synthetic folder (e.g. DIR/<car>/eval).
    #[arg(long)]
    truth: PathBuf,
    /// Output folder for metrics.json and metrics.md (default: the checkpoint folder).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Angles (degrees) some loss saw, kept out of the novel-view means:
    /// 0 for a single-view fit, 0,180 with the symmetry assumption.
    #[arg(long, value_delimiter = ',', default_value = "0")]
    supervised: Vec<f32>,
}

pub fn run(a: &Args) -> Result<()> {
    let out = a.out.clone().unwrap_or_else(|| a.checkpoint.clone());
    let r = svrf::eval::eval_checkpoint(&a.checkpoint, &a.truth, &a.supervised, &out)?;
    print!("{}", r.markdown);
    println!("→ {} and {}", r.json.display(), r.md.display());
    Ok(())
}

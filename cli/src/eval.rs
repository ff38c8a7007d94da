//! `svrf eval`: metrics of a fitted field against ground-truth views, per
//! angle (`nerf::eval`): PSNR, SSIM, silhouette IoU and width. Writes JSON
//! and a markdown table.

use anyhow::{Context, Result};
use scene::dataset::nerf_synthetic;
use serde_json::json;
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
    let model = nerf::prior::fitted::load_renderer(&a.checkpoint)
        .with_context(|| format!("loading {}", a.checkpoint.display()))?;
    let truth: Vec<_> = nerf_synthetic::read(&a.truth, true)?
        .into_iter()
        .filter_map(|v| {
            let cam = v.camera();
            v.image.map(|i| (cam, i))
        })
        .collect();
    let e = nerf::eval::evaluate_with(&|cam| model.render(cam).image, &truth, None, &a.supervised);
    let (psnr, ssim, iou) = e.mean_all();
    let doc = json!({"views": e.angles, "mean": {"psnr": psnr, "ssim": ssim, "iou": iou},
        "canonical_psnr": e.canonical_psnr, "supervised_angles": e.supervised_angles,
        "supervised_psnr": e.supervised_psnr, "novel_psnr": e.novel_psnr, "width_ratio": e.width_ratio,
        "checkpoint": a.checkpoint, "truth": a.truth});
    let md = format!("{}| mean of all views | PSNR {psnr:.2} dB | SSIM {ssim:.3} | IoU {iou:.3} |\n", e.markdown());
    let out = a.out.clone().unwrap_or_else(|| a.checkpoint.clone());
    autodiff::io::atomic_write(&out.join("metrics.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    autodiff::io::atomic_write(&out.join("metrics.md"), md.as_bytes())?;
    print!("{md}");
    println!("→ {} and {}", out.join("metrics.json").display(), out.join("metrics.md").display());
    Ok(())
}

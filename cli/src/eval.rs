//! `svrf eval`: metrics of a fitted field against ground-truth renders, per
//! angle: PSNR, SSIM, silhouette IoU (opacity > 0.5 against the true alpha)
//! and silhouette width. Writes JSON and a markdown table.

use anyhow::{Context, Result};
use nerf::dataset::nerf_synthetic;
use nerf::fit::Trainer;
use nerf::metrics::{psnr, silhouette_iou, silhouette_width, ssim};
use serde_json::json;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Folder holding checkpoint.safetensors.
    #[arg(long)]
    checkpoint: PathBuf,
    /// Ground truth: a NeRF-synthetic folder (e.g. DIR/<car>/eval).
    #[arg(long)]
    truth: PathBuf,
    /// Output folder for metrics.json and metrics.md (default: the checkpoint folder).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Degrees of a camera on the ring, from its position.
pub fn ring_angle(c: &nerf::camera::Camera) -> f32 {
    let p = c.position();
    p.x.atan2(p.z).to_degrees().rem_euclid(360.0)
}

/// Per-angle metrics of `model` against `truth`: (JSON document, markdown table).
pub fn evaluate(model: &nerf::fit::Model, truth: &[nerf::dataset::View]) -> (serde_json::Value, String) {
    let mut rows = Vec::new();
    let mut md = String::from(
        "| view | angle ° | PSNR dB | SSIM | IoU | silhouette width px (true) |\n|---|---|---|---|---|---|\n",
    );
    for v in truth {
        let img = v.image.as_ref().expect("loaded");
        let cam = v.camera();
        let r = model.render(&cam);
        let (p, s, iou) = (psnr(&r.image, img), ssim(&r.image, img), silhouette_iou(&r.image, img));
        let (w, wt) = (silhouette_width(&r.image), silhouette_width(img));
        let deg = ring_angle(&cam);
        md += &format!("| {} | {deg:.0} | {p:.2} | {s:.3} | {iou:.3} | {w} ({wt}) |\n", v.name);
        rows.push(json!({"view": v.name, "angle_deg": deg, "psnr": p, "ssim": s, "iou": iou, "silhouette_width": w, "true_silhouette_width": wt}));
    }
    let mean = |k: &str| rows.iter().map(|r| r[k].as_f64().unwrap_or(0.0)).sum::<f64>() / rows.len().max(1) as f64;
    md += &format!("| mean | | {:.2} | {:.3} | {:.3} | |\n", mean("psnr"), mean("ssim"), mean("iou"));
    let doc = json!({"views": rows, "mean": {"psnr": mean("psnr"), "ssim": mean("ssim"), "iou": mean("iou")}});
    (doc, md)
}

pub fn run(a: &Args) -> Result<()> {
    let model = Trainer::load(&a.checkpoint).with_context(|| format!("loading {}", a.checkpoint.display()))?.model;
    let truth = nerf_synthetic::read(&a.truth, true)?;
    let out = a.out.clone().unwrap_or_else(|| a.checkpoint.clone());
    let (mut doc, md) = evaluate(&model, &truth);
    doc["checkpoint"] = json!(a.checkpoint);
    doc["truth"] = json!(a.truth);
    autodiff::io::atomic_write(&out.join("metrics.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    autodiff::io::atomic_write(&out.join("metrics.md"), md.as_bytes())?;
    print!("{md}");
    println!("→ {} and {}", out.join("metrics.json").display(), out.join("metrics.md").display());
    Ok(())
}

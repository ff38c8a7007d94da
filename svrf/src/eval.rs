//! `svrf eval`: a fitted field against ground-truth views, per angle
//! (`nerf::eval`: PSNR, SSIM, silhouette IoU, width), written as
//! `metrics.json` and `metrics.md`.

use crate::error::{ExperimentError, Result};
use crate::output::write;
use scene::dataset::nerf_synthetic;
use serde_json::json;
use std::path::{Path, PathBuf};

/// What `svrf eval` wrote: the markdown table and where both files are.
pub struct EvalReport {
    pub markdown: String,
    pub json: PathBuf,
    pub md: PathBuf,
}

/// Evaluates the field in `checkpoint` (any fit's folder) against the
/// NeRF-synthetic folder `truth`, keeping the `supervised` angles out of
/// the novel means, and writes both files into `out`.
pub fn eval_checkpoint(checkpoint: &Path, truth: &Path, supervised: &[f32], out: &Path) -> Result<EvalReport> {
    let model = nerf::prior::fitted::load_renderer(checkpoint)
        .map_err(|e| ExperimentError::from(e).context(format!("loading {}", checkpoint.display())))?;
    let views: Vec<_> = nerf_synthetic::read(truth, true)?
        .into_iter()
        .filter_map(|v| {
            let cam = v.camera();
            v.image.map(|i| (cam, i))
        })
        .collect();
    // A car folder's width views sit beside its eval views (`DIR/<car>/width`).
    let width_dir = truth.parent().map(|p| p.join("width"));
    let width = match width_dir.filter(|d| d.join("transforms.json").is_file()) {
        Some(d) => Some(nerf_synthetic::read(&d, true)?.into_iter().filter_map(|v| v.image).collect::<Vec<_>>()),
        None => None,
    };
    let render = |cam: &geometry::camera::Camera| model.render(cam).image;
    let e = nerf::eval::evaluate_with(&render, &views, None, supervised).with_widths(&render, width.as_deref());
    let (psnr, ssim, iou) = e.mean_all();
    let doc = json!({"views": e.angles, "mean": {"psnr": psnr, "ssim": ssim, "iou": iou},
        "canonical_psnr": e.canonical_psnr, "supervised_angles": e.supervised_angles,
        "supervised_psnr": e.supervised_psnr, "novel_psnr": e.novel_psnr, "width_ratio": e.width_ratio,
        "checkpoint": checkpoint, "truth": truth});
    let markdown =
        format!("{}| mean of all views | PSNR {psnr:.2} dB | SSIM {ssim:.3} | IoU {iou:.3} |\n", e.markdown());
    let (json_path, md_path) = (out.join("metrics.json"), out.join("metrics.md"));
    write(&json_path, serde_json::to_string_pretty(&doc).expect("serialisable").as_bytes())?;
    write(&md_path, markdown.as_bytes())?;
    Ok(EvalReport { markdown, json: json_path, md: md_path })
}

//! `svrf export`: a fitted field's surface as a mesh (GLB, PLY, OBJ) or a
//! coloured point cloud (PLY), in the field's frame (`svrf::export`).

use anyhow::Result;
use std::path::PathBuf;
use svrf::export::write::Format;
use svrf::export::{ExportConfig, Threshold};
use svrf::output::export_checkpoint;

#[derive(clap::Args)]
pub struct Args {
    /// Folder holding checkpoint.safetensors (a fit, an adversarial run, or `svrf fit --prior`).
    #[arg(long)]
    checkpoint: PathBuf,
    /// File format [default: from --out's extension, else glb].
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// Write the surface's vertices as a coloured point cloud (PLY only).
    #[arg(long)]
    points: bool,
    /// Grid points per axis over the box [−0.6, 0.6]³.
    #[arg(long, default_value_t = ExportConfig::default().resolution)]
    resolution: usize,
    /// The density σ of the surface [default: auto, calibrated so the surface's silhouettes match the field's opacity ≥ ½ at the six ring angles].
    #[arg(long)]
    threshold: Option<f32>,
    /// Output file.
    #[arg(long)]
    out: PathBuf,
}

fn format_of(a: &Args) -> Result<Format> {
    let ext = a.out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let format = match (a.format, ext.as_deref()) {
        (Some(f), _) => f,
        (None, Some("ply")) => Format::Ply,
        (None, Some("obj")) => Format::Obj,
        (None, _) => Format::Glb,
    };
    anyhow::ensure!(!a.points || format == Format::Ply, "--points writes a PLY point cloud: use --format ply");
    Ok(format)
}

pub fn run(a: &Args) -> Result<()> {
    let format = format_of(a)?;
    let cfg = ExportConfig {
        resolution: a.resolution,
        threshold: a.threshold.map_or(Threshold::Auto, Threshold::Sigma),
        ..ExportConfig::default()
    };
    let mesh = export_checkpoint(&a.checkpoint, &cfg, format, a.points, &a.out)?;
    let how = match mesh.calibration_iou {
        Some(iou) => format!("auto, silhouette IoU {iou:.3} against the renders"),
        None => "given".into(),
    };
    let what = if a.points {
        format!("{} points", mesh.positions.len())
    } else {
        format!("{} vertices, {} triangles", mesh.positions.len(), mesh.triangles.len())
    };
    println!("σ = {:.3} ({how}): {what} → {}", mesh.threshold, a.out.display());
    Ok(())
}

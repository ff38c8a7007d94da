//! What every job writes: files (atomically), folders, and a model's views
//! as a PNG row and a GIF turntable.

use crate::error::{ExperimentError, Result};

/// Writes `bytes` to `path` atomically.
pub(crate) fn write(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    Ok(autodiff::io::atomic_write(path, bytes)?)
}

/// Creates the folder `dir`.
pub(crate) fn create_dir(dir: &std::path::Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| ExperimentError::File { path: dir.into(), msg: e.to_string() })
}

/// Nearest-neighbour upscale, for viewing 32×32 renders.
pub fn upscale(img: &geometry::image::Image, k: u32) -> geometry::image::Image {
    let mut out = geometry::image::Image::new(img.width * k, img.height * k);
    for y in 0..out.height {
        for x in 0..out.width {
            out.data[(y * out.width + x) as usize] = img.at(x / k, y / k);
        }
    }
    out
}

/// Writes the Fig. 8 row of `model` at `angles` through `rig` (with depth
/// and opacity rows when `depth`) to `out`, and a 36-frame turntable to `gif`
/// (with its frames in one row beside it, `gif` as `.png`, for `report.html`).
pub fn write_views(
    model: &dyn nerf::render::Render,
    rig: &geometry::rig::Rig,
    angles: &[f32],
    out: &std::path::Path,
    depth: bool,
    gif: Option<&std::path::Path>,
    scale: u32,
) -> Result<()> {
    use nerf::model::{depth_image, opacity_image};
    let renders: Vec<_> = angles.iter().map(|&deg| model.render(&rig.camera(deg))).collect();
    let mut tiles: Vec<geometry::image::Image> = renders.iter().map(|r| r.image.clone()).collect();
    if depth {
        let (near, far) = model.bound().near_far(&rig.camera(0.0));
        tiles.extend(renders.iter().map(|r| depth_image(r, near, far)));
        tiles.extend(renders.iter().map(opacity_image));
    }
    let tiles: Vec<_> = tiles.iter().map(|t| upscale(t, scale)).collect();
    geometry::image::Image::grid(&tiles, angles.len()).save_png(out)?;
    if let Some(g) = gif {
        let frames: Vec<_> =
            (0..36).map(|k| upscale(&model.render(&rig.camera(k as f32 * 10.0)).image, scale)).collect();
        geometry::image::Image::save_gif(&frames, g)?;
        // The same frames side by side, for report.html's slider.
        geometry::image::Image::grid(&frames, frames.len()).save_png(&g.with_extension("png"))?;
    }
    Ok(())
}

/// `svrf render`: the field in the fit folder `checkpoint` seen by a rig
/// of `size`-pixel cameras, as [`write_views`] writes it.
pub fn render_checkpoint(
    checkpoint: &std::path::Path,
    size: u32,
    angles: &[f32],
    out: &std::path::Path,
    depth: bool,
    gif: Option<&std::path::Path>,
    scale: u32,
) -> Result<()> {
    let model = nerf::prior::fitted::load_renderer(checkpoint)
        .map_err(|e| ExperimentError::from(e).context(format!("loading {}", checkpoint.display())))?;
    write_views(model.as_ref(), &geometry::rig::Rig::with_out_size(size), angles, out, depth, gif, scale)
}

/// `svrf export`: the field in the fit folder `checkpoint` out as `format`
/// (a point cloud with `points`) to `out`, atomically; returns the mesh.
pub fn export_checkpoint(
    checkpoint: &std::path::Path,
    cfg: &crate::export::ExportConfig,
    format: crate::export::write::Format,
    points: bool,
    out: &std::path::Path,
) -> Result<crate::export::FieldMesh> {
    let field = nerf::prior::fitted::load_renderer(checkpoint)
        .map_err(|e| ExperimentError::from(e).context(format!("loading {}", checkpoint.display())))?;
    let name = checkpoint.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "field".into());
    let mesh = crate::export::extract(field.as_ref(), cfg, &name)
        .map_err(|e| ExperimentError::from(e).context(format!("exporting {}", checkpoint.display())))?;
    crate::export::write::write(&mesh, format, points, out)
        .map_err(|e| ExperimentError::from(e).context(format!("writing {}", out.display())))?;
    Ok(mesh)
}

/// The repository's commit (`git rev-parse --short HEAD`), for a result's
/// provenance; "unknown" outside a git checkout.
pub fn git_commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or_else(|| "unknown".into(), |o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// Today's date in UTC, `YYYY-MM-DD`, for a result's provenance.
pub fn utc_date() -> String {
    humantime::format_rfc3339(std::time::SystemTime::now()).to_string()[..10].to_string()
}

//! The NeRF-synthetic layout (Mildenhall et al. 2020's Blender scenes):
//! `transforms.json` with `camera_angle_x` and, per frame, a `file_path`
//! (without extension, relative to the JSON) and a 4×4 `transform_matrix`
//! (camera-to-world, OpenGL camera, rows). Images are RGBA PNGs.

use super::{read_text, DatasetError, View};
use crate::dataset::pose::{from_rows, to_rows};
use geometry::camera::validate_c2w;
use geometry::error::FileError;
use geometry::image::Image;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Serialize, Deserialize)]
struct Transforms {
    camera_angle_x: f32,
    frames: Vec<Frame>,
}

#[derive(Serialize, Deserialize)]
struct Frame {
    file_path: String,
    transform_matrix: [[f32; 4]; 4],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rotation: Option<f32>,
}

/// Writes `views` (with images) as `dir/transforms.json` + `dir/<name>.png`.
/// All views must share one field of view.
pub fn write(dir: &Path, views: &[View]) -> Result<(), DatasetError> {
    let fov = views.first().map(|v| v.fov_x).unwrap_or(0.0);
    let mut frames = Vec::new();
    for v in views {
        let img = v
            .image
            .as_ref()
            .ok_or_else(|| DatasetError::from(FileError::format(dir, format!("view {} has no image", v.name))))?;
        img.save_png(&dir.join(format!("{}.png", v.name)))?;
        let r = to_rows(&v.c2w);
        let rows = [0, 1, 2, 3].map(|i| [r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]]);
        frames.push(Frame { file_path: format!("./{}", v.name), transform_matrix: rows, rotation: None });
    }
    let json = serde_json::to_string_pretty(&Transforms { camera_angle_x: fov, frames }).expect("serialisable");
    let path = dir.join("transforms.json");
    autodiff::io::atomic_write(&path, json.as_bytes())
        .map_err(|e| DatasetError::from(FileError::format(path, e.to_string())))
}

/// Reads `dir/transforms.json` (or a given JSON file) and, with
/// `load_images`, every frame's PNG. Poses must be finite rigid transforms.
pub fn read(path: &Path, load_images: bool) -> Result<Vec<View>, DatasetError> {
    let json = if path.is_dir() { path.join("transforms.json") } else { path.to_path_buf() };
    let base = json.parent().unwrap_or(Path::new(".")).to_path_buf();
    let fail = |msg: String| DatasetError::from(FileError::format(&json, msg));
    let t: Transforms =
        serde_json::from_str(&read_text(&json)?).map_err(|e| fail(format!("malformed transforms.json: {e}")))?;
    if !(t.camera_angle_x > 0.0 && t.camera_angle_x < std::f32::consts::PI) {
        return Err(fail(format!("camera_angle_x {} is not a field of view in radians", t.camera_angle_x)));
    }
    if t.frames.is_empty() {
        return Err(fail("no frames".into()));
    }
    let mut views = Vec::with_capacity(t.frames.len());
    for (k, f) in t.frames.iter().enumerate() {
        let flat: [f32; 16] = std::array::from_fn(|i| f.transform_matrix[i / 4][i % 4]);
        let c2w = from_rows(&flat);
        validate_c2w(&c2w).map_err(|e| fail(format!("frame {k} ({}): {e}", f.file_path)))?;
        let rel = f.file_path.trim_start_matches("./");
        if !super::stays_inside(rel) {
            return Err(fail(format!("frame {k}: file_path {:?} leaves the dataset's folder", f.file_path)));
        }
        let name = Path::new(rel).file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let (mut width, mut height, mut image) = (0, 0, None);
        if load_images {
            let mut p = base.join(rel);
            if p.extension().is_none() {
                p.set_extension("png");
            }
            let img = Image::load(&p)?;
            if let Some(first) = views.first().map(|v: &View| (v.width, v.height)) {
                if first != (img.width, img.height) {
                    return Err(DatasetError::Image(geometry::image::ImageError::WrongSize {
                        path: p,
                        got_w: img.width,
                        got_h: img.height,
                        want_w: first.0,
                        want_h: first.1,
                    }));
                }
            }
            (width, height) = (img.width, img.height);
            image = Some(img);
        }
        views.push(View { name, c2w, fov_x: t.camera_angle_x, width, height, image });
    }
    Ok(views)
}

//! The SRN cars layout (Sitzmann et al. 2019, as pixelNeRF and SSDNeRF
//! read it): `intrinsics.txt` (`f cx cy 0.` / `0. 0. 0.` / `1.` / `H W`),
//! `pose/<id>.txt` (16 numbers, a row-major camera-to-world, OpenCV camera,
//! z-up world) and, when present, `rgb/<id>.png`. Poses are converted to
//! our convention (OpenGL camera, y-up world) on reading.

use super::{read_text, DatasetError, View};
use crate::dataset::pose::{from_rows, srn_to_ours};
use geometry::error::FileError;
use geometry::image::Image;
use std::path::Path;

/// The SRN intrinsics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SrnIntrinsics {
    pub focal: f32,
    pub cx: f32,
    pub cy: f32,
    pub width: u32,
    pub height: u32,
}

impl SrnIntrinsics {
    /// The horizontal field of view `2·atan(W / 2f)`.
    pub fn fov_x(&self) -> f32 {
        2.0 * (0.5 * self.width as f32 / self.focal).atan()
    }
}

/// Parses `intrinsics.txt`.
pub fn read_intrinsics(path: &Path) -> Result<SrnIntrinsics, DatasetError> {
    let text = read_text(path)?;
    let fail = |msg: &str| DatasetError::from(FileError::format(path, msg));
    let lines: Vec<Vec<f32>> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|t| t.parse::<f32>()).collect::<Result<Vec<_>, _>>())
        .collect::<Result<_, _>>()
        .map_err(|_| fail("intrinsics.txt holds a value that is not a number"))?;
    if lines.len() < 4 || lines[0].len() < 3 || lines[3].len() < 2 {
        return Err(fail("expected the SRN 4-line form: `f cx cy 0.`, `0. 0. 0.`, `1.`, `H W`"));
    }
    let (focal, cx, cy) = (lines[0][0], lines[0][1], lines[0][2]);
    let (h, w) = (lines[3][0], lines[3][1]);
    if !(focal > 0.0 && focal.is_finite() && h >= 1.0 && w >= 1.0) {
        return Err(fail("focal length and image size must be positive"));
    }
    Ok(SrnIntrinsics { focal, cx, cy, width: w as u32, height: h as u32 })
}

/// Reads every pose of an SRN folder (sorted by file name) and, with
/// `load_images`, the matching `rgb/<id>.png` (which must exist).
pub fn read(dir: &Path, load_images: bool) -> Result<(SrnIntrinsics, Vec<View>), DatasetError> {
    let intr = read_intrinsics(&dir.join("intrinsics.txt"))?;
    let pose_dir = dir.join("pose");
    let mut files: Vec<_> = std::fs::read_dir(&pose_dir)
        .map_err(|source| DatasetError::from(FileError::io(&pose_dir, source)))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "txt"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(DatasetError::from(FileError::format(pose_dir, "no pose files")));
    }
    let mut views = Vec::with_capacity(files.len());
    for f in files {
        let fail = |msg: String| DatasetError::from(FileError::format(&f, msg));
        let vals: Vec<f32> = read_text(&f)?
            .split_whitespace()
            .map(|t| t.parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| fail("pose holds a value that is not a number".into()))?;
        let arr: [f32; 16] =
            vals.try_into().map_err(|v: Vec<f32>| fail(format!("expected 16 numbers, found {}", v.len())))?;
        let c2w = srn_to_ours(from_rows(&arr)).map_err(|e| fail(e.to_string()))?;
        let name = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let image = if load_images {
            Some(Image::load_sized(&dir.join("rgb").join(format!("{name}.png")), intr.width, intr.height)?)
        } else {
            None
        };
        views.push(View { name, c2w, fov_x: intr.fov_x(), width: intr.width, height: intr.height, image });
    }
    Ok((intr, views))
}

//! Datasets on disk: the NeRF-synthetic layout (our default), the SRN cars
//! layout, pose conventions, and the procedural car dataset generator.

pub mod cars;
pub mod hemisphere;
pub mod nerf_synthetic;
pub mod pose;
pub mod resume;
pub mod srn;

use geometry::error::FileError;
use std::path::{Component, Path};

/// Whether a path a dataset file names stays inside the dataset's folder:
/// relative, and made of plain names (no `..`, no root, no drive).
pub fn stays_inside(rel: &str) -> bool {
    let p = Path::new(rel);
    !rel.is_empty() && p.components().all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
}

/// A dataset problem, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error(transparent)]
    Image(#[from] geometry::image::ImageError),
    #[error(transparent)]
    Scene(#[from] crate::SceneError),
}

/// One posed view: camera-to-world (OpenGL axes, y-up world), horizontal
/// field of view, and the image when it was loaded.
#[derive(Clone, Debug)]
pub struct View {
    pub name: String,
    pub c2w: glam::Mat4,
    pub fov_x: f32,
    pub width: u32,
    pub height: u32,
    pub image: Option<geometry::image::Image>,
}

impl View {
    /// This view's camera.
    pub fn camera(&self) -> geometry::camera::Camera {
        geometry::camera::Camera {
            c2w: self.c2w,
            width: self.width,
            height: self.height,
            fov_x: self.fov_x,
            near: geometry::camera::PAPER_NEAR,
        }
    }
}

pub(crate) fn read_text(path: &std::path::Path) -> Result<String, DatasetError> {
    std::fs::read_to_string(path).map_err(|source| DatasetError::from(FileError::io(path, source)))
}

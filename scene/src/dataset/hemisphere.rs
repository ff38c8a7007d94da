//! A scene in the NeRF-synthetic layout, made by our renderer: the test and
//! the measurement of "any posed dataset fits", since the Blender
//! scenes themselves cannot ship.
//!
//! Like Mildenhall et al.'s scenes: cameras on the upper hemisphere at
//! radius 4 looking at the origin, Blender's 0.6911 rad field of view, an
//! object spanning ±1.5 along its longest axis, RGBA images (transparent
//! background). The renderer works in our normalised frame (unit diagonal),
//! so the cameras are rendered at radius 4/s and written at radius 4, which
//! is the same picture as the object and its lights scaled by s.

use super::{nerf_synthetic, DatasetError, View};
use crate::dataset::cars::dataset_scene;
use crate::procedural::car;
use crate::render::{render, PreparedMesh};
use geometry::camera::Camera;
use geometry::error::FileError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// What [`write`] makes.
#[derive(Clone, Debug)]
pub struct HemisphereConfig {
    /// Frames; the last is the one a test holds out.
    pub views: usize,
    /// Image side, pixels.
    pub size: u32,
    /// Camera distance from the origin (Blender's scenes: 4).
    pub radius: f32,
    /// Half the object's longest extent (Blender's scenes: about 1.5).
    pub half_extent: f32,
    /// Horizontal field of view, radians (Blender's: 0.6911).
    pub fov_x: f32,
    /// Seeds the car and the camera positions.
    pub seed: u64,
}

impl Default for HemisphereConfig {
    fn default() -> Self {
        HemisphereConfig { views: 21, size: 400, radius: 4.0, half_extent: 1.5, fov_x: 0.6911, seed: 0 }
    }
}

/// Renders procedural car `cfg.seed` from `cfg.views` cameras on the upper
/// hemisphere (azimuth uniform, elevation 10°–60°, both from a seeded RNG)
/// and writes `dir/transforms.json` with one RGBA PNG per frame.
pub fn write(dir: &Path, cfg: &HemisphereConfig) -> Result<Vec<View>, DatasetError> {
    std::fs::create_dir_all(dir).map_err(|source| DatasetError::from(FileError::io(dir, source)))?;
    let (_, mut mesh) = car(cfg.seed, 0);
    mesh.normalize();
    let scale = cfg.half_extent / (0.5 * mesh.bounds().extent().max_element());
    let scene = PreparedMesh::new(mesh)?;
    let mut look = dataset_scene();
    look.supersample = 2;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x4e65_5246);
    let mut views = Vec::with_capacity(cfg.views);
    for k in 0..cfg.views {
        let (azimuth, elevation) = (rng.gen_range(0.0..360.0f32), rng.gen_range(10.0..60.0f32));
        let fov_deg = cfg.fov_x.to_degrees();
        let mut camera = Camera::on_ring(azimuth, elevation, cfg.radius / scale, fov_deg, cfg.size, cfg.size);
        let image = render(&scene, &camera, &look).image;
        camera.c2w.w_axis = (camera.position() * scale).extend(1.0);
        views.push(View {
            name: format!("r_{k}"),
            c2w: camera.c2w,
            fov_x: camera.fov_x,
            width: cfg.size,
            height: cfg.size,
            image: Some(image),
        });
    }
    nerf_synthetic::write(dir, &views)?;
    Ok(views)
}

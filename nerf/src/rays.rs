//! Rays: one per pixel centre of a camera, as arrays, with the near and far
//! bounds of the normalised object (the first stage after the pose).
//!
//! Rays carry JaxNeRF's un-normalised direction (camera-space z = −1), so a
//! sample at t lies at depth t. Every mesh is normalised to a unit
//! bounding-box diagonal, so it lies inside a sphere of radius 0.5 around
//! the origin; a camera at distance R sees it between depths `R − 0.5` and
//! `R + 0.5` along its axis. [`bounds_for`] adds a margin.

use crate::camera::Camera;
use ndarray::{Array2, Axis};

/// Rays of one image (or any set), as arrays.
#[derive(Clone, Debug)]
pub struct Rays {
    pub origins: Array2<f32>,
    /// Un-normalised directions (camera z = −1).
    pub dirs: Array2<f32>,
    pub near: f32,
    pub far: f32,
}

impl Rays {
    /// Number of rays.
    pub fn len(&self) -> usize {
        self.origins.nrows()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The rays at `idx`.
    pub fn select(&self, idx: &[usize]) -> Rays {
        Rays {
            origins: self.origins.select(Axis(0), idx),
            dirs: self.dirs.select(Axis(0), idx),
            near: self.near,
            far: self.far,
        }
    }
}

/// Near and far depths for a camera looking at the normalised object.
pub fn bounds_for(camera: &Camera) -> (f32, f32) {
    let r = camera.position().length();
    ((r - 0.6).max(camera.near), r + 0.6)
}

/// One ray per pixel centre, row-major (pixel (i, j) at index j·W + i).
pub fn camera_rays(camera: &Camera) -> Rays {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut origins = Array2::zeros((w * h, 3));
    let mut dirs = Array2::zeros((w * h, 3));
    let o = camera.position();
    for j in 0..h {
        for i in 0..w {
            let d = camera.c2w.transform_vector3(camera.camera_dir(i as f32 + 0.5, j as f32 + 0.5));
            let k = j * w + i;
            for c in 0..3 {
                origins[[k, c]] = o[c];
                dirs[[k, c]] = d[c];
            }
        }
    }
    let (near, far) = bounds_for(camera);
    Rays { origins, dirs, near, far }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_rays_and_bounds() {
        let cam = Camera::paper(0.0, 8);
        let rays = camera_rays(&cam);
        assert_eq!(rays.len(), 64);
        assert!((rays.near - 2.4).abs() < 1e-5 && (rays.far - 3.6).abs() < 1e-5);
        // The centre pixels point down −z with z = −1 exactly.
        assert!((rays.dirs[[27, 2]] + 1.0).abs() < 1e-6);
    }
}

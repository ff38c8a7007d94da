//! Rays: one per pixel centre of a camera, as arrays, each with the near and
//! far depths of its own camera around the scene bound (the first stage
//! after the pose).
//!
//! Rays carry JaxNeRF's un-normalised direction (camera-space z = −1), so a
//! sample at t lies at depth t; a camera at distance d from the bound's
//! centre sees it between depths `d − r` and `d + r`
//! ([`SceneBound::near_far`]).

use crate::bound::SceneBound;
use geometry::camera::Camera;
use ndarray::{Array1, Array2, Axis};

/// Rays of one image (or any set), as arrays.
#[derive(Clone, Debug)]
pub struct Rays {
    pub origins: Array2<f32>,
    /// Un-normalised directions (camera z = −1).
    pub dirs: Array2<f32>,
    /// (R) near and far depths, each ray its own camera's.
    pub near: Array1<f32>,
    pub far: Array1<f32>,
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
            near: self.near.select(Axis(0), idx),
            far: self.far.select(Axis(0), idx),
        }
    }

    /// These rays followed by `other`'s.
    pub fn concat(&self, other: &Rays) -> Rays {
        let cat2 = |a: &Array2<f32>, b: &Array2<f32>| ndarray::concatenate(Axis(0), &[a.view(), b.view()]);
        let cat1 = |a: &Array1<f32>, b: &Array1<f32>| ndarray::concatenate(Axis(0), &[a.view(), b.view()]);
        Rays {
            origins: cat2(&self.origins, &other.origins).expect("3 columns"),
            dirs: cat2(&self.dirs, &other.dirs).expect("3 columns"),
            near: cat1(&self.near, &other.near).expect("1-D"),
            far: cat1(&self.far, &other.far).expect("1-D"),
        }
    }
}

/// One ray per pixel centre, row-major (pixel (i, j) at index j·W + i),
/// between the near and far depths of `bound` seen from `camera`.
pub fn camera_rays(camera: &Camera, bound: &SceneBound) -> Rays {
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
    let (near, far) = bound.near_far(camera);
    Rays { origins, dirs, near: Array1::from_elem(w * h, near), far: Array1::from_elem(w * h, far) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_rays_and_bounds() {
        let cam = Camera::paper(0.0, 8);
        let rays = camera_rays(&cam, &SceneBound::OBJECT);
        assert_eq!(rays.len(), 64);
        assert!(rays.near.iter().all(|n| (n - 2.4).abs() < 1e-5) && rays.far.iter().all(|f| (f - 3.6).abs() < 1e-5));
        // The centre pixels point down −z with z = −1 exactly.
        assert!((rays.dirs[[27, 2]] + 1.0).abs() < 1e-6);
    }
}

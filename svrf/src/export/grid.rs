//! The field's density sampled on a regular grid over the scene's box
//! `[−b, b]³`, and what export reads off it: trilinear values and the
//! largest density along a camera ray (the level set's silhouette).

use glam::Vec3;
use ndarray::Array2;
use nerf::rays::Rays;
use nerf::render::Render;

/// σ at `n³` grid points, x fastest: point (i, j, k) is at
/// `−b + 2b·(i, j, k)/(n − 1)`.
pub struct DensityGrid {
    pub n: usize,
    pub bound: f32,
    pub sigma: Vec<f32>,
}

impl DensityGrid {
    /// Samples `field` on an `n³` grid over `[−bound, bound]³`, one z-slice
    /// of `n²` points per query. Directions point down −z (any direction
    /// does for σ, which has no view branch).
    pub fn sample(field: &dyn Render, n: usize, bound: f32) -> DensityGrid {
        let mut sigma = Vec::with_capacity(n * n * n);
        let mut points = Array2::zeros((n * n, 3));
        let mut dirs = Array2::zeros((n * n, 3));
        dirs.column_mut(2).fill(-1.0);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let p = Self::point_of(n, bound, i, j, k);
                    let r = j * n + i;
                    (points[[r, 0]], points[[r, 1]], points[[r, 2]]) = (p.x, p.y, p.z);
                }
            }
            sigma.extend(field.query(&points, &dirs).0.into_iter().map(|s| if s.is_finite() { s } else { 0.0 }));
        }
        DensityGrid { n, bound, sigma }
    }

    /// The position of grid point (i, j, k).
    pub fn point_of(n: usize, bound: f32, i: usize, j: usize, k: usize) -> Vec3 {
        let step = 2.0 * bound / (n - 1) as f32;
        Vec3::new(i as f32, j as f32, k as f32) * step - Vec3::splat(bound)
    }

    /// The spacing between grid points.
    pub fn spacing(&self) -> f32 {
        2.0 * self.bound / (self.n - 1) as f32
    }

    pub fn at(&self, i: usize, j: usize, k: usize) -> f32 {
        self.sigma[(k * self.n + j) * self.n + i]
    }

    /// Trilinear σ at `p` (0 outside the box).
    pub fn trilinear(&self, p: Vec3) -> f32 {
        let g = (p + Vec3::splat(self.bound)) / self.spacing();
        let top = (self.n - 1) as f32;
        if g.min_element() < 0.0 || g.max_element() > top {
            return 0.0;
        }
        let base = g.floor().min(Vec3::splat(top - 1.0));
        let f = g - base;
        let (i, j, k) = (base.x as usize, base.y as usize, base.z as usize);
        let mut v = 0.0;
        for (dz, wz) in [(0, 1.0 - f.z), (1, f.z)] {
            for (dy, wy) in [(0, 1.0 - f.y), (1, f.y)] {
                for (dx, wx) in [(0, 1.0 - f.x), (1, f.x)] {
                    v += wx * wy * wz * self.at(i + dx, j + dy, k + dz);
                }
            }
        }
        v
    }

    /// The largest trilinear σ along each ray between its near and far
    /// bounds, sampled every half grid spacing: a ray sees the level set
    /// σ = τ exactly when its maximum reaches τ.
    pub fn max_along(&self, rays: &Rays) -> Vec<f32> {
        let step = 0.5 * self.spacing();
        (0..rays.len())
            .map(|r| {
                let (near, far) = (rays.near[r], rays.far[r]);
                let count = ((far - near) / step).ceil().max(1.0) as usize;
                let o = Vec3::new(rays.origins[[r, 0]], rays.origins[[r, 1]], rays.origins[[r, 2]]);
                let d = Vec3::new(rays.dirs[[r, 0]], rays.dirs[[r, 1]], rays.dirs[[r, 2]]);
                (0..=count).map(|s| self.trilinear(o + d * (near + s as f32 * step))).fold(0.0, f32::max)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trilinear_reproduces_a_linear_function_and_the_grid_points() {
        let n = 5;
        let bound = 1.0;
        let f = |p: Vec3| 2.0 + p.x - 3.0 * p.y + 0.5 * p.z;
        let mut sigma = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    sigma.push(f(DensityGrid::point_of(n, bound, i, j, k)));
                }
            }
        }
        let g = DensityGrid { n, bound, sigma };
        for p in [Vec3::new(0.1, -0.3, 0.7), Vec3::new(-1.0, 1.0, 1.0), Vec3::new(0.99, 0.0, -0.5)] {
            assert!((g.trilinear(p) - f(p)).abs() < 1e-5, "{p}");
        }
        assert_eq!(g.trilinear(Vec3::new(1.5, 0.0, 0.0)), 0.0);
    }
}

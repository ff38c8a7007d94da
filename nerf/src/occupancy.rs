//! An occupancy grid that skips samples in empty space (Instant-NGP,
//! Müller et al. 2022, App. E.2; nerfacc's `OccGridEstimator`), and early
//! ray termination.
//!
//! The grid covers the field frame's cube `[−0.6, 0.6]³` with `res³` cells.
//! Each cell keeps a running density estimate, updated every
//! `update_every` steps from the field itself at one jittered point per
//! cell: `dᵢ ← max(decay·dᵢ, σ(xᵢ))`. A cell is occupied when the opacity
//! it would give over its own width, `1 − exp(−dᵢ·h)`, reaches
//! `threshold`, or when `dᵢ` reaches the grid's mean (nerfacc's
//! `min(occ_thre, mean)`, so a young field is not emptied at once). Until
//! the first update (`warmup`) every cell is occupied.
//!
//! Samples in unoccupied cells are not evaluated: their σ is 0, exactly
//! what a field that had learned the cell empty would give, and their
//! gradient is 0 as it would be there (`Tape::scatter_rows`).
//!
//! The densities are a buffer of the model's parameter store
//! (`occupancy.density`), so checkpoints save them and a resumed run
//! skips the same samples as a straight one.

use autodiff::nn::{ParamId, ParamStore};
use autodiff::Float;
use ndarray::{Array2, ArrayD};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The half-width of the cube the grid covers: the field frame's sphere.
const HALF: f32 = crate::bound::OBJECT_RADIUS;

/// How the grid is kept (defaults: [`OccupancyConfig::default`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OccupancyConfig {
    /// Cells per axis.
    pub resolution: usize,
    /// Opacity over one cell's width that makes the cell occupied.
    pub threshold: f32,
    /// Steps between updates (nerfacc: 16).
    pub update_every: u64,
    /// Steps before the first update: the grid is full until then.
    pub warmup: u64,
    /// The running estimate's decay per update (nerfacc: 0.95).
    pub decay: f32,
    /// Stop a ray's samples once its transmittance falls below this (0: never).
    pub early_stop: f32,
}

impl Default for OccupancyConfig {
    /// 32³ cells (one cell ≈ one pixel of our 32×32 views), opacity 0.01
    /// over a cell (nerfacc's `occ_thre`), updates every 16 steps after 64,
    /// decay 0.95, rays stopped at transmittance 10⁻⁴ (Instant-NGP).
    fn default() -> Self {
        OccupancyConfig { resolution: 32, threshold: 0.01, update_every: 16, warmup: 64, decay: 0.95, early_stop: 1e-4 }
    }
}

/// The grid of one field: its configuration and its density buffer.
#[derive(Clone, Debug)]
pub struct OccupancyGrid {
    pub cfg: OccupancyConfig,
    density: ParamId,
    updates: ParamId,
}

impl OccupancyGrid {
    /// Registers the buffers `occupancy.density` (`res³`, zeros) and
    /// `occupancy.updates` (how many updates it has had).
    pub fn new<F: Float>(cfg: OccupancyConfig, store: &mut ParamStore<F>) -> OccupancyGrid {
        let n = cfg.resolution;
        let density = store.add_buffer("occupancy.density", ArrayD::zeros(vec![n, n, n]));
        let updates = store.add_buffer("occupancy.updates", ArrayD::zeros(vec![1]));
        OccupancyGrid { cfg, density, updates }
    }

    /// The width of a cell in the field frame.
    pub fn cell(&self) -> f32 {
        2.0 * HALF / self.cfg.resolution as f32
    }

    /// Whether the grid has been updated at least once (before, nothing is skipped).
    pub fn is_active<F: Float>(&self, store: &ParamStore<F>) -> bool {
        store.value(self.updates)[[0]].f64() > 0.0
    }

    /// The cell of a field-frame point, or `None` outside the cube.
    fn cell_of(&self, p: [f32; 3]) -> Option<usize> {
        let n = self.cfg.resolution;
        let mut idx = 0;
        for c in p {
            let u = (c + HALF) / (2.0 * HALF) * n as f32;
            if !(u >= 0.0 && u < n as f32) {
                return None;
            }
            idx = idx * n + u as usize;
        }
        Some(idx)
    }

    /// The occupied cells (see the module docs), in the buffer's order.
    pub fn occupied<F: Float>(&self, store: &ParamStore<F>) -> Vec<bool> {
        let d = store.value(self.density);
        if !self.is_active(store) {
            return vec![true; d.len()];
        }
        let mean = d.iter().map(|v| v.f64()).sum::<f64>() / d.len() as f64;
        let by_opacity = -(1.0 - self.cfg.threshold as f64).ln() / self.cell() as f64;
        let level = by_opacity.min(mean);
        d.iter().map(|v| v.f64() >= level && v.f64() > 0.0).collect()
    }

    /// The share of occupied cells.
    pub fn occupancy<F: Float>(&self, store: &ParamStore<F>) -> f64 {
        let o = self.occupied(store);
        o.iter().filter(|&&b| b).count() as f64 / o.len() as f64
    }

    /// For field-frame points `(n, 3)`, which lie in an occupied cell.
    pub fn mask<F: Float>(&self, store: &ParamStore<F>, points: &Array2<F>) -> Vec<bool> {
        let occ = self.occupied(store);
        points
            .rows()
            .into_iter()
            .map(|p| {
                let q = [p[0].f64() as f32, p[1].f64() as f32, p[2].f64() as f32];
                self.cell_of(q).is_some_and(|i| occ[i])
            })
            .collect()
    }

    /// Whether step `step` (0-based, before it runs) updates the grid.
    pub fn due(&self, step: u64) -> bool {
        step >= self.cfg.warmup && (step - self.cfg.warmup).is_multiple_of(self.cfg.update_every.max(1))
    }

    /// One jittered point in every cell, in the buffer's order (field frame).
    pub fn probe_points<F: Float>(&self, rng: &mut impl Rng) -> Array2<F> {
        let n = self.cfg.resolution;
        let h = self.cell();
        let mut p = Array2::zeros((n * n * n, 3));
        for (i, mut row) in p.rows_mut().into_iter().enumerate() {
            let (x, y, z) = (i / (n * n), (i / n) % n, i % n);
            for (c, k) in [x, y, z].into_iter().enumerate() {
                row[c] = F::c((-HALF + h * (k as f32 + rng.gen::<f32>())) as f64);
            }
        }
        p
    }

    /// Folds the field's σ at [`Self::probe_points`] into the estimate.
    pub fn update<F: Float>(&self, store: &mut ParamStore<F>, sigma: &[F]) {
        let decay = F::c(self.cfg.decay as f64);
        let d = store.value_mut(self.density);
        assert_eq!(d.len(), sigma.len(), "occupancy update: one σ per cell");
        for (d, &s) in d.iter_mut().zip(sigma) {
            let s = if s.is_finite() { s } else { F::zero() };
            *d = (*d * decay).max(s);
        }
        let u = store.value_mut(self.updates);
        u[[0]] += F::one();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_grid_is_full_until_updated_then_keeps_only_dense_cells() {
        let mut store = ParamStore::<f32>::new();
        let g = OccupancyGrid::new(OccupancyConfig { resolution: 4, ..Default::default() }, &mut store);
        assert!(g.occupied(&store).iter().all(|&b| b));
        // σ = 50 in the cube's +x half, 0 elsewhere.
        let p = g.probe_points::<f32>(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0));
        let sigma: Vec<f32> = p.rows().into_iter().map(|r| if r[0] > 0.0 { 50.0 } else { 0.0 }).collect();
        g.update(&mut store, &sigma);
        let occ = g.occupied(&store);
        assert_eq!(occ.iter().filter(|&&b| b).count(), 32);
        let pts = ndarray::arr2(&[[0.3f32, 0.0, 0.0], [-0.3, 0.0, 0.0], [0.7, 0.0, 0.0], [f32::NAN, 0.0, 0.0]]);
        assert_eq!(g.mask(&store, &pts), vec![true, false, false, false]);
        // Decay: a cell no longer dense fades by `decay` an update.
        g.update(&mut store, &[0.0; 64]);
        let d = store.value(store.id("occupancy.density").unwrap());
        assert!(d.iter().all(|&v| v == 0.0 || v == 50.0 * 0.95));
    }

    #[test]
    fn updates_start_after_warmup_and_repeat() {
        let mut store = ParamStore::<f32>::new();
        let g = OccupancyGrid::new(OccupancyConfig { warmup: 64, update_every: 16, ..Default::default() }, &mut store);
        let due: Vec<u64> = (0..120).filter(|&s| g.due(s)).collect();
        assert_eq!(due, vec![64, 80, 96, 112]);
    }
}

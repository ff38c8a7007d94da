//! The multiresolution hash encoding of Instant-NGP (Müller et al. 2022,
//! Sec. 3, eqs. 2–4), as an op on a table of feature vectors.
//!
//! Level `l < L` is a grid of resolution `Nₗ = ⌊N_min · bˡ⌋`, with
//! `b = exp((ln N_max − ln N_min)/(L − 1))` (eq. 2–3). A point `x ∈ [0, 1]³`
//! lies in the cell of corner `v₀ = ⌊x·Nₗ⌋` with fractional position
//! `a = x·Nₗ − v₀`; each of its 8 corners `v` indexes row `h(v)` of the
//! level's table `Θₗ` (`T × F`):
//! - densely, `h(v) = v_x + v_y(Nₗ+1) + v_z(Nₗ+1)²`, when the level's
//!   `(Nₗ+1)³` vertices fit in T rows (1:1, no collisions);
//! - otherwise by the spatial hash of eq. 4, `h(v) = (v_x·1 ⊕ v_y·2654435761
//!   ⊕ v_z·805459861) mod T`, in wrapping `u32` arithmetic as `tiny-cuda-nn`.
//!
//! The level's features are the trilinear blend
//! `yₗ(x) = Σ_v w_v(a) Θₗ[h(v)]`, `w_v = Πᵢ (aᵢ if vᵢ = v₀ᵢ + 1 else 1 − aᵢ)`,
//! and the output concatenates the levels: `(n, L·F)`, level-major.
//!
//! y is linear in Θ, so its backward is the scatter-add
//! `∂Θₗ[h(v)] += w_v(a) · ∂yₗ(x)` over every point and corner. Colliding
//! corners add up (the hash's "gradient averaging" of Sec. 3). It runs one
//! level per task, each over the points in order, so every sum has a fixed
//! order: the gradient is bit-identical at any thread count, and a resumed
//! run reproduces a straight one. The points are constants (sample
//! positions carry no gradient in svrf), so no gradient flows to them.

use crate::check::suite::{u, Case};
use crate::{Float, Tape, Var};
use ndarray::{Array2, ArrayView3, Axis};
use rayon::prelude::*;

/// tiny-cuda-nn's primes for the spatial hash (eq. 4); the first is 1, so
/// along x neighbouring vertices stay neighbouring rows (cache coherence).
pub const PRIMES: [u32; 3] = [1, 2_654_435_761, 805_459_861];

/// The shape of a hash encoding (Instant-NGP's Table 1 names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct HashGrid {
    /// L, the number of levels.
    pub levels: usize,
    /// F, the features per level.
    pub features: usize,
    /// log₂ T, the rows of each level's table.
    pub log2_table: u32,
    /// N_min, the coarsest resolution.
    pub min_resolution: u32,
    /// N_max, the finest resolution.
    pub max_resolution: u32,
}

impl HashGrid {
    /// T, the rows of each level's table.
    pub fn table_rows(&self) -> usize {
        1 << self.log2_table
    }

    /// The shape of the parameter: `(L, T, F)`.
    pub fn table_shape(&self) -> [usize; 3] {
        [self.levels, self.table_rows(), self.features]
    }

    /// The encoding's width, `L·F`.
    pub fn output_dim(&self) -> usize {
        self.levels * self.features
    }

    /// `Nₗ = ⌊N_min · bˡ⌋` (eqs. 2–3); a single level has N_min.
    pub fn resolution(&self, level: usize) -> u32 {
        if self.levels < 2 {
            return self.min_resolution;
        }
        let (lo, hi) = (self.min_resolution as f64, self.max_resolution as f64);
        let growth = ((hi.ln() - lo.ln()) / (self.levels - 1) as f64).exp();
        (lo * growth.powi(level as i32) + 1e-9).floor() as u32
    }

    /// Whether level `l` indexes its table densely (its vertices fit in T rows).
    pub fn is_dense(&self, level: usize) -> bool {
        let side = self.resolution(level) as u64 + 1;
        side * side * side <= self.table_rows() as u64
    }

    /// The shape is usable: at least one level, 1, 2, 4 or 8 features, a table of
    /// 2–2³⁰ rows, and 1 ≤ N_min ≤ N_max ≤ 2¹⁶.
    pub fn validate(&self) -> Result<(), String> {
        let ok = self.levels >= 1
            && [1, 2, 4, 8].contains(&self.features)
            && (1..=30).contains(&self.log2_table)
            && self.min_resolution >= 1
            && self.min_resolution <= self.max_resolution
            && self.max_resolution <= 1 << 16;
        if ok {
            Ok(())
        } else {
            Err(format!("unusable hash grid {self:?}: need L ≥ 1, F of 1, 2, 4 or 8, 1 ≤ log2 T ≤ 30, 1 ≤ N_min ≤ N_max ≤ 65536"))
        }
    }
}

/// The 8 corners of one point at one level: table rows and trilinear weights.
#[derive(Clone, Copy, Debug)]
struct Corners {
    rows: [usize; 8],
    weights: [f64; 8],
}

/// The corners of `x ∈ [0, 1]³` (clamped; non-finite reads 0) at resolution `n`.
/// Corner k has bit i set when it is the far corner along axis i; its row
/// and weight come from two choices per axis (`hᵢ`, `wᵢ`), combined.
#[inline]
fn corners(x: [f32; 3], n: u32, dense: bool, rows: usize) -> Corners {
    let side = n + 1;
    let mut h = [[0u32; 2]; 3];
    let mut w = [[0f64; 2]; 3];
    for i in 0..3 {
        let xi = if x[i].is_finite() { (x[i] as f64).clamp(0.0, 1.0) } else { 0.0 };
        let p = xi * n as f64;
        // p ≥ 0, so truncation is ⌊p⌋; x = 1 lies in the last cell, at its far face.
        let c = (p as u32).min(n - 1);
        let a = p - c as f64;
        w[i] = [1.0 - a, a];
        // Dense: x + y·side + z·side² (in u32: side³ ≤ T ≤ 2³⁰); hashed: vᵢ·πᵢ.
        let stride = if dense { [1, side, side * side][i] } else { PRIMES[i] };
        h[i] = [c.wrapping_mul(stride), (c + 1).wrapping_mul(stride)];
    }
    let mut out = Corners { rows: [0; 8], weights: [0.0; 8] };
    for k in 0..8 {
        let (bx, by, bz) = (k & 1, (k >> 1) & 1, (k >> 2) & 1);
        let row = if dense { h[0][bx] + h[1][by] + h[2][bz] } else { h[0][bx] ^ h[1][by] ^ h[2][bz] };
        out.rows[k] = row as usize & (rows - 1);
        out.weights[k] = w[0][bx] * w[1][by] * w[2][bz];
    }
    out
}

/// `Σₖ wₖ Θ[rowₖ]` for one point and level, N features a row.
#[inline]
fn blend<F: Float, const N: usize>(t: &[F], c: &Corners) -> [F; N] {
    let mut acc = [F::zero(); N];
    for k in 0..8 {
        let (w, row) = (F::c(c.weights[k]), c.rows[k] * N);
        for f in 0..N {
            acc[f] += w * t[row + f];
        }
    }
    acc
}

/// `Θ[rowₖ] += wₖ g` for one point and level, N features a row.
#[inline]
fn spread<F: Float, const N: usize>(t: &mut [F], c: &Corners, g: &[F]) {
    for k in 0..8 {
        let (w, row) = (F::c(c.weights[k]), c.rows[k] * N);
        for f in 0..N {
            t[row + f] += w * g[f];
        }
    }
}

/// Every point's corners at one level (the tests' oracle reads them).
#[cfg(test)]
fn level_corners(grid: &HashGrid, level: usize, points: &Array2<f32>) -> Vec<Corners> {
    let (n, dense, rows) = (grid.resolution(level), grid.is_dense(level), grid.table_rows());
    points.rows().into_iter().map(|p| corners([p[0], p[1], p[2]], n, dense, rows)).collect()
}

/// Each level's resolution and whether it is dense.
fn levels(grid: &HashGrid) -> Vec<(u32, bool)> {
    (0..grid.levels).map(|l| (grid.resolution(l), grid.is_dense(l))).collect()
}

/// Points per task of the forward pass.
const CHUNK: usize = 1024;

/// The encoding computed directly (no tape): `(n, L·F)` from the table `(L, T, F)`.
/// Level-major within each chunk of points: one level's table (T·F values)
/// stays in cache while the chunk's points read it.
pub fn encode<F: Float>(grid: &HashGrid, table: ArrayView3<F>, points: &Array2<f32>) -> Array2<F> {
    let (nf, rows, width) = (grid.features, grid.table_rows(), grid.output_dim());
    let res = levels(grid);
    let table = table.as_standard_layout();
    let table = table.as_slice().expect("standard layout");
    let mut out = Array2::<F>::zeros((points.nrows(), width));
    let out_rows = out.axis_chunks_iter_mut(Axis(0), CHUNK);
    let point_rows: Vec<_> = points.axis_chunks_iter(Axis(0), CHUNK).collect();
    out_rows.into_par_iter().zip(point_rows).for_each(|(mut o, pts)| {
        let o = o.as_slice_mut().expect("standard layout");
        for (l, &(n, dense)) in res.iter().enumerate() {
            let t = &table[l * rows * nf..(l + 1) * rows * nf];
            for (i, p) in pts.rows().into_iter().enumerate() {
                let c = corners([p[0], p[1], p[2]], n, dense, rows);
                let o = &mut o[i * width + l * nf..i * width + (l + 1) * nf];
                match nf {
                    1 => o.copy_from_slice(&blend::<F, 1>(t, &c)),
                    2 => o.copy_from_slice(&blend::<F, 2>(t, &c)),
                    4 => o.copy_from_slice(&blend::<F, 4>(t, &c)),
                    _ => o.copy_from_slice(&blend::<F, 8>(t, &c)),
                }
            }
        }
    });
    out
}

/// `∂Θ`: the scatter-add of the module docs, one level per task, points in order.
fn scatter_add<F: Float>(grid: &HashGrid, points: &Array2<f32>, g: ndarray::ArrayView2<F>) -> ndarray::Array3<F> {
    let (nf, rows) = (grid.features, grid.table_rows());
    let res = levels(grid);
    let mut gt = ndarray::Array3::<F>::zeros(grid.table_shape());
    gt.axis_iter_mut(Axis(0)).into_par_iter().enumerate().for_each(|(l, mut gl)| {
        let gl = gl.as_slice_mut().expect("standard layout");
        let (n, dense) = res[l];
        for (p, gp) in points.rows().into_iter().zip(g.rows()) {
            let c = corners([p[0], p[1], p[2]], n, dense, rows);
            let gp = &gp.as_slice().expect("standard layout")[l * nf..(l + 1) * nf];
            match nf {
                1 => spread::<F, 1>(gl, &c, gp),
                2 => spread::<F, 2>(gl, &c, gp),
                4 => spread::<F, 4>(gl, &c, gp),
                _ => spread::<F, 8>(gl, &c, gp),
            }
        }
    });
    gt
}

impl<F: Float> Tape<F> {
    /// The hash encoding of the `(n, 3)` points in `[0, 1]³` with the table
    /// `(L, T, F)` (see the module docs); returns `(n, L·F)`.
    #[track_caller]
    pub fn hash_grid(&mut self, table: Var, points: &Array2<f32>, grid: &HashGrid) -> Var {
        let shape = self.value(table).shape().to_vec();
        assert!(shape == grid.table_shape(), "hash_grid: table {shape:?}, grid wants {:?}", grid.table_shape());
        assert!(points.ncols() == 3, "hash_grid: points must be (n, 3), got {:?}", points.dim());
        if let Err(e) = grid.validate() {
            panic!("hash_grid: {e}");
        }
        let view = self.value(table).view().into_dimensionality().expect("3-D table");
        let y = encode(grid, view, points).into_dyn();
        let (grid, points) = (*grid, points.clone());
        self.push("hash_grid", y, &[table], move |ctx| {
            let g = ctx.grad.view().into_dimensionality::<ndarray::Ix2>().expect("(n, L·F) gradient");
            vec![Some(scatter_add(&grid, &points, g).into_dyn())]
        })
    }
}

/// The grid of the gradient-check case: 3 levels of 64 rows, resolutions
/// 2, 5 and 12, so level 0 is dense and levels 1–2 hash, with collisions.
pub fn gradcheck_grid() -> HashGrid {
    HashGrid { levels: 3, features: 2, log2_table: 6, min_resolution: 2, max_resolution: 12 }
}

/// Points for the gradient check: in the cube, and on its faces.
fn check_points() -> Array2<f32> {
    let mut p: Array2<f32> =
        crate::check::uniform(&[12, 3], 0.0, 1.0, 77).mapv(|v| v as f32).into_dimensionality().expect("2-D");
    p.row_mut(0).fill(1.0);
    p.row_mut(1).fill(0.0);
    p
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    let grid = gradcheck_grid();
    let points = check_points();
    vec![Case::new("hash_grid L=3 T=64 (dense + hashed levels)", vec![u(&grid.table_shape(), 79)], move |t, v| {
        t.hash_grid(v[0], &points, &grid)
    })]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, uniform, GradcheckOptions};

    #[test]
    fn resolutions_grow_geometrically_from_min_to_max() {
        let g = HashGrid { levels: 16, features: 2, log2_table: 19, min_resolution: 16, max_resolution: 2048 };
        assert_eq!(g.resolution(0), 16);
        assert_eq!(g.resolution(15), 2048);
        assert_eq!(g.resolution(1), 22); // 16·1.3819… (Instant-NGP's b for this range)
        assert!((0..15).all(|l| g.resolution(l) < g.resolution(l + 1)));
        assert!(g.is_dense(0) && !g.is_dense(15));
    }

    #[test]
    fn the_spatial_hash_is_eq_4() {
        // (1, 1, 1): 1 ⊕ 2654435761 ⊕ 805459861 = 2922720805 (u32), mod 2¹⁰.
        let c = corners([0.0; 3], 4, false, 1024);
        let h = 1u32 ^ 2_654_435_761 ^ 805_459_861;
        assert_eq!(h, 2_922_720_805);
        assert_eq!(h % 1024, 549);
        assert_eq!(c.rows[7], h as usize % 1024);
        assert_eq!(c.rows[0], 0);
    }

    /// Trilinear interpolation reproduces an affine function of the vertex
    /// coordinates exactly: with Θ[v] = v·(1, 2, −3), y(x) = N x·(1, 2, −3).
    #[test]
    fn a_dense_level_interpolates_affine_functions_exactly() {
        let g = HashGrid { levels: 1, features: 1, log2_table: 9, min_resolution: 7, max_resolution: 7 };
        assert!(g.is_dense(0));
        let side = 8;
        let table = ndarray::Array3::from_shape_fn(g.table_shape(), |(_, r, _)| {
            let (x, y, z) = (r % side, (r / side) % side, r / (side * side));
            x as f64 + 2.0 * y as f64 - 3.0 * z as f64
        });
        let pts = uniform(&[50, 3], 0.0, 1.0, 3).mapv(|v| v as f32).into_dimensionality().unwrap();
        let y = encode(&g, table.view(), &pts);
        for (p, y) in pts.rows().into_iter().zip(y.column(0)) {
            let want = 7.0 * (p[0] as f64 + 2.0 * p[1] as f64 - 3.0 * p[2] as f64);
            assert!((y - want).abs() < 1e-9, "{y} vs {want}");
        }
    }

    #[test]
    fn gradcheck_hash_grid() {
        let g = gradcheck_grid();
        assert!(g.is_dense(0) && !g.is_dense(1) && !g.is_dense(2));
        let table = uniform(&g.table_shape(), -1.0, 1.0, 5);
        let pts = check_points();
        let r = gradcheck(|t, v| t.hash_grid(v[0], &pts, &g), &[table], &GradcheckOptions::default());
        assert!(r.passed(), "{r}");
    }

    /// The scatter-add sums in a fixed order: one thread and two give the
    /// same bits, many points landing on few rows included.
    #[test]
    fn the_backward_is_bit_identical_at_any_thread_count() {
        let g = HashGrid { levels: 4, features: 2, log2_table: 8, min_resolution: 4, max_resolution: 64 };
        let table = uniform(&g.table_shape(), -1.0, 1.0, 9).mapv(|v| v as f32);
        let pts = uniform(&[4000, 3], 0.0, 1.0, 10).mapv(|v| v as f32).into_dimensionality().unwrap();
        let grad = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut t = Tape::<f32>::new();
                let v = t.leaf(table.clone());
                let y = t.hash_grid(v, &pts, &g);
                let r = t.constant(uniform(&[4000, 8], -1.0, 1.0, 11).mapv(|v| v as f32));
                let s = t.mul(y, r);
                let s = t.sum(s);
                t.backward(s).get(v).unwrap().clone()
            })
        };
        let (one, two) = (grad(1), grad(2));
        assert!(one.iter().zip(two.iter()).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(one.iter().any(|v| *v != 0.0));
    }

    /// The composed oracle: the same encoding from tape ops (a gather of
    /// each corner's rows, scaled by its weights, summed over corners, then
    /// the levels concatenated). Values and gradients agree with the op.
    #[test]
    fn the_op_matches_its_composed_oracle() {
        let g = gradcheck_grid();
        let table = uniform(&g.table_shape(), -1.0, 1.0, 21);
        let pts = check_points();
        let r = uniform(&[pts.nrows(), g.output_dim()], -1.0, 1.0, 22);
        let run = |composed: bool| {
            let mut t = Tape::<f64>::new();
            let v = t.leaf(table.clone());
            let y = if composed {
                let rows = g.table_rows();
                let flat = t.reshape(v, &[g.levels * rows, g.features]);
                let per_level: Vec<Var> = (0..g.levels)
                    .map(|l| {
                        let cs = level_corners(&g, l, &pts);
                        let terms: Vec<Var> = (0..8)
                            .map(|k| {
                                let idx: Vec<usize> = cs.iter().map(|c| l * rows + c.rows[k]).collect();
                                let w = ndarray::Array2::from_shape_fn((cs.len(), 1), |(i, _)| cs[i].weights[k]);
                                let gathered = t.index_select(flat, 0, &idx);
                                let w = t.constant(w.into_dyn());
                                t.mul(gathered, w)
                            })
                            .collect();
                        terms[1..].iter().fold(terms[0], |acc, &x| t.add(acc, x))
                    })
                    .collect();
                t.concat(&per_level, 1)
            } else {
                t.hash_grid(v, &pts, &g)
            };
            let value = t.value(y).clone();
            let rc = t.constant(r.clone());
            let s = t.mul(y, rc);
            let s = t.sum(s);
            (value, t.backward(s).get(v).unwrap().clone())
        };
        let ((y_op, g_op), (y_or, g_or)) = (run(false), run(true));
        assert!(crate::check::max_abs_diff(&y_op, &y_or) < 1e-12);
        assert!(crate::check::max_abs_diff(&g_op, &g_or) < 1e-12);
    }
}

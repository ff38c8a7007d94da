//! Matrix products through matrixmultiply (and `gemm_thin` for thin f32
//! products); the fused dense layer built on them is `linear`.
//!
//! Transposes are never copied: gemm takes row and column strides, so `Bᵀ`
//! is `B` with its two strides swapped.

use crate::check::suite::{u, Case};
use crate::{Float, Tape, Var};
use ndarray::{s, Array2, ArrayD, ArrayView2, ArrayViewMut2, Axis, Ix2, Zip};
use rayon::prelude::*;

/// Products below this many multiply-adds run on one thread.
const PAR_WORK: usize = 1 << 22;
/// Long inner dimensions are cut into chunks of this length whose partial
/// products are summed in a fixed order, so results do not depend on the
/// number of threads.
pub(crate) const K_CHUNK: usize = 16384;
/// matrixmultiply's k block, which our packed path keeps: each element of
/// C is summed over each block of this many rows from zero, and the blocks
/// are added onto C in order (the thin path's blocks of 64 divide it).
/// `linear_live` and `linear_cat` keep their gathered and split products
/// on these edges, which is why they give the same bits.
pub(crate) const GEMM_KC: usize = 256;

/// Whether [`gemm`] sums an `(m, k)·(k, n)` product in chunks of
/// [`K_CHUNK`] along k (∂W over long batches): partial products of each
/// chunk, then the chunks in order.
pub(crate) fn k_chunked(m: usize, n: usize, k: usize) -> bool {
    m * n * k >= PAR_WORK && k > 2 * K_CHUNK && k > 4 * m.max(n)
}

/// `C ← α·A·B + β·C` for 2-D views of any strides (no copies), parallel
/// over rayon for large products: by rows (or columns) of C, or, when the
/// inner dimension dominates (∂W = xᵀ∂z), by fixed chunks of k.
#[track_caller]
pub fn gemm<F: Float>(alpha: F, a: ArrayView2<F>, b: ArrayView2<F>, beta: F, c: &mut ArrayViewMut2<F>) {
    gemm_as_rows_of(a.nrows(), alpha, a, b, beta, c)
}

/// [`gemm`] of rows of a taller product, `rows` rows in all (`linear_cat`'s
/// ∂W, a part at a time): split as [`gemm`] splits the taller one, so that
/// every piece takes the gemm path, and so gets the bits, it would there
/// (a path may sum a long k differently: the thin one by spans).
#[track_caller]
pub(crate) fn gemm_as_rows_of<F: Float>(
    rows: usize,
    alpha: F,
    a: ArrayView2<F>,
    b: ArrayView2<F>,
    beta: F,
    c: &mut ArrayViewMut2<F>,
) {
    let (m, k) = a.dim();
    let (k2, n) = b.dim();
    assert!(
        k == k2 && c.dim() == (m, n) && m <= rows,
        "gemm: shapes {:?} · {:?} → {:?} do not agree",
        a.shape(),
        b.shape(),
        c.shape()
    );
    if rows * n * k < PAR_WORK {
        return gemm_serial(alpha, a, b, beta, c);
    }
    if k_chunked(rows, n, k) {
        let partials: Vec<Array2<F>> = (0..k.div_ceil(K_CHUNK))
            .into_par_iter()
            .map(|i| {
                let ks = i * K_CHUNK..((i + 1) * K_CHUNK).min(k);
                let mut p = Array2::zeros((m, n));
                gemm_serial(F::one(), a.slice(s![.., ks.clone()]), b.slice(s![ks, ..]), F::zero(), &mut p.view_mut());
                p
            })
            .collect();
        let mut sum = partials[0].clone();
        for p in &partials[1..] {
            sum += p;
        }
        Zip::from(c).and(&sum).for_each(|c, &s| *c = if beta == F::zero() { alpha * s } else { beta * *c + alpha * s });
        return;
    }
    let parts = rayon::current_num_threads().max(1) * 2;
    if rows >= n {
        let rows = rows.div_ceil(parts).max(8);
        c.axis_chunks_iter_mut(Axis(0), rows)
            .into_par_iter()
            .zip(a.axis_chunks_iter(Axis(0), rows).into_par_iter())
            .for_each(|(mut c, a)| gemm_serial(alpha, a, b, beta, &mut c));
    } else {
        let cols = n.div_ceil(parts).max(8);
        c.axis_chunks_iter_mut(Axis(1), cols)
            .into_par_iter()
            .zip(b.axis_chunks_iter(Axis(1), cols).into_par_iter())
            .for_each(|(mut c, b)| gemm_serial(alpha, a, b, beta, &mut c));
    }
}

/// One matrixmultiply call on the current thread.
pub(crate) fn gemm_serial<F: Float>(alpha: F, a: ArrayView2<F>, b: ArrayView2<F>, beta: F, c: &mut ArrayViewMut2<F>) {
    let (m, k) = a.dim();
    let n = b.ncols();
    let (rsa, csa) = (a.strides()[0], a.strides()[1]);
    let (rsb, csb) = (b.strides()[0], b.strides()[1]);
    let (rsc, csc) = (c.strides()[0], c.strides()[1]);
    // SAFETY: the views guarantee valid memory for their shapes and strides;
    // `c` is a unique mutable view so it cannot alias `a` or `b`.
    unsafe { F::gemm(m, k, n, alpha, a.as_ptr(), rsa, csa, b.as_ptr(), rsb, csb, beta, c.as_mut_ptr(), rsc, csc) }
}

/// `A·B` into a new array (never zero-filled: gemm with β = 0 writes every
/// element without reading C).
pub fn matmul2<F: Float>(a: ArrayView2<F>, b: ArrayView2<F>) -> Array2<F> {
    let mut c = Array2::<F>::uninit((a.nrows(), b.ncols()));
    // SAFETY: MaybeUninit<F> has F's layout; with β = 0 matrixmultiply
    // overwrites C without reading it, so every element is initialised.
    unsafe {
        let mut view = ArrayViewMut2::from_shape_ptr(c.raw_dim(), c.as_mut_ptr() as *mut F);
        gemm(F::one(), a, b, F::zero(), &mut view);
        c.assume_init()
    }
}

#[track_caller]
pub(crate) fn as2<'a, F>(op: &str, x: &'a ArrayD<F>) -> ArrayView2<'a, F> {
    x.view()
        .into_dimensionality::<Ix2>()
        .unwrap_or_else(|_| panic!("{op}: expected a 2-D array, got shape {:?}", x.shape()))
}

impl<F: Float> Tape<F> {
    /// `C = A·B` for 2-D arrays. ∂A = ∂C·Bᵀ, ∂B = Aᵀ·∂C (transposes by
    /// strides).
    #[track_caller]
    pub fn matmul(&mut self, a: Var, b: Var) -> Var {
        let (av, bv) = (as2("matmul", self.value(a)), as2("matmul", self.value(b)));
        assert!(av.ncols() == bv.nrows(), "matmul: inner dimensions differ: {:?} · {:?}", av.shape(), bv.shape());
        let c = matmul2(av, bv).into_dyn();
        let v = self.push("matmul", c, &[a, b], |c| {
            let (a, b, g) = (as2("matmul", c.inputs[0]), as2("matmul", c.inputs[1]), as2("matmul", &c.grad));
            vec![
                c.needs_grad[0].then(|| matmul2(g, b.t()).into_dyn()),
                c.needs_grad[1].then(|| matmul2(a.t(), g).into_dyn()),
            ]
        });
        self.with_graph_rule(v, |t, c| {
            let (a, b) = (c.inputs[0], c.inputs[1]);
            let ga = c.needs_grad[0].then(|| {
                let bt = t.transpose(b, 0, 1);
                t.matmul(c.grad, bt)
            });
            let gb = c.needs_grad[1].then(|| {
                let at = t.transpose(a, 0, 1);
                t.matmul(at, c.grad)
            });
            vec![ga, gb]
        })
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![Case::new("matmul", vec![u(&[5, 4], 30), u(&[4, 3], 31)], |t, v| t.matmul(v[0], v[1]))];
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, uniform, GradcheckOptions};

    #[test]
    fn gradcheck_matmul() {
        let a = uniform(&[4, 3], -1.0, 1.0, 1);
        let b = uniform(&[3, 5], -1.0, 1.0, 2);
        let r = gradcheck(|t, v| t.matmul(v[0], v[1]), &[a, b], &GradcheckOptions::default());
        assert!(r.passed(), "{r}");
    }

    #[test]
    fn gemm_handles_transposed_views_without_copies() {
        let a = uniform(&[5, 3], -1.0, 1.0, 3).into_dimensionality::<Ix2>().unwrap();
        let b = uniform(&[5, 4], -1.0, 1.0, 4).into_dimensionality::<Ix2>().unwrap();
        let fast = matmul2(a.t(), b.view());
        let slow = a.t().to_owned().dot(&b);
        for (x, y) in fast.iter().zip(slow.iter()) {
            approx::assert_abs_diff_eq!(x, y, epsilon = 1e-14);
        }
    }

    #[test]
    #[should_panic(expected = "matmul: inner dimensions differ: [2, 3] · [4, 5]")]
    fn matmul_shape_error_names_both_shapes() {
        let mut t = Tape::<f32>::new();
        let a = t.leaf(ndarray::ArrayD::zeros(vec![2, 3]));
        let b = t.leaf(ndarray::ArrayD::zeros(vec![4, 5]));
        t.matmul(a, b);
    }
}

//! The fused dense layer `y = act(x·W + b)`: one node instead of three
//! (matmul, add, activation), computed a block of rows at a time, so that
//! a block's product, bias and activation (forward), and its activation
//! mask, bias sums and ∂x (backward), all touch it while it is in cache.
//!
//! A block's rows go through the same sums as the whole array would (every
//! gemm path sums in an order fixed by k alone, whatever the split into
//! rows), so the values and gradients are bit for bit those of one product
//! over the whole array followed by elementwise passes: the unfused form,
//! kept in the tests as the oracle beside the composed
//! `act(add(matmul(x, W), b))`.

use super::matmul::{as2, gemm, gemm_serial, matmul2};
use super::PAR_MIN;
use crate::check::suite::{u, Case};
use crate::check::uniform_away_from;
use crate::{Float, Tape, Var};
use ndarray::{Array1, Array2, ArrayView2, ArrayViewMut2, Axis, Ix1, Ix2};
use rayon::prelude::*;

/// Rows a forward task takes through product, bias and activation (64 KB
/// of output at 64 columns of f32: inside L2).
pub(super) const FORWARD_ROWS: usize = 256;
/// Rows a backward task takes through mask, bias sums and ∂x. The bias
/// gradient sums each block's rows in order, then the blocks in order, so
/// this size fixes its rounding (it is the size the unfused sums used).
pub(super) const BACKWARD_ROWS: usize = 2048;

/// One backward block: its ∂y rows (∂z after the mask), its y rows, and its ∂x rows if wanted.
pub(super) type BackwardBlock<'a, F> = ((ArrayViewMut2<'a, F>, ArrayView2<'a, F>), Option<ArrayViewMut2<'a, F>>);

/// The activation fused into [`Tape::linear`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Activation {
    /// y = z.
    Identity,
    /// y = max(z, 0).
    Relu,
    /// y = z for z > 0, else αz.
    LeakyRelu(f64),
    /// y = σ(z).
    Sigmoid,
}

impl Activation {
    fn apply<F: Float>(self, z: F) -> F {
        match self {
            Activation::Identity => z,
            Activation::Relu => super::activation::relu_nan_preserving(z),
            Activation::LeakyRelu(a) => {
                if z > F::zero() {
                    z
                } else {
                    F::c(a) * z
                }
            }
            Activation::Sigmoid => super::activation::stable_sigmoid(z),
        }
    }

    /// dy/dz from the output y alone (all four are monotone, so y decides).
    fn derivative_from_output<F: Float>(self, y: F) -> F {
        match self {
            Activation::Identity => F::one(),
            Activation::Relu => {
                if y > F::zero() {
                    F::one()
                } else {
                    F::zero()
                }
            }
            Activation::LeakyRelu(a) => {
                if y > F::zero() {
                    F::one()
                } else {
                    F::c(a)
                }
            }
            Activation::Sigmoid => y * (F::one() - y),
        }
    }
}

/// `y ← act(y + b)` over a block of rows of a fresh (contiguous) array.
pub(super) fn epilogue<F: Float>(mut y: ArrayViewMut2<F>, bias: &[F], act: Activation) {
    let rows = y.as_slice_mut().expect("a block of rows of a fresh array is contiguous");
    for row in rows.chunks_exact_mut(bias.len()) {
        row.iter_mut().zip(bias).for_each(|(z, &b)| *z = act.apply(*z + b));
    }
}

/// `∂z = ∂y ⊙ act′(y)` in place over a block of rows (both contiguous).
pub(super) fn mask<F: Float>(g: &mut ArrayViewMut2<F>, y: ArrayView2<F>, act: Activation) {
    mask_slice(g.as_slice_mut().expect("standard layout"), y.as_slice().expect("standard layout"), act);
}

/// [`mask`] over matching slices of ∂y and y (a block, or one row).
pub(super) fn mask_slice<F: Float>(g: &mut [F], y: &[F], act: Activation) {
    if act != Activation::Identity {
        g.iter_mut().zip(y).for_each(|(g, &y)| *g *= act.derivative_from_output(y));
    }
}

/// `Σ_rows g` for one block: each column summed row after row from zero,
/// the order of `sum_axis(Axis(0))` on a row-major block (its path that
/// adds one row array at a time), in one loop instead of an array call a
/// row (those calls took 3.5 % of the `fast` fit step's samples). The
/// same bits (tested). One column keeps `sum_axis`, whose order differs there.
pub(super) fn column_sums<F: Float>(g: ArrayView2<F>) -> Array1<F> {
    match g.as_slice() {
        Some(rows) if g.ncols() > 1 => {
            let mut acc = vec![F::zero(); g.ncols()];
            for row in rows.chunks_exact(g.ncols()) {
                acc.iter_mut().zip(row).for_each(|(a, &x)| *a += x);
            }
            Array1::from(acc)
        }
        _ => g.sum_axis(Axis(0)),
    }
}

/// The thin kernel's form of `act` for its finished stores (f32, on
/// AVX-512 or AVX2 + FMA; the sigmoid stays a pass of its own).
#[cfg(target_arch = "x86_64")]
fn finish_act(act: Activation) -> Option<crate::gemm_thin::Act> {
    use crate::gemm_thin::Act;
    match act {
        Activation::Identity => Some(Act::Identity),
        Activation::Relu => Some(Act::Relu),
        // `F::c(α)` for f32: the same rounding as `as f32`.
        Activation::LeakyRelu(a) => Some(Act::Leaky(a as f32)),
        Activation::Sigmoid => None,
    }
}

/// The thin kernel's finished product for this f32 block, or the packed
/// path's, if one takes it.
#[cfg(target_arch = "x86_64")]
fn finished<F: Float>(
    a: ArrayView2<F>,
    b: ArrayView2<F>,
    c: &mut ArrayViewMut2<F>,
    add: bool,
    act: Activation,
    post: impl FnOnce(crate::gemm_thin::Act) -> crate::gemm_thin::Finish,
) -> bool {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    let (Some(act), true) = (finish_act(act), F::NAME == "f32") else { return false };
    let (sa, sb, sc) =
        ([a.strides()[0], a.strides()[1]], [b.strides()[0], b.strides()[1]], [c.strides()[0], c.strides()[1]]);
    let thin = crate::gemm_thin::finish_eligible(m, n, k, sa[0], sb[1], sc[1]);
    // The products the thin path leaves out (wider than 128 columns) go packed.
    let packed = !crate::gemm_thin::eligible(m, n, k, 1.0, sa[0], sb[1], sc[1])
        && crate::gemm_thin::packed_finish_eligible(m, n, k, sc[1]);
    if !thin && !packed {
        return false;
    }
    // SAFETY: F is f32 (checked by name); the views give valid shapes and
    // strides, C is a unique view, and `post`'s pointers are the caller's.
    unsafe {
        let (pa, pb, pc) = (a.as_ptr() as *const f32, b.as_ptr() as *const f32, c.as_mut_ptr() as *mut f32);
        if thin {
            crate::gemm_thin::sgemm_thin_finished(m, k, n, pa, sa[0], sa[1], pb, sb[0], add, pc, sc[0], post(act));
        } else {
            let (a, b, c) = ((pa, sa[0], sa[1]), (pb, sb[0], sb[1]), (pc, sc[0]));
            crate::gemm_thin::sgemm_packed_finished(m, k, n, a, b, add, c, post(act));
        }
    }
    true
}

/// `y ← act(x·W + b)` over one block of rows: one product whose tiles add
/// the bias and apply the activation as they store (f32 with AVX-512 or
/// AVX2 + FMA, the ReLU family), else the product, then [`epilogue`]. The same bits.
pub(super) fn dense_block<F: Float>(
    x: ArrayView2<F>,
    w: ArrayView2<F>,
    bias: &[F],
    act: Activation,
    y: &mut ArrayViewMut2<F>,
) {
    dense_block_parts(&[(x, w)], bias, act, y)
}

/// [`dense_block`] of `[x₁ | x₂ | …]·W` for parts `(xᵢ, Wᵢ)`, Wᵢ W's rows
/// for xᵢ's columns: `x₁·W₁`, then each next product added onto it, the
/// last one finishing the sums as it stores (`ops/linear_cat.rs` says when
/// that is the concatenation's bits).
pub(super) fn dense_block_parts<F: Float>(
    parts: &[(ArrayView2<F>, ArrayView2<F>)],
    bias: &[F],
    act: Activation,
    y: &mut ArrayViewMut2<F>,
) {
    let (&(x, w), leading) = parts.split_last().expect("a layer has an input");
    for (i, &(xi, wi)) in leading.iter().enumerate() {
        gemm_serial(F::one(), xi, wi, if i == 0 { F::zero() } else { F::one() }, y);
    }
    let add = !leading.is_empty();
    #[cfg(target_arch = "x86_64")]
    if y.is_standard_layout()
        && finished(x, w, y, add, act, |act| crate::gemm_thin::Finish::BiasAct {
            bias: bias.as_ptr() as *const f32,
            act,
        })
    {
        return;
    }
    gemm_serial(F::one(), x, w, if add { F::one() } else { F::zero() }, y);
    epilogue(y.view_mut(), bias, act);
}

/// `∂y_below ← (∂z·Wᵀ) ⊙ act′(y_below)`, or with `add`,
/// `(∂y_below + ∂z·Wᵀ) ⊙ act′(y_below)`: the gradient that reaches the
/// layer below, already masked by that layer's activation. One product
/// whose tiles mask as they store (as [`dense_block`]), else the product,
/// then [`mask`]. The same bits.
pub(super) fn masked_input_grad<F: Float>(
    dz: ArrayView2<F>,
    wt: ArrayView2<F>,
    below: &mut ArrayViewMut2<F>,
    add: bool,
    y_below: ArrayView2<F>,
    act: Activation,
) {
    #[cfg(target_arch = "x86_64")]
    if below.is_standard_layout() && y_below.is_standard_layout() && y_below.dim() == below.dim() {
        let (y, rsy) = (y_below.as_ptr() as *const f32, y_below.strides()[0]);
        if finished(dz, wt, below, add, act, |act| crate::gemm_thin::Finish::Mask { y, rsy, act }) {
            return;
        }
    }
    gemm_serial(F::one(), dz, wt, if add { F::one() } else { F::zero() }, below);
    mask(below, y_below, act);
}

/// Whether a wide layer's forward `x·W` (`(m, k)·(k, n)`, x's rows `rsx`
/// apart) is a packed product whose tiles can add the bias and apply the
/// activation (f32, a CPU with the packed path, the finish not left out);
/// the activation is checked by [`dense_block`].
fn packed_finishes<F: Float>([m, k, n]: [usize; 3], rsx: isize) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        F::NAME == "f32"
            && m > 0
            && !crate::gemm_thin::eligible(m, n, k, 1.0, rsx, 1, 1)
            && crate::gemm_thin::packed_finish_eligible(m, n, k, 1)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = ([m, k, n], rsx);
        false
    }
}

/// The parts' rows `r0..r1`, each beside its rows of W.
fn rows_of<'a, F>(
    parts: &[(ArrayView2<'a, F>, ArrayView2<'a, F>)],
    r0: usize,
    r1: usize,
) -> Vec<(ArrayView2<'a, F>, ArrayView2<'a, F>)> {
    parts.iter().map(|&(x, w)| (x.slice_move(ndarray::s![r0..r1, ..]), w)).collect()
}

/// `act([x₁ | x₂ | …]·W + b)` for parts `(xᵢ, Wᵢ)` (one part: `act(x·W + b)`).
/// Thin layers (≤ 128 columns) go a block of rows at a time, blocks in
/// parallel when large. Wider ones keep one product for the whole array
/// (matrixmultiply packs W afresh for every call), or one for each
/// thread's share of the rows, and then one pass for bias and activation,
/// unless the packed path's tiles finish them as they store.
pub(super) fn linear_forward<F: Float>(
    parts: &[(ArrayView2<F>, ArrayView2<F>)],
    bias: &[F],
    act: Activation,
) -> Array2<F> {
    let (x0, w0) = parts[0];
    let (n, out) = (x0.nrows(), w0.ncols());
    let k: usize = parts.iter().map(|(x, _)| x.ncols()).sum();
    let epilogue = |y: ArrayViewMut2<F>| epilogue(y, bias, act);
    let parallel = n * out >= PAR_MIN;
    let mut y = Array2::<F>::uninit((n, out));
    // Row blocks of `rows`, each through `dense_block_parts`.
    let in_blocks = |view: &mut ArrayViewMut2<F>, rows: usize, parallel: bool| {
        let task = |(i, mut yb): (usize, ArrayViewMut2<F>)| {
            let r0 = i * rows;
            dense_block_parts(&rows_of(parts, r0, r0 + yb.nrows()), bias, act, &mut yb)
        };
        let blocks = view.axis_chunks_iter_mut(Axis(0), rows);
        if parallel {
            blocks.into_par_iter().enumerate().for_each(task);
        } else {
            blocks.enumerate().for_each(task);
        }
    };
    // SAFETY: MaybeUninit<F> has F's layout, and every gemm below runs with
    // β = 0 first, which writes each element of its C without reading it.
    unsafe {
        let mut view = ArrayViewMut2::from_shape_ptr(y.raw_dim(), y.as_mut_ptr() as *mut F);
        if out > crate::gemm_thin::MAX_N && packed_finishes::<F>([n, k, out], x0.strides()[0]) {
            // One packed product a thread's share of the rows (as `gemm`
            // splits them), its tiles finishing as they store.
            let rows = if parallel { n.div_ceil(2 * rayon::current_num_threads()).max(8) } else { n.max(1) };
            in_blocks(&mut view, rows, parallel);
        } else if out > crate::gemm_thin::MAX_N {
            for (i, &(x, w)) in parts.iter().enumerate() {
                gemm(F::one(), x, w, if i == 0 { F::zero() } else { F::one() }, &mut view);
            }
            let blocks = view.axis_chunks_iter_mut(Axis(0), FORWARD_ROWS);
            if parallel {
                blocks.into_par_iter().for_each(epilogue);
            } else {
                blocks.for_each(epilogue);
            }
        } else {
            in_blocks(&mut view, FORWARD_ROWS, parallel);
        }
        y.assume_init()
    }
}

/// Backward's row pass: `∂z = ∂y ⊙ act′(y)` in place in `dz`, `∂b = Σₙ ∂z`
/// (each block of [`BACKWARD_ROWS`] summed in order, then the blocks), and,
/// if `want_dx`, `∂x = ∂z·Wᵀ`: a block at a time while its ∂z is in cache
/// when ∂x is thin (≤ 128 columns), else as one product afterwards.
pub(super) fn mask_sums_and_input_grad<F: Float>(
    dz: &mut Array2<F>,
    y: ArrayView2<F>,
    w: ArrayView2<F>,
    act: Activation,
    want_dx: bool,
) -> (Option<Array2<F>>, Array1<F>) {
    let (n, out) = dz.dim();
    let dx_in_blocks = want_dx && w.nrows() <= crate::gemm_thin::MAX_N;
    let mut dx = dx_in_blocks.then(|| Array2::<F>::uninit((n, w.nrows())));
    // SAFETY: as in `linear_forward`: β = 0 writes every element of ∂x.
    let mut dx_view =
        dx.as_mut().map(|d| unsafe { ArrayViewMut2::from_shape_ptr(d.raw_dim(), d.as_mut_ptr() as *mut F) });
    let dx_blocks: Vec<Option<ArrayViewMut2<F>>> = match dx_view.as_mut() {
        Some(v) => v.axis_chunks_iter_mut(Axis(0), BACKWARD_ROWS).map(Some).collect(),
        None => (0..n.div_ceil(BACKWARD_ROWS)).map(|_| None).collect(),
    };
    // Wᵀ with contiguous rows, once: a strided B would be packed in every block's call.
    let wt = dx_in_blocks.then(|| w.t().as_standard_layout().into_owned());
    let blocks: Vec<_> = dz
        .axis_chunks_iter_mut(Axis(0), BACKWARD_ROWS)
        .zip(y.axis_chunks_iter(Axis(0), BACKWARD_ROWS))
        .zip(dx_blocks)
        .collect();
    let task = |((mut g, yb), dxb): BackwardBlock<'_, F>| {
        mask(&mut g, yb, act);
        if let (Some(mut d), Some(wt)) = (dxb, &wt) {
            gemm_serial(F::one(), g.view(), wt.view(), F::zero(), &mut d);
        }
        column_sums(g.view())
    };
    let partials: Vec<Array1<F>> = if n * out >= PAR_MIN {
        blocks.into_par_iter().map(task).collect()
    } else {
        blocks.into_iter().map(task).collect()
    };
    let mut db = Array1::zeros(out);
    for p in &partials {
        db += p;
    }
    // SAFETY: every block of ∂x was written above.
    let dx = match dx {
        Some(d) => Some(unsafe { d.assume_init() }),
        None => want_dx.then(|| matmul2(dz.view(), w.t())),
    };
    (dx, db)
}

impl<F: Float> Tape<F> {
    /// Fused dense layer `y = act(x·W + b)`, x `(n, in)`, W `(in, out)`,
    /// b `(out)`. Backward needs only y:
    /// `∂z = ∂y ⊙ act′(y)`, `∂W = xᵀ∂z`, `∂b = Σₙ ∂z`, `∂x = ∂z·Wᵀ`.
    #[track_caller]
    pub fn linear(&mut self, x: Var, w: Var, b: Var, act: Activation) -> Var {
        let (xv, wv) = (as2("linear", self.value(x)), as2("linear", self.value(w)));
        let bv = self.value(b);
        assert!(
            xv.ncols() == wv.nrows() && bv.shape() == [wv.ncols()],
            "linear: shapes x {:?}, W {:?}, b {:?} do not agree",
            xv.shape(),
            wv.shape(),
            bv.shape()
        );
        let bias = bv.view().into_dimensionality::<Ix1>().expect("1-D");
        let y = linear_forward(&[(xv, wv)], bias.as_slice().expect("contiguous bias"), act);
        let v = self.push("linear", y.into_dyn(), &[x, w, b], move |c| {
            let (xv, wv, y) = (as2("linear", c.inputs[0]), as2("linear", c.inputs[1]), as2("linear", c.output));
            let mut dz = c.grad.into_dimensionality::<Ix2>().expect("2-D");
            if !dz.is_standard_layout() {
                dz = dz.as_standard_layout().into_owned();
            }
            let (dx, dw, db) = if super::linear_live::applies::<F>(dz.nrows(), wv.nrows(), wv.ncols()) {
                let wx = c.needs_grad[0].then_some(wv);
                let (dx, dw, db) = super::linear_live::backward(
                    &mut dz,
                    y,
                    &[xv],
                    wx,
                    act,
                    c.needs_grad[1],
                    super::linear_live::one_row_pass(),
                );
                (dx, dw.map(|mut d| d.remove(0)), db)
            } else {
                let (dx, db) = mask_sums_and_input_grad(&mut dz, y, wv, act, c.needs_grad[0]);
                (dx, c.needs_grad[1].then(|| matmul2(xv.t(), dz.view())), db)
            };
            vec![dx.map(|d| d.into_dyn()), dw.map(|d| d.into_dyn()), c.needs_grad[2].then(|| db.into_dyn())]
        });
        self.with_graph_rule(v, move |t, c| t.linear_graph_rule(c, act))
    }

    /// Linear's backward in tape ops: `∂z = ḡ ⊙ act′(y)` (a constant mask
    /// for the piecewise-linear activations, `y(1 − y)` from the output node
    /// for the sigmoid), then `∂x = ∂z·Wᵀ`, `∂W = xᵀ·∂z`, `∂b = Σₙ ∂z`.
    fn linear_graph_rule(&mut self, c: &crate::GraphCtx<'_>, act: Activation) -> Vec<Option<Var>> {
        let (x, w) = (c.inputs[0], c.inputs[1]);
        let dz = match act {
            Activation::Identity => c.grad,
            Activation::Sigmoid => {
                let one_minus = self.rsub_scalar(F::one(), c.output);
                let d = self.mul(c.output, one_minus);
                self.mul(c.grad, d)
            }
            Activation::Relu | Activation::LeakyRelu(_) => {
                let mask = self.value(c.output).mapv(|y| act.derivative_from_output(y));
                let mask = self.constant(mask);
                self.mul(c.grad, mask)
            }
        };
        let dx = c.needs_grad[0].then(|| {
            let wt = self.transpose(w, 0, 1);
            self.matmul(dz, wt)
        });
        let dw = c.needs_grad[1].then(|| {
            let xt = self.transpose(x, 0, 1);
            self.matmul(xt, dz)
        });
        let db = c.needs_grad[2].then(|| self.sum_axes(dz, &[0], false));
        vec![dx, dw, db]
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    let mut c = Vec::new();
    for (name, act) in [
        ("linear (identity)", Activation::Identity),
        ("linear (relu)", Activation::Relu),
        ("linear (leaky 0.2)", Activation::LeakyRelu(0.2)),
        ("linear (sigmoid)", Activation::Sigmoid),
    ] {
        c.push(Case::new(
            name,
            vec![u(&[6, 4], 64), u(&[4, 3], 65), uniform_away_from(&[3], -0.5, 0.5, &[0.0], 0.05, 66)],
            move |t, v| t.linear(v[0], v[1], v[2], act),
        ));
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, max_abs_diff, uniform, GradcheckOptions};

    /// `column_sums` is `sum_axis(Axis(0))` bit for bit, on blocks with
    /// signed zeros, large and small terms, and one, two or 64 columns.
    #[test]
    fn column_sums_are_sum_axis_bit_for_bit() {
        for (rows, cols, seed) in [(2048, 64, 1), (37, 3, 2), (1, 64, 3), (500, 1, 4), (64, 2, 5)] {
            let mut g = uniform(&[rows, cols], -1.0, 1.0, seed).mapv(|v| (v * 1e4f64.powf(v)) as f32);
            g.iter_mut().step_by(7).for_each(|v| *v = -0.0);
            let g = g.into_dimensionality::<Ix2>().unwrap();
            let (ours, theirs) = (column_sums(g.view()), g.sum_axis(Axis(0)));
            assert!(ours.iter().zip(&theirs).all(|(a, b)| a.to_bits() == b.to_bits()), "{rows} × {cols}");
        }
    }

    #[test]
    fn gradcheck_fused_linear_every_activation() {
        for act in [Activation::Identity, Activation::Relu, Activation::LeakyRelu(0.2), Activation::Sigmoid] {
            let x = uniform(&[6, 4], -1.0, 1.0, 5);
            let w = uniform(&[4, 3], -1.0, 1.0, 6);
            let b = uniform_away_from(&[3], -0.5, 0.5, &[0.0], 1e-2, 7);
            let r = gradcheck(|t, v| t.linear(v[0], v[1], v[2], act), &[x, w, b], &GradcheckOptions::default());
            assert!(r.passed(), "{act:?}: {r}");
        }
    }

    /// The fused node against its slow composed oracle: same values, same
    /// gradients.
    #[test]
    fn fused_linear_matches_composed_oracle() {
        let x = uniform(&[7, 5], -1.0, 1.0, 8);
        let w = uniform(&[5, 4], -1.0, 1.0, 9);
        let b = uniform(&[4], -1.0, 1.0, 10);
        let cot = uniform(&[7, 4], -1.0, 1.0, 11);
        let run = |fused: bool| {
            let mut t = Tape::<f64>::new();
            let (xv, wv, bv) = (t.leaf(x.clone()), t.leaf(w.clone()), t.leaf(b.clone()));
            let y = if fused {
                t.linear(xv, wv, bv, Activation::LeakyRelu(0.2))
            } else {
                let z = t.matmul(xv, wv);
                let z = t.add(z, bv);
                t.leaky_relu(z, 0.2)
            };
            let yv = t.value(y).clone();
            let g = t.backward_with(y, cot.clone());
            (yv, [xv, wv, bv].map(|v| g.get(v).unwrap().clone()))
        };
        let (y1, g1) = run(true);
        let (y2, g2) = run(false);
        assert!(max_abs_diff(&y1, &y2) < 1e-14);
        for (a, b) in g1.iter().zip(g2.iter()) {
            assert!(max_abs_diff(a, b) < 1e-13);
        }
    }

    /// The unfused form of the layer: one product over all rows, then one
    /// pass for bias and activation; backward one pass for the mask, the
    /// bias sums in blocks of 2048 rows, and one product each for ∂x and ∂W.
    fn unfused(
        x: &Array2<f32>,
        w: &Array2<f32>,
        b: &Array1<f32>,
        act: Activation,
        cot: &Array2<f32>,
    ) -> [Array2<f32>; 4] {
        let mut y = matmul2(x.view(), w.view());
        y.rows_mut().into_iter().for_each(|mut r| r.iter_mut().zip(b).for_each(|(z, &b)| *z = act.apply(*z + b)));
        let mut dz = cot.clone();
        dz.zip_mut_with(&y, |g, &y| *g *= act.derivative_from_output(y));
        let mut db = Array1::<f32>::zeros(w.ncols());
        for blk in dz.axis_chunks_iter(Axis(0), 2048) {
            db += &blk.sum_axis(Axis(0));
        }
        let (dx, dw) = (matmul2(dz.view(), w.t()), matmul2(x.t(), dz.view()));
        [y, dx, dw, db.insert_axis(Axis(0))]
    }

    /// Row blocks change nothing: values and gradients are bit for bit the
    /// unfused form's, on thin layers (blocks, in parallel), on wide ones
    /// (one product), and on a row count that leaves partial blocks.
    #[test]
    fn row_blocks_give_the_unfused_bits() {
        let shapes = [(51, 64, Activation::Relu), (64, 1, Activation::Identity), (64, 3, Activation::Sigmoid)];
        let wide = [(40, 200, Activation::LeakyRelu(0.2)), (200, 64, Activation::Relu)];
        for (k, &(i, o, act)) in shapes.iter().chain(&wide).enumerate() {
            let f = |a: ndarray::ArrayD<f64>| a.mapv(|v| v as f32).into_dimensionality::<Ix2>().unwrap();
            let (n, s) = (5000, 100 + 10 * k as u64);
            let (x, w, cot) = (
                f(uniform(&[n, i], -1.0, 1.0, s)),
                f(uniform(&[i, o], -0.3, 0.3, s + 1)),
                f(uniform(&[n, o], -1.0, 1.0, s + 2)),
            );
            let b = f(uniform(&[1, o], -0.2, 0.2, s + 3)).row(0).to_owned();
            let mut t = Tape::<f32>::new();
            let (xv, wv, bv) =
                (t.leaf(x.clone().into_dyn()), t.leaf(w.clone().into_dyn()), t.leaf(b.clone().into_dyn()));
            let y = t.linear(xv, wv, bv, act);
            let yv = t.value(y).clone().into_dimensionality::<Ix2>().unwrap();
            let g = t.backward_with(y, cot.clone().into_dyn());
            let got = [yv, f(g.get(xv).unwrap().mapv(f64::from)), f(g.get(wv).unwrap().mapv(f64::from))];
            let want = unfused(&x, &w, &b, act, &cot);
            for (name, (a, e)) in ["y", "∂x", "∂W"].iter().zip(got.iter().zip(&want)) {
                assert!(
                    a == e,
                    "{i}→{o} {act:?}: {name} differs from the unfused form by {}",
                    max_abs_diff(&a.clone().into_dyn().mapv(f64::from), &e.clone().into_dyn().mapv(f64::from))
                );
            }
            assert!(g.get(bv).unwrap().as_slice().unwrap() == want[3].as_slice().unwrap(), "{i}→{o} {act:?}: ∂b");
        }
    }
}

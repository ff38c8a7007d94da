//! The fused trunk's block passes: forward, and the two forms of the
//! backward (∂W after the pass, or ∂W's spans inside it).

use super::super::linear::{
    column_sums, dense_block, epilogue, mask, masked_input_grad, Activation, BACKWARD_ROWS, FORWARD_ROWS,
};
use super::super::matmul::{gemm_serial, matmul2};
use super::super::PAR_MIN;
use crate::Float;
use ndarray::{s, Array1, Array2, ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

/// A row-major array's base pointer, shared by tasks that touch disjoint rows.
#[derive(Clone, Copy)]
pub(super) struct Rows<F>(*mut F, usize);

// SAFETY: every task reads and writes only its own block of rows.
unsafe impl<F: Send> Send for Rows<F> {}
unsafe impl<F: Sync> Sync for Rows<F> {}

impl<F> Rows<F> {
    pub(super) fn of(a: &mut Array2<F>) -> Self {
        Rows(a.as_mut_ptr(), a.ncols())
    }
    /// Rows `r0 .. r0 + rows`, mutably.
    /// SAFETY: the caller is the only one touching those rows.
    pub(super) unsafe fn block_mut<'a>(self, r0: usize, rows: usize) -> ArrayViewMut2<'a, F> {
        ArrayViewMut2::from_shape_ptr((rows, self.1), self.0.add(r0 * self.1))
    }
    /// Rows `r0 .. r0 + rows`. SAFETY: no one writes them meanwhile.
    pub(super) unsafe fn block<'a>(self, r0: usize, rows: usize) -> ArrayView2<'a, F> {
        ArrayView2::from_shape_ptr((rows, self.1), self.0.add(r0 * self.1))
    }
}

/// A fresh `(n, width)` array, uninitialised; every element is written before it is read.
pub(super) fn fresh_one<F: Float>(n: usize, width: usize) -> Array2<F> {
    // SAFETY: callers write every element (β = 0 gemms, epilogues, assigns) before reading.
    unsafe { Array2::<F>::uninit((n, width)).assume_init() }
}

/// Fresh `(n, width)` arrays, one a width (see [`fresh_one`]).
pub(super) fn fresh<F: Float>(n: usize, widths: impl Iterator<Item = usize>) -> Vec<Array2<F>> {
    widths.map(|w| fresh_one(n, w)).collect()
}

/// `task(r0, rows)` for each block, in parallel when the work is large;
/// the results in block order.
fn for_blocks<T: Send>(
    n: usize,
    block: usize,
    parallel: bool,
    task: impl Fn(usize, usize) -> T + Sync + Send,
) -> Vec<T> {
    let run = |b: usize| task(b * block, block.min(n - b * block));
    if parallel {
        (0..n.div_ceil(block)).into_par_iter().map(run).collect()
    } else {
        (0..n.div_ceil(block)).map(run).collect()
    }
}

/// A dense layer's weights `(in, out)`, bias and activation.
pub(super) struct Dense<'a, F> {
    pub w: ArrayView2<'a, F>,
    pub bias: &'a [F],
    pub act: Activation,
}

/// The forward pass: every layer's output `y_1 … y_L`, and the heads'
/// outputs side by side, `(n, Σ out_j)`, if there are heads.
pub(super) fn forward<F: Float>(
    x: ArrayView2<F>,
    layers: &[Dense<F>],
    heads: &[Dense<F>],
) -> (Vec<Array2<F>>, Option<Array2<F>>) {
    let n = x.nrows();
    let mut ys = fresh::<F>(n, layers.iter().map(|l| l.w.ncols()));
    let mut out = (!heads.is_empty()).then(|| fresh_one::<F>(n, heads.iter().map(|h| h.w.ncols()).sum()));
    let ptrs: Vec<Rows<F>> = ys.iter_mut().map(Rows::of).collect();
    let out_rows = out.as_mut().map(Rows::of);
    let parallel = n * layers[0].w.ncols() >= PAR_MIN;
    for_blocks(n, FORWARD_ROWS, parallel, |r0, rows| {
        let mut input = x.slice(s![r0..r0 + rows, ..]);
        for (layer, y) in layers.iter().zip(&ptrs) {
            // SAFETY: this task alone writes rows r0.. of each y, and then reads them.
            dense_block(input, layer.w, layer.bias, layer.act, &mut unsafe { y.block_mut(r0, rows) });
            input = unsafe { y.block(r0, rows) };
        }
        // Each head as `linear` computes it, then into its columns of the output.
        let mut col = 0;
        for head in heads {
            let width = head.w.ncols();
            let mut z = fresh_one::<F>(rows, width);
            gemm_serial(F::one(), input, head.w, F::zero(), &mut z.view_mut());
            epilogue(z.view_mut(), head.bias, head.act);
            // SAFETY: as above, for the output's rows.
            let mut ob = unsafe { out_rows.expect("heads have an output").block_mut(r0, rows) };
            ob.slice_mut(s![.., col..col + width]).assign(&z);
            col += width;
        }
    });
    (ys, out)
}

/// The heads' side of the backward: ∂out and out, and each head's
/// `Wᵀ` (contiguous), activation and first column.
pub(super) struct HeadsBack<'a, F> {
    pub grad: ArrayView2<'a, F>,
    pub out: ArrayView2<'a, F>,
    pub heads: Vec<(Array2<F>, Activation, usize)>,
}

impl<F: Float> HeadsBack<'_, F> {
    /// One block of rows (`grad` and `out`: its rows of ∂out and out;
    /// `y_top`: of y_L), from the last head to the first (the order in
    /// which the tape accumulates the ∂x of a chain of `linear` heads):
    /// each head's `∂z_j = ∂out_j ⊙ act′(out_j)` into `dz[j]`, its bias
    /// sums (by `sums`), and `∂z_L = (Σ_j ∂z_j·W_jᵀ) ⊙ act′(y_L)` into
    /// `dy`: each product after the first adds onto `dy` as it stores, and
    /// the last one masks it too.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn block(
        &self,
        (grad, out, y_top): (ArrayView2<F>, ArrayView2<F>, ArrayView2<F>),
        trunk_act: Activation,
        dz: &mut [ArrayViewMut2<F>],
        dy: &mut ArrayViewMut2<F>,
        sums_of: &dyn Fn(ArrayView2<F>) -> Array1<F>,
    ) -> Vec<Array1<F>> {
        let mut sums = vec![Array1::zeros(0); self.heads.len()];
        for (j, (wt, act, col)) in self.heads.iter().enumerate().rev() {
            let cols = s![.., *col..*col + wt.nrows()];
            let g = &mut dz[j];
            g.assign(&grad.slice(cols));
            mask(g, out.slice(cols).as_standard_layout().view(), *act);
            sums[j] = sums_of(g.view());
            let add = j + 1 < self.heads.len();
            if j == 0 {
                masked_input_grad(g.view(), wt.view(), dy, add, y_top, trunk_act);
            } else {
                gemm_serial(F::one(), g.view(), wt.view(), if add { F::one() } else { F::zero() }, dy);
            }
        }
        sums
    }
}

/// The gradient arriving at the trunk's top: ∂y_L itself, or the heads'.
pub(super) enum Top<'a, F> {
    Given(Array2<F>),
    Heads(HeadsBack<'a, F>),
}

/// The trunk's values for the backward: x, `y_1 … y_L`, each `W_lᵀ`
/// (contiguous, as `linear` takes it) and the activation.
pub(super) struct Trunk<'a, F> {
    pub x: ArrayView2<'a, F>,
    pub ys: Vec<ArrayView2<'a, F>>,
    pub wts: Vec<Array2<F>>,
    pub act: Activation,
}

impl<'a, F: Float> Trunk<'a, F> {
    /// The input of dense layer `i`: layers 0..L, then the heads.
    pub(super) fn input(&self, i: usize) -> ArrayView2<'a, F> {
        match i {
            0 => self.x,
            _ => self.ys[(i - 1).min(self.ys.len() - 1)],
        }
    }

    /// One block's pass down the layers (`ys`: the block's rows of each
    /// y_l), from ∂y_L in `layer_grad(L−1)`: each layer's bias sums (by
    /// `sums_of`, into `sums[l]`), `on_dz(l, ∂z_l)`, and ∂z of the layer
    /// below into `below(l)` (∂x for l = 0, if wanted): its ∂y masked by
    /// its activation as the product stores it. Only the top layer's mask
    /// is a pass of its own, unless its ∂y came `masked`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn down<'b>(
        &self,
        ys: &[ArrayView2<F>],
        masked: bool,
        sums: &mut [Array1<F>],
        sums_of: &dyn Fn(ArrayView2<F>) -> Array1<F>,
        mut layer_grad: impl FnMut(usize) -> ArrayViewMut2<'b, F>,
        mut below: impl FnMut(usize) -> Option<ArrayViewMut2<'b, F>>,
        mut on_dz: impl FnMut(usize, ArrayView2<F>),
    ) {
        for l in (0..ys.len()).rev() {
            let mut g = layer_grad(l);
            if l + 1 == ys.len() && !masked {
                mask(&mut g, ys[l], self.act);
            }
            sums[l] = sums_of(g.view());
            on_dz(l, g.view());
            match (below(l), l) {
                (Some(mut b), 0) => gemm_serial(F::one(), g.view(), self.wts[0].view(), F::zero(), &mut b),
                (Some(mut b), _) => masked_input_grad(g.view(), self.wts[l].view(), &mut b, false, ys[l - 1], self.act),
                (None, _) => {}
            }
        }
    }

    /// Each y_l's rows `r0 .. r0 + rows`.
    pub(super) fn ys_block(&self, r0: usize, rows: usize) -> Vec<ArrayView2<'a, F>> {
        self.ys.iter().map(|y| y.slice_move(s![r0..r0 + rows, ..])).collect()
    }
}

/// Each row block's bias sums: the layers', then the heads'.
pub(super) type BlockSums<F> = Vec<Vec<Array1<F>>>;

/// What a backward pass returns: each dense layer's ∂W (layers, then
/// heads; `None` where not wanted), the blocks' bias sums, and ∂x if wanted.
pub(super) type Backward<F> = (Vec<Option<Array2<F>>>, BlockSums<F>, Option<Array2<F>>);

/// The backward with ∂W after the block pass: the pass keeps every ∂z,
/// then `∂W_i = inputᵢᵀ·∂z_i`, the product [`Tape::linear`](crate::Tape::linear) takes.
pub(super) fn backward_rows<F: Float>(top: Top<F>, trunk: &Trunk<F>, want_dx: bool, want_dw: &[bool]) -> Backward<F> {
    let (n, depth) = (trunk.x.nrows(), trunk.ys.len());
    let mut dz = fresh::<F>(n, trunk.ys[..depth - 1].iter().map(|y| y.ncols()));
    let (heads, top_grad) = match top {
        Top::Given(g) => (None, g),
        Top::Heads(h) => (Some(h), fresh_one(n, trunk.ys[depth - 1].ncols())),
    };
    dz.push(top_grad);
    let mut dz_heads = fresh::<F>(n, heads.iter().flat_map(|h| h.heads.iter().map(|(wt, ..)| wt.nrows())));
    let mut dx = want_dx.then(|| fresh_one::<F>(n, trunk.wts[0].ncols()));
    let dz_rows: Vec<Rows<F>> = dz.iter_mut().map(Rows::of).collect();
    let head_rows: Vec<Rows<F>> = dz_heads.iter_mut().map(Rows::of).collect();
    let dx_rows = dx.as_mut().map(Rows::of);
    let parallel = n * trunk.ys[depth - 1].ncols() >= PAR_MIN;
    let sums = for_blocks(n, BACKWARD_ROWS, parallel, |r0, rows| {
        let mut sums = vec![Array1::zeros(0); depth];
        let ys = trunk.ys_block(r0, rows);
        // SAFETY (every block_mut here): this task alone touches rows r0.. of each ∂z and of ∂x.
        let head_sums = heads.as_ref().map(|h| {
            let mut dzh: Vec<_> = head_rows.iter().map(|d| unsafe { d.block_mut(r0, rows) }).collect();
            let block = (h.grad.slice(s![r0..r0 + rows, ..]), h.out.slice(s![r0..r0 + rows, ..]), ys[depth - 1]);
            h.block(block, trunk.act, &mut dzh, &mut unsafe { dz_rows[depth - 1].block_mut(r0, rows) }, &column_sums)
        });
        let below =
            |l: usize| if l > 0 { Some(dz_rows[l - 1]) } else { dx_rows }.map(|d| unsafe { d.block_mut(r0, rows) });
        let layer_grad = |l: usize| unsafe { dz_rows[l].block_mut(r0, rows) };
        trunk.down(&ys, heads.is_some(), &mut sums, &column_sums, layer_grad, below, |_, _| {});
        sums.extend(head_sums.into_iter().flatten());
        sums
    });
    dz.extend(dz_heads);
    let dws =
        (0..dz.len()).into_par_iter().map(|i| want_dw[i].then(|| matmul2(trunk.input(i).t(), dz[i].view()))).collect();
    (dws, sums, dx)
}

//! The fused trunk's block passes: forward, and the two forms of the
//! backward (∂W after the pass, or ∂W's spans inside it).

use super::super::linear::{
    column_sums, dense_block, epilogue, mask, masked_input_grad, Activation, BACKWARD_ROWS, FORWARD_ROWS,
};
use super::super::matmul::{gemm_serial, k_chunked, matmul2, K_CHUNK};
use super::super::PAR_MIN;
use crate::gemm_thin::SPAN;
use crate::Float;
use ndarray::{s, Array1, Array2, ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

/// A row-major array's base pointer, shared by tasks that touch disjoint rows.
#[derive(Clone, Copy)]
struct Rows<F>(*mut F, usize);

// SAFETY: every task reads and writes only its own block of rows.
unsafe impl<F: Send> Send for Rows<F> {}
unsafe impl<F: Sync> Sync for Rows<F> {}

impl<F> Rows<F> {
    fn of(a: &mut Array2<F>) -> Self {
        Rows(a.as_mut_ptr(), a.ncols())
    }
    /// Rows `r0 .. r0 + rows`, mutably.
    /// SAFETY: the caller is the only one touching those rows.
    unsafe fn block_mut<'a>(self, r0: usize, rows: usize) -> ArrayViewMut2<'a, F> {
        ArrayViewMut2::from_shape_ptr((rows, self.1), self.0.add(r0 * self.1))
    }
    /// Rows `r0 .. r0 + rows`. SAFETY: no one writes them meanwhile.
    unsafe fn block<'a>(self, r0: usize, rows: usize) -> ArrayView2<'a, F> {
        ArrayView2::from_shape_ptr((rows, self.1), self.0.add(r0 * self.1))
    }
}

/// A fresh `(n, width)` array, uninitialised; every element is written before it is read.
fn fresh_one<F: Float>(n: usize, width: usize) -> Array2<F> {
    // SAFETY: callers write every element (β = 0 gemms, epilogues, assigns) before reading.
    unsafe { Array2::<F>::uninit((n, width)).assume_init() }
}

/// Fresh `(n, width)` arrays, one a width (see [`fresh_one`]).
fn fresh<F: Float>(n: usize, widths: impl Iterator<Item = usize>) -> Vec<Array2<F>> {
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
    /// One block of rows, from the last head to the first (the order in
    /// which the tape accumulates the ∂x of a chain of `linear` heads):
    /// each head's `∂z_j = ∂out_j ⊙ act′(out_j)` into `dz[j]`, its bias
    /// sums, and `∂z_L = (Σ_j ∂z_j·W_jᵀ) ⊙ act′(y_L)` into `dy`: each
    /// product after the first adds onto `dy` as it stores, and the last
    /// one masks it too.
    fn block(
        &self,
        r0: usize,
        dz: &mut [ArrayViewMut2<F>],
        dy: &mut ArrayViewMut2<F>,
        trunk: &Trunk<F>,
    ) -> Vec<Array1<F>> {
        let rows = dy.nrows();
        let mut sums = vec![Array1::zeros(0); self.heads.len()];
        for (j, (wt, act, col)) in self.heads.iter().enumerate().rev() {
            let cols = s![r0..r0 + rows, *col..*col + wt.nrows()];
            let g = &mut dz[j];
            g.assign(&self.grad.slice(cols));
            mask(g, self.out.slice(cols).as_standard_layout().view(), *act);
            sums[j] = column_sums(g.view());
            let add = j + 1 < self.heads.len();
            if j == 0 {
                let y_top = trunk.ys[trunk.ys.len() - 1].slice(s![r0..r0 + rows, ..]);
                masked_input_grad(g.view(), wt.view(), dy, add, y_top, trunk.act);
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
    fn input(&self, i: usize) -> ArrayView2<'a, F> {
        match i {
            0 => self.x,
            _ => self.ys[(i - 1).min(self.ys.len() - 1)],
        }
    }

    /// One block's pass down the layers, from ∂y_L in `layer_grad(L−1)`:
    /// each layer's bias sums (into `sums[l]`), `on_dz(l, ∂z_l)`, and ∂z of
    /// the layer below into `below(l)` (∂x for l = 0, if wanted): its ∂y
    /// masked by its activation as the product stores it. Only the top
    /// layer's mask is a pass of its own, unless its ∂y came `masked`.
    #[allow(clippy::too_many_arguments)]
    fn down<'b>(
        &self,
        r0: usize,
        rows: usize,
        masked: bool,
        sums: &mut [Array1<F>],
        mut layer_grad: impl FnMut(usize) -> ArrayViewMut2<'b, F>,
        mut below: impl FnMut(usize) -> Option<ArrayViewMut2<'b, F>>,
        mut on_dz: impl FnMut(usize, ArrayView2<F>),
    ) {
        let y_block = |l: usize| self.ys[l].slice(s![r0..r0 + rows, ..]);
        for l in (0..self.ys.len()).rev() {
            let mut g = layer_grad(l);
            if l + 1 == self.ys.len() && !masked {
                mask(&mut g, y_block(l), self.act);
            }
            sums[l] = column_sums(g.view());
            on_dz(l, g.view());
            match (below(l), l) {
                (Some(mut b), 0) => gemm_serial(F::one(), g.view(), self.wts[0].view(), F::zero(), &mut b),
                (Some(mut b), _) => {
                    masked_input_grad(g.view(), self.wts[l].view(), &mut b, false, y_block(l - 1), self.act)
                }
                (None, _) => {}
            }
        }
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
        // SAFETY (every block_mut here): this task alone touches rows r0.. of each ∂z and of ∂x.
        let head_sums = heads.as_ref().map(|h| {
            let mut dzh: Vec<_> = head_rows.iter().map(|d| unsafe { d.block_mut(r0, rows) }).collect();
            h.block(r0, &mut dzh, &mut unsafe { dz_rows[depth - 1].block_mut(r0, rows) }, trunk)
        });
        let below =
            |l: usize| if l > 0 { Some(dz_rows[l - 1]) } else { dx_rows }.map(|d| unsafe { d.block_mut(r0, rows) });
        let layer_grad = |l: usize| unsafe { dz_rows[l].block_mut(r0, rows) };
        trunk.down(r0, rows, heads.is_some(), &mut sums, layer_grad, below, |_, _| {});
        sums.extend(head_sums.into_iter().flatten());
        sums
    });
    dz.extend(dz_heads);
    let dws =
        (0..dz.len()).into_par_iter().map(|i| want_dw[i].then(|| matmul2(trunk.input(i).t(), dz[i].view()))).collect();
    (dws, sums, dx)
}

/// Whether every dense layer's `∂W = inputᵀ·∂z` over `n` rows (`shapes`:
/// each W's `(in, out)`) is summed by [`gemm`](super::super::matmul::gemm)
/// in chunks of [`K_CHUNK`] rows, each chunk through the thin kernel's
/// spans of [`SPAN`] rows. Then the block pass can take ∂W's spans itself,
/// while a block's rows are in cache, in the same order: the same bits
/// without a second pass over ∂z and the inputs.
pub(super) fn spans_in_block_pass<F: Float>(n: usize, shapes: &[(usize, usize)]) -> bool {
    std::any::TypeId::of::<F>() == std::any::TypeId::of::<f32>()
        && shapes.iter().all(|&(i, o)| crate::gemm_thin::eligible(i, o, n, 1.0, 1, 1, 1) && k_chunked(i, o, n))
}

/// `dw (+)= inputᵀ·g` over one block, a span of [`SPAN`] rows at a time:
/// a chunk's first span starts the sum, each later one is summed in `part`
/// and added, as `gemm_thin` sums a long product.
fn add_spans<F: Float>(dw: &mut Option<Array2<F>>, part: &mut Array2<F>, input: ArrayView2<F>, g: ArrayView2<F>) {
    for s0 in (0..g.nrows()).step_by(SPAN) {
        let span = s![s0..g.nrows().min(s0 + SPAN), ..];
        let (a, b) = (input.slice(span).reversed_axes(), g.slice(span));
        match dw {
            Some(dw) => {
                gemm_serial(F::one(), a, b, F::zero(), &mut part.view_mut());
                *dw += &*part;
            }
            None => {
                let mut c = fresh_one(a.nrows(), b.ncols());
                gemm_serial(F::one(), a, b, F::zero(), &mut c.view_mut());
                *dw = Some(c);
            }
        }
    }
}

/// One chunk's results in [`backward_chunked`]: each dense layer's ∂W
/// over the chunk (if wanted), and each block's bias sums.
type ChunkGrads<F> = (Vec<Option<Array2<F>>>, BlockSums<F>);

/// The backward with ∂W in it (when [`spans_in_block_pass`]): one task a
/// chunk of [`K_CHUNK`] rows, its blocks in order. In a block, the heads
/// (if any) give ∂y_L; then layer by layer from the top: the mask, the
/// bias sums, ∂W's spans ([`add_spans`]), and ∂y of the layer below into a
/// scratch block. ∂W is the chunks' sums added in order.
pub(super) fn backward_chunked<F: Float>(
    top: Top<F>,
    trunk: &Trunk<F>,
    want_dx: bool,
    want_dw: &[bool],
) -> Backward<F> {
    let (n, depth) = (trunk.x.nrows(), trunk.ys.len());
    let (heads, mut top) = match top {
        Top::Given(g) => (None, Some(g)),
        Top::Heads(h) => (Some(h), None),
    };
    let head_widths: Vec<usize> = heads.iter().flat_map(|h| h.heads.iter().map(|(wt, ..)| wt.nrows())).collect();
    let units = depth + head_widths.len();
    let mut dx = want_dx.then(|| fresh_one::<F>(n, trunk.wts[0].ncols()));
    let (top_rows, dx_rows) = (top.as_mut().map(Rows::of), dx.as_mut().map(Rows::of));
    let chunk = |c0: usize| -> ChunkGrads<F> {
        // ∂y of each layer but the top, and the top's too when the heads give it.
        let mut grads = fresh::<F>(BACKWARD_ROWS, trunk.ys.iter().map(|y| y.ncols()));
        let mut dz_heads = fresh::<F>(BACKWARD_ROWS, head_widths.iter().copied());
        let out_width = |i: usize| if i < depth { trunk.ys[i].ncols() } else { head_widths[i - depth] };
        let mut parts: Vec<Array2<F>> =
            (0..units).map(|i| Array2::zeros((trunk.input(i).ncols(), out_width(i)))).collect();
        let mut dws: Vec<Option<Array2<F>>> = vec![None; units];
        let mut sums = Vec::new();
        for r0 in (c0..n.min(c0 + K_CHUNK)).step_by(BACKWARD_ROWS) {
            let rows = BACKWARD_ROWS.min(n - r0);
            let mut block_sums = vec![Array1::zeros(0); depth];
            let mut head_sums = Vec::new();
            if let Some(h) = &heads {
                let mut dzh: Vec<_> = dz_heads.iter_mut().map(|d| d.slice_mut(s![..rows, ..])).collect();
                head_sums = h.block(r0, &mut dzh, &mut grads[depth - 1].slice_mut(s![..rows, ..]), trunk);
                for (j, g) in dzh.iter().enumerate() {
                    if want_dw[depth + j] {
                        let input = trunk.ys[depth - 1].slice(s![r0..r0 + rows, ..]);
                        add_spans(&mut dws[depth + j], &mut parts[depth + j], input, g.view());
                    }
                }
            }
            let grad_rows: Vec<Rows<F>> = grads.iter_mut().map(Rows::of).collect();
            // SAFETY: the scratch blocks are this task's own, and this task
            // alone touches rows r0.. of the given ∂y_L and of ∂x; a layer's
            // block and the one below it are different arrays.
            let layer_grad = |l: usize| match (l + 1 == depth, top_rows) {
                (true, Some(t)) => unsafe { t.block_mut(r0, rows) },
                _ => unsafe { grad_rows[l].block_mut(0, rows) },
            };
            let below = |l: usize| match l {
                0 => dx_rows.map(|d| unsafe { d.block_mut(r0, rows) }),
                _ => Some(unsafe { grad_rows[l - 1].block_mut(0, rows) }),
            };
            let on_dz = |l: usize, g: ArrayView2<F>| {
                if want_dw[l] {
                    let input = trunk.input(l).slice_move(s![r0..r0 + rows, ..]);
                    add_spans(&mut dws[l], &mut parts[l], input, g);
                }
            };
            trunk.down(r0, rows, heads.is_some(), &mut block_sums, layer_grad, below, on_dz);
            block_sums.extend(head_sums);
            sums.push(block_sums);
        }
        (dws, sums)
    };
    let chunks: Vec<ChunkGrads<F>> = (0..n.div_ceil(K_CHUNK)).into_par_iter().map(|j| chunk(j * K_CHUNK)).collect();
    let mut dws: Vec<Option<Array2<F>>> = vec![None; units];
    let mut sums = Vec::new();
    for (chunk_dws, chunk_sums) in chunks {
        for (total, part) in dws.iter_mut().zip(chunk_dws) {
            match (total.as_mut(), part) {
                (Some(t), Some(p)) => *t += &p,
                (None, p) => *total = p,
                _ => {}
            }
        }
        sums.extend(chunk_sums);
    }
    (dws, sums, dx)
}

//! The fused trunk's backward with ∂W inside the block pass: one task a
//! chunk of [`K_CHUNK`] rows, its blocks in order, each block over all of
//! its rows or, when some carry no gradient, over the others only
//! (`live.rs`).

use super::live::{Compact, LiveRows};
use super::passes::{fresh, fresh_one, Backward, BlockSums, HeadsBack, Rows, Top, Trunk};
use crate::gemm_thin::SPAN;
use crate::ops::linear::{column_sums, BACKWARD_ROWS};
use crate::ops::matmul::{gemm_serial, k_chunked, K_CHUNK};
use crate::Float;
use ndarray::{s, Array1, Array2, ArrayView2};
use rayon::prelude::*;

/// Whether every dense layer's `∂W = inputᵀ·∂z` over `n` rows (`shapes`:
/// each W's `(in, out)`) is summed by [`gemm`](crate::ops::matmul::gemm)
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

/// What the chunks of one backward share: the heads (if any), the trunk,
/// which ∂W are wanted, the given ∂y_L (without heads) and ∂x's rows.
struct Pass<'p, 'a, F> {
    heads: Option<&'p HeadsBack<'a, F>>,
    trunk: &'p Trunk<'a, F>,
    want_dw: &'p [bool],
    top_rows: Option<Rows<F>>,
    dx_rows: Option<Rows<F>>,
    /// Whether blocks may leave out the rows that carry no gradient.
    skip_dead: bool,
    /// Each dense layer's output width: the layers, then the heads.
    widths: Vec<usize>,
}

/// One chunk task's scratch blocks and results.
struct Chunk<F> {
    /// ∂y of each layer (the top's too when the heads give it).
    grads: Vec<Array2<F>>,
    dz_heads: Vec<Array2<F>>,
    /// A span's partial ∂W, a dense layer.
    parts: Vec<Array2<F>>,
    dws: Vec<Option<Array2<F>>>,
    sums: BlockSums<F>,
    /// The gathered rows of a block with rows left out, and their ∂x
    /// (made when first needed).
    compact: Option<Compact<F>>,
    dx: Option<Array2<F>>,
}

impl<F: Float> Pass<'_, '_, F> {
    fn depth(&self) -> usize {
        self.trunk.ys.len()
    }

    fn head_widths(&self) -> &[usize] {
        &self.widths[self.depth()..]
    }

    /// Dense layer i's output width: the layers, then the heads.
    fn out_width(&self, i: usize) -> usize {
        self.widths[i]
    }

    fn chunk(&self, c0: usize) -> Chunk<F> {
        let n = self.trunk.x.nrows();
        let units = self.want_dw.len();
        let mut ch = Chunk {
            grads: fresh::<F>(BACKWARD_ROWS, self.trunk.ys.iter().map(|y| y.ncols())),
            dz_heads: fresh::<F>(BACKWARD_ROWS, self.head_widths().iter().copied()),
            parts: (0..units).map(|i| Array2::zeros((self.trunk.input(i).ncols(), self.out_width(i)))).collect(),
            dws: vec![None; units],
            sums: Vec::new(),
            compact: None,
            dx: None,
        };
        for r0 in (c0..n.min(c0 + K_CHUNK)).step_by(BACKWARD_ROWS) {
            let rows = BACKWARD_ROWS.min(n - r0);
            let live = self.skip_dead.then(|| LiveRows::of(self.top_grad(r0, rows))).flatten();
            match live {
                Some(live) => self.live_block(&mut ch, r0, rows, &live),
                None => self.dense_block(&mut ch, r0, rows),
            }
        }
        ch
    }

    /// The gradient arriving at the top of rows `r0 .. r0 + rows`: the heads' ∂out, or ∂y_L.
    fn top_grad(&self, r0: usize, rows: usize) -> ArrayView2<'_, F> {
        match (self.heads, self.top_rows) {
            (Some(h), _) => h.grad.slice_move(s![r0..r0 + rows, ..]),
            // SAFETY: read only; the block's task writes these rows later.
            (None, Some(t)) => unsafe { t.block(r0, rows) },
            (None, None) => unreachable!("a top without heads is given"),
        }
    }

    /// A block over all its rows. In it, the heads (if any) give ∂y_L;
    /// then layer by layer from the top: the mask, the bias sums, ∂W's
    /// spans ([`add_spans`]), and ∂y of the layer below into a scratch block.
    fn dense_block(&self, ch: &mut Chunk<F>, r0: usize, rows: usize) {
        let (trunk, depth) = (self.trunk, self.depth());
        let ys = trunk.ys_block(r0, rows);
        let mut block_sums = vec![Array1::zeros(0); depth];
        let mut head_sums = Vec::new();
        if let Some(h) = self.heads {
            let mut dzh: Vec<_> = ch.dz_heads.iter_mut().map(|d| d.slice_mut(s![..rows, ..])).collect();
            let block = (h.grad.slice(s![r0..r0 + rows, ..]), h.out.slice(s![r0..r0 + rows, ..]), ys[depth - 1]);
            let dy = &mut ch.grads[depth - 1].slice_mut(s![..rows, ..]);
            head_sums = h.block(block, trunk.act, &mut dzh, dy, &column_sums);
            for (j, g) in dzh.iter().enumerate() {
                if self.want_dw[depth + j] {
                    add_spans(&mut ch.dws[depth + j], &mut ch.parts[depth + j], ys[depth - 1], g.view());
                }
            }
        }
        let grad_rows: Vec<Rows<F>> = ch.grads.iter_mut().map(Rows::of).collect();
        // SAFETY: the scratch blocks are this task's own, and this task
        // alone touches rows r0.. of the given ∂y_L and of ∂x; a layer's
        // block and the one below it are different arrays.
        let layer_grad = |l: usize| match (l + 1 == depth, self.top_rows) {
            (true, Some(t)) => unsafe { t.block_mut(r0, rows) },
            _ => unsafe { grad_rows[l].block_mut(0, rows) },
        };
        let below = |l: usize| match l {
            0 => self.dx_rows.map(|d| unsafe { d.block_mut(r0, rows) }),
            _ => Some(unsafe { grad_rows[l - 1].block_mut(0, rows) }),
        };
        let (dws, parts) = (&mut ch.dws, &mut ch.parts);
        let on_dz = |l: usize, g: ArrayView2<F>| {
            if self.want_dw[l] {
                let input = if l == 0 { trunk.x.slice_move(s![r0..r0 + rows, ..]) } else { ys[l - 1] };
                add_spans(&mut dws[l], &mut parts[l], input, g);
            }
        };
        trunk.down(&ys, self.heads.is_some(), &mut block_sums, &column_sums, layer_grad, below, on_dz);
        block_sums.extend(head_sums);
        ch.sums.push(block_sums);
    }

    /// A block over its `live` rows only (see `live.rs`): the same steps
    /// as [`Pass::dense_block`] on those rows gathered; ∂x is zero on the others.
    fn live_block(&self, ch: &mut Chunk<F>, r0: usize, rows: usize, live: &LiveRows) {
        let (trunk, depth, kept) = (self.trunk, self.depth(), live.rows.len());
        if let Some(d) = self.dx_rows {
            // SAFETY: this task alone touches rows r0.. of ∂x.
            unsafe { d.block_mut(r0, rows) }.fill(F::zero());
        }
        if kept == 0 {
            ch.sums.push((0..self.want_dw.len()).map(|i| Array1::zeros(self.out_width(i))).collect());
            return;
        }
        let c = ch.compact.get_or_insert_with(|| Compact::new(trunk, self.heads));
        let ys = c.gather((trunk, self.heads), r0, live, self.want_dw[0]);
        let sums_of = |g: ArrayView2<F>| live.column_sums(g);
        let mut block_sums = vec![Array1::zeros(0); depth];
        let mut head_sums = Vec::new();
        if let Some(h) = self.heads {
            let mut dzh: Vec<_> = ch.dz_heads.iter_mut().map(|d| d.slice_mut(s![..kept, ..])).collect();
            let dy = &mut ch.grads[depth - 1].slice_mut(s![..kept, ..]);
            head_sums = h.block((ys.grad, ys.out, ys.y[depth - 1]), trunk.act, &mut dzh, dy, &sums_of);
            for (j, g) in dzh.iter().enumerate() {
                if self.want_dw[depth + j] {
                    live.add_spans(&mut ch.dws[depth + j], &mut ch.parts[depth + j], ys.y[depth - 1], g.view());
                }
            }
        } else if let Some(t) = self.top_rows {
            // SAFETY: read only, by this block's task.
            live.gather(unsafe { t.block(r0, rows) }, &mut ch.grads[depth - 1]);
        }
        let grad_rows: Vec<Rows<F>> = ch.grads.iter_mut().map(Rows::of).collect();
        let mut dx = self.dx_rows.map(|_| {
            let width = trunk.wts[0].ncols();
            ch.dx.get_or_insert_with(|| Array2::zeros((BACKWARD_ROWS, width))).slice_mut(s![..kept, ..])
        });
        // SAFETY: the scratch blocks are this task's own; a layer's block
        // and the one below it are different arrays.
        let layer_grad = |l: usize| unsafe { grad_rows[l].block_mut(0, kept) };
        let below = |l: usize| match l {
            0 => dx.take(),
            _ => Some(unsafe { grad_rows[l - 1].block_mut(0, kept) }),
        };
        let (dws, parts) = (&mut ch.dws, &mut ch.parts);
        let on_dz = |l: usize, g: ArrayView2<F>| {
            if self.want_dw[l] {
                let input = if l == 0 { ys.x.expect("x gathered for ∂W₁") } else { ys.y[l - 1] };
                live.add_spans(&mut dws[l], &mut parts[l], input, g);
            }
        };
        trunk.down(&ys.y, self.heads.is_some(), &mut block_sums, &sums_of, layer_grad, below, on_dz);
        if let (Some(d), Some(cd)) = (self.dx_rows, ch.dx.as_ref()) {
            // SAFETY: as above, for ∂x's rows.
            live.scatter(cd.slice(s![..kept, ..]), &mut unsafe { d.block_mut(r0, rows) });
        }
        block_sums.extend(head_sums);
        ch.sums.push(block_sums);
    }
}

/// The backward with ∂W in it (when [`spans_in_block_pass`]): the chunks
/// in parallel, then ∂W as the chunks' sums added in order (zeros for a ∂W
/// wanted where no row carried a gradient).
pub(super) fn backward_chunked<'a, F: Float>(
    top: Top<'a, F>,
    trunk: &Trunk<'a, F>,
    want_dx: bool,
    want_dw: &[bool],
) -> Backward<F> {
    let n = trunk.x.nrows();
    let (heads, mut top) = match top {
        Top::Given(g) => (None, Some(g)),
        Top::Heads(h) => (Some(h), None),
    };
    let mut dx = want_dx.then(|| fresh_one::<F>(n, trunk.wts[0].ncols()));
    let head_widths = heads.iter().flat_map(|h| h.heads.iter().map(|(wt, ..)| wt.nrows()));
    let widths: Vec<usize> = trunk.ys.iter().map(|y| y.ncols()).chain(head_widths).collect();
    let shapes: Vec<(usize, usize)> = widths.iter().enumerate().map(|(i, &w)| (trunk.input(i).ncols(), w)).collect();
    let pass = Pass {
        heads: heads.as_ref(),
        trunk,
        want_dw,
        top_rows: top.as_mut().map(Rows::of),
        dx_rows: dx.as_mut().map(Rows::of),
        skip_dead: super::live::applies(&shapes),
        widths,
    };
    let chunks: Vec<Chunk<F>> = (0..n.div_ceil(K_CHUNK)).into_par_iter().map(|j| pass.chunk(j * K_CHUNK)).collect();
    let mut dws: Vec<Option<Array2<F>>> = vec![None; want_dw.len()];
    let mut sums = Vec::new();
    for ch in chunks {
        for (total, part) in dws.iter_mut().zip(ch.dws) {
            match (total.as_mut(), part) {
                (Some(t), Some(p)) => *t += &p,
                (None, p) => *total = p,
                _ => {}
            }
        }
        sums.extend(ch.sums);
    }
    for (i, dw) in dws.iter_mut().enumerate() {
        if want_dw[i] && dw.is_none() {
            *dw = Some(Array2::zeros((trunk.input(i).ncols(), pass.out_width(i))));
        }
    }
    (dws, sums, dx)
}

//! The fused trunk's backward over only the rows that carry a gradient.
//!
//! A row whose gradient at the top is all zeros has zero ∂z in every layer
//! below: each ∂y is `∂z·Wᵀ` of zeros, and each mask multiplies zeros. In a
//! NeRF field that is every sample whose density the ReLU clamps to zero:
//! its compositing weight is `T·(1 − e^{−0·δ}) = 0`, so its colour gets no
//! gradient either. After the first few dozen steps of a `fast` fit of a car
//! that is about 80 % of the samples (52,000 of 65,536 rows a step).
//!
//! Such a row adds exactly nothing anywhere: to the bias sums, whose chains
//! start at +0 and so never become −0; to ∂W, in whose k blocks its
//! multiply-adds are `a·0 = ±0` (`gemm_thin/k_blocks.rs`); and its ∂x is
//! +0. So a block gathers the other rows, runs the same steps on them, and
//! keeps each row in the k block and span it came from: the gradients are
//! the same bits as over every row (`tests.rs` checks them against the
//! composed oracle). One thing differs: a left-out row's inputs are never
//! read, so an infinite activation there no longer turns ∂W into NaN
//! through `∞·0`.

use super::passes::{fresh_one, HeadsBack, Trunk};
use crate::gemm_thin::{k_blocks_eligible, sgemm_thin_k_blocks, KC, SPAN};
use crate::ops::linear::{column_sums, BACKWARD_ROWS};
use crate::Float;
use ndarray::{s, Array1, Array2, ArrayView2, ArrayViewMut2};

/// A block takes the gathered path when at most this share of its rows
/// carry a gradient; above it, gathering costs about what it saves
/// (measured against 0.5 and 0.9: docs/design/kernels.md).
const MAX_LIVE: f64 = 0.75;

/// Whether the backward of dense layers of `shapes` (`(in, out)` each) may
/// leave out rows: every ∂W's spans can be summed by k blocks, and the
/// kernel is on (`kernels::Fast::DeadRows`).
pub(super) fn applies(shapes: &[(usize, usize)]) -> bool {
    crate::kernels::fast(crate::kernels::Fast::DeadRows) && shapes.iter().all(|&(i, o)| k_blocks_eligible(i, o))
}

/// The rows of one block that carry a gradient, and where the block's
/// spans and their k blocks fall among them.
pub(super) struct LiveRows {
    /// The rows (from the block's first) whose top gradient is not all zeros, in order.
    pub rows: Vec<usize>,
    /// Each span of [`SPAN`] rows: its first gathered row, and how many
    /// rows each of its k blocks of [`KC`] kept.
    spans: Vec<(usize, Vec<usize>)>,
    /// The block's rows.
    block: usize,
}

impl LiveRows {
    /// The live rows of a block whose top gradient is `top`, unless more
    /// than [`MAX_LIVE`] of them are (then the block takes every row).
    pub fn of<F: Float>(top: ArrayView2<F>) -> Option<LiveRows> {
        let block = top.nrows();
        let rows: Vec<usize> = (0..block).filter(|&r| top.row(r).iter().any(|&v| v != F::zero())).collect();
        if rows.len() as f64 > MAX_LIVE * block as f64 {
            return None;
        }
        let mut next = 0;
        let mut spans = Vec::with_capacity(block.div_ceil(SPAN));
        for s0 in (0..block).step_by(SPAN) {
            let first = next;
            let blocks = (s0..block.min(s0 + SPAN))
                .step_by(KC)
                .map(|q0| {
                    let start = next;
                    while next < rows.len() && rows[next] < q0 + KC {
                        next += 1;
                    }
                    next - start
                })
                .collect();
            spans.push((first, blocks));
        }
        Some(LiveRows { rows, spans, block })
    }

    /// The live rows of `src` (a block's rows) into the first rows of `dst`.
    pub fn gather<F: Float>(&self, src: ArrayView2<F>, dst: &mut Array2<F>) {
        for (i, &r) in self.rows.iter().enumerate() {
            match (src.row(r).to_slice(), dst.row_mut(i).into_slice()) {
                (Some(from), Some(to)) => to.copy_from_slice(from),
                _ => dst.row_mut(i).assign(&src.row(r)),
            }
        }
    }

    /// The gathered rows `src` back to their places in `dst` (a block's rows).
    pub fn scatter<F: Float>(&self, src: ArrayView2<F>, dst: &mut ArrayViewMut2<F>) {
        for (i, &r) in self.rows.iter().enumerate() {
            dst.row_mut(r).assign(&src.row(i));
        }
    }

    /// The block's `Σ_rows ∂z` from its gathered rows `g`: the same bits as
    /// [`column_sums`] over every row. Its chains for two columns or more
    /// skip zeros exactly; one column goes through `sum_axis`, whose order
    /// depends on where each row sits, so that one is summed in place.
    pub fn column_sums<F: Float>(&self, g: ArrayView2<F>) -> Array1<F> {
        if g.ncols() > 1 && g.is_standard_layout() {
            return column_sums(g);
        }
        let mut full = Array2::zeros((self.block, g.ncols()));
        self.scatter(g, &mut full.view_mut());
        column_sums(full.view())
    }

    /// `dw (+)= inputᵀ·g` over the gathered rows, span by span and k block
    /// by k block as over every row (`add_spans` in `chunked.rs`), leaving
    /// out spans with no live row.
    pub fn add_spans<F: Float>(
        &self,
        dw: &mut Option<Array2<F>>,
        part: &mut Array2<F>,
        input: ArrayView2<F>,
        g: ArrayView2<F>,
    ) {
        for (first, blocks) in &self.spans {
            let kept: usize = blocks.iter().sum();
            if kept == 0 {
                continue;
            }
            let rows = s![*first..first + kept, ..];
            let (a, b) = (input.slice(rows), g.slice(rows));
            match dw {
                Some(dw) => {
                    k_blocks_product(a, b, blocks, part);
                    *dw += &*part;
                }
                None => {
                    let mut c = Array2::zeros((a.ncols(), b.ncols()));
                    k_blocks_product(a, b, blocks, &mut c);
                    *dw = Some(c);
                }
            }
        }
    }
}

/// `c ← aᵀ·b` over one span's gathered rows, by [`sgemm_thin_k_blocks`].
fn k_blocks_product<F: Float>(a: ArrayView2<F>, b: ArrayView2<F>, blocks: &[usize], c: &mut Array2<F>) {
    assert_eq!(std::any::TypeId::of::<F>(), std::any::TypeId::of::<f32>(), "the thin kernel is f32");
    let contiguous = |v: &ArrayView2<F>| v.strides()[1] == 1 || v.ncols() == 1;
    assert!(contiguous(&a) && contiguous(&b) && c.is_standard_layout(), "rows are contiguous");
    let (m, n) = (a.ncols(), b.ncols());
    // SAFETY: F is f32 (asserted); the views describe valid (kept × m) and
    // (kept × n) matrices with contiguous rows, and c is (m × n) and our own.
    unsafe {
        let (pa, pb, pc) = (a.as_ptr() as *const f32, b.as_ptr() as *const f32, c.as_mut_ptr() as *mut f32);
        sgemm_thin_k_blocks(m, n, pa, a.strides()[0], pb, b.strides()[0], pc, n as isize, blocks)
    }
}

/// A chunk's blocks for the gathered rows: x (for ∂W₁), each y_l, and the
/// heads' ∂out and out; each [`BACKWARD_ROWS`] rows.
pub(super) struct Compact<F> {
    x: Array2<F>,
    ys: Vec<Array2<F>>,
    grad: Array2<F>,
    out: Array2<F>,
}

/// The gathered rows of one block.
pub(super) struct Gathered<'c, F> {
    pub x: Option<ArrayView2<'c, F>>,
    pub y: Vec<ArrayView2<'c, F>>,
    /// The heads' ∂out and out (empty without heads).
    pub grad: ArrayView2<'c, F>,
    pub out: ArrayView2<'c, F>,
}

impl<F: Float> Compact<F> {
    /// Uninitialised blocks: a block's gather writes every row it reads after.
    pub fn new(trunk: &Trunk<F>, heads: Option<&HeadsBack<F>>) -> Self {
        let outs = heads.map_or(0, |h| h.grad.ncols());
        Compact {
            x: fresh_one(BACKWARD_ROWS, trunk.x.ncols()),
            ys: trunk.ys.iter().map(|y| fresh_one(BACKWARD_ROWS, y.ncols())).collect(),
            grad: fresh_one(BACKWARD_ROWS, outs),
            out: fresh_one(BACKWARD_ROWS, outs),
        }
    }

    /// Gathers the live rows of the block at `r0`: every y_l, x if
    /// `with_x`, and the heads' ∂out and out.
    pub fn gather<'c>(
        &'c mut self,
        (trunk, heads): (&Trunk<F>, Option<&HeadsBack<F>>),
        r0: usize,
        live: &LiveRows,
        with_x: bool,
    ) -> Gathered<'c, F> {
        let (rows, kept) = (live.block, live.rows.len());
        fn block<'v, F>(a: ArrayView2<'v, F>, r0: usize, rows: usize) -> ArrayView2<'v, F> {
            a.slice_move(s![r0..r0 + rows, ..])
        }
        for (y, to) in trunk.ys.iter().zip(&mut self.ys) {
            live.gather(block(*y, r0, rows), to);
        }
        if with_x {
            live.gather(block(trunk.x, r0, rows), &mut self.x);
        }
        if let Some(h) = heads {
            live.gather(block(h.grad, r0, rows), &mut self.grad);
            live.gather(block(h.out, r0, rows), &mut self.out);
        }
        let first = |a: &'c Array2<F>| a.slice(s![..kept, ..]);
        Gathered {
            x: with_x.then(|| first(&self.x)),
            y: self.ys.iter().map(first).collect(),
            grad: first(&self.grad),
            out: first(&self.out),
        }
    }
}

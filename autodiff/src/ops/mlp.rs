//! The fused trunk `h = act(…act(act(x·W₁ + b₁)·W₂ + b₂)…·W_L + b_L)`: a
//! stack of thin dense layers of one activation as one node, a block of
//! rows at a time through every layer, so that a block's activations pass
//! from layer to layer in cache instead of through memory.
//!
//! Forward, per block of [`FORWARD_ROWS`] rows: `y_l = act(y_{l−1}·W_l + b_l)`
//! (`y_0 = x`), each kept for the backward. Backward, per block of
//! [`BACKWARD_ROWS`] rows, from the top: `∂z_l = ∂y_l ⊙ act′(y_l)`, the block's
//! `Σ ∂z_l`, and `∂y_{l−1} = ∂z_l·W_lᵀ`, which is the next layer's ∂y while
//! still in cache; then `∂W_l = y_{l−1}ᵀ·∂z_l` over all rows, the product
//! [`Tape::linear`] takes.
//!
//! Each value goes through the same kernels, blocks and order of sums as
//! in the chain of [`Tape::linear`] nodes it replaces, so the output and
//! every gradient are bit for bit the chain's (tested, f32 and f64): the
//! chain is the oracle, and the source of the second derivatives.

use super::linear::{epilogue, mask, Activation, BACKWARD_ROWS, FORWARD_ROWS};
use super::matmul::{as2, gemm_serial, k_chunked, matmul2, K_CHUNK};
use super::PAR_MIN;
use crate::gemm_thin::SPAN;
use crate::{Float, Tape, Var};
use ndarray::{s, Array1, Array2, ArrayD, ArrayView2, ArrayViewMut2, Axis, Ix1, Ix2};
use rayon::prelude::*;

/// A row-major array's base pointer, shared by tasks that touch disjoint rows.
#[derive(Clone, Copy)]
struct Rows<F>(*mut F, usize);

// SAFETY: every task reads and writes only its own block of rows.
unsafe impl<F: Send> Send for Rows<F> {}
unsafe impl<F: Sync> Sync for Rows<F> {}

impl<F> Rows<F> {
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
    // SAFETY: callers write every element (β = 0 gemms and epilogues) before reading.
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

/// Each row block's bias sums, one vector a layer, the blocks in order.
type BlockSums<F> = Vec<Vec<Array1<F>>>;

/// What a backward pass returns: a layer's ∂z (or ∂W) each, the blocks'
/// bias sums, and ∂x if wanted.
type Backward<F, G> = (Vec<G>, BlockSums<F>, Option<Array2<F>>);

/// The forward pass: every layer's output `y_1 … y_L`.
fn trunk_forward<F: Float>(x: ArrayView2<F>, layers: &[(ArrayView2<F>, &[F])], act: Activation) -> Vec<Array2<F>> {
    let n = x.nrows();
    let mut ys = fresh::<F>(n, layers.iter().map(|(w, _)| w.ncols()));
    let ptrs: Vec<Rows<F>> = ys.iter_mut().map(|y| Rows(y.as_mut_ptr(), y.ncols())).collect();
    let parallel = n * layers[0].0.ncols() >= PAR_MIN;
    for_blocks(n, FORWARD_ROWS, parallel, |r0, rows| {
        let mut input = x.slice(s![r0..r0 + rows, ..]);
        for ((w, bias), y) in layers.iter().zip(&ptrs) {
            // SAFETY: this task alone writes rows r0.. of each y, and then reads them.
            let mut yb = unsafe { y.block_mut(r0, rows) };
            gemm_serial(F::one(), input, *w, F::zero(), &mut yb);
            epilogue(yb, bias, act);
            input = unsafe { y.block(r0, rows) };
        }
    });
    ys
}

/// The backward pass's row blocks: ∂z of every layer (∂y_L's buffer is
/// reused for ∂z_L), each block's bias sums, and ∂x if wanted.
fn trunk_backward_rows<F: Float>(
    top: Array2<F>,
    ys: &[ArrayView2<F>],
    wts: &[Array2<F>],
    act: Activation,
    want_dx: bool,
) -> Backward<F, Array2<F>> {
    let (n, depth) = (top.nrows(), ys.len());
    let mut dz = fresh::<F>(n, ys[..depth - 1].iter().map(|y| y.ncols()));
    dz.push(top);
    let mut dx = want_dx.then(|| fresh_one::<F>(n, wts[0].ncols()));
    let dz_rows: Vec<Rows<F>> = dz.iter_mut().map(|d| Rows(d.as_mut_ptr(), d.ncols())).collect();
    let dx_rows = dx.as_mut().map(|d| Rows(d.as_mut_ptr(), d.ncols()));
    let parallel = n * ys[depth - 1].ncols() >= PAR_MIN;
    let sums = for_blocks(n, BACKWARD_ROWS, parallel, |r0, rows| {
        let mut block_sums = vec![Array1::zeros(0); depth];
        for l in (0..depth).rev() {
            // SAFETY: this task alone touches rows r0.. of every ∂z and of ∂x.
            let mut g = unsafe { dz_rows[l].block_mut(r0, rows) };
            mask(&mut g, ys[l].slice(s![r0..r0 + rows, ..]), act);
            block_sums[l] = g.sum_axis(Axis(0));
            let below = if l > 0 { Some(dz_rows[l - 1]) } else { dx_rows };
            if let Some(below) = below {
                gemm_serial(F::one(), g.view(), wts[l].view(), F::zero(), &mut unsafe { below.block_mut(r0, rows) });
            }
        }
        block_sums
    });
    (dz, sums, dx)
}

/// Whether every layer's `∂W = y_{l−1}ᵀ·∂z_l` over `n` rows is summed by
/// [`gemm`](super::matmul::gemm) in chunks of [`K_CHUNK`] rows, each chunk
/// through the thin kernel's spans of [`SPAN`] rows. Then the block pass can
/// take ∂W's spans itself, while a block's rows are in cache, in the same
/// order: the same bits without a second pass over ∂z and y.
fn spans_in_block_pass<F: Float>(n: usize, ws: &[ArrayView2<F>]) -> bool {
    std::any::TypeId::of::<F>() == std::any::TypeId::of::<f32>()
        && ws.iter().all(|w| {
            crate::gemm_thin::eligible(w.nrows(), w.ncols(), n, 1.0, 1, 1, 1) && k_chunked(w.nrows(), w.ncols(), n)
        })
}

/// One chunk's results in [`trunk_backward_chunked`]: each layer's ∂W over
/// the chunk (if wanted), and each block's bias sums.
type ChunkGrads<F> = (Vec<Option<Array2<F>>>, BlockSums<F>);

/// The backward pass with ∂W in it (when [`spans_in_block_pass`]): one task
/// a chunk of [`K_CHUNK`] rows, its blocks in order. In a block, layer by
/// layer from the top: the mask, the bias sums, ∂W's spans (the chunk's
/// first span starts its sum, each later one is added, as `gemm` does), and
/// ∂y of the layer below into a scratch block. Returns ∂W (the chunks'
/// sums added in order), the blocks' bias sums, and ∂x if wanted.
fn trunk_backward_chunked<F: Float>(
    mut top: Array2<F>,
    x: ArrayView2<F>,
    ys: &[ArrayView2<F>],
    wts: &[Array2<F>],
    act: Activation,
    want: (bool, &[bool]),
) -> Backward<F, Option<Array2<F>>> {
    let (n, depth) = (top.nrows(), ys.len());
    let mut dx = want.0.then(|| fresh_one::<F>(n, wts[0].ncols()));
    let (top_rows, dx_rows) =
        (Rows(top.as_mut_ptr(), top.ncols()), dx.as_mut().map(|d| Rows(d.as_mut_ptr(), d.ncols())));
    let chunk = |c0: usize| -> ChunkGrads<F> {
        let mut below_grads = fresh::<F>(BACKWARD_ROWS, ys[..depth - 1].iter().map(|y| y.ncols()));
        let mut parts: Vec<Array2<F>> = wts.iter().map(|wt| Array2::zeros((wt.ncols(), wt.nrows()))).collect();
        let mut dws: Vec<Option<Array2<F>>> = vec![None; depth];
        let mut sums = Vec::new();
        for r0 in (c0..n.min(c0 + K_CHUNK)).step_by(BACKWARD_ROWS) {
            let rows = BACKWARD_ROWS.min(n - r0);
            let mut block_sums = vec![Array1::zeros(0); depth];
            for l in (0..depth).rev() {
                let (lower, upper) = below_grads.split_at_mut(l);
                // SAFETY: this task alone touches rows r0.. of ∂y_L and of ∂x.
                let mut g = match upper.first_mut() {
                    Some(buf) if l < depth - 1 => buf.slice_mut(s![..rows, ..]),
                    _ => unsafe { top_rows.block_mut(r0, rows) },
                };
                mask(&mut g, ys[l].slice(s![r0..r0 + rows, ..]), act);
                block_sums[l] = g.sum_axis(Axis(0));
                let input = if l == 0 { x } else { ys[l - 1] }.slice_move(s![r0..r0 + rows, ..]);
                if want.1[l] {
                    for s0 in (0..rows).step_by(SPAN) {
                        let span = s![s0..rows.min(s0 + SPAN), ..];
                        let (a, b) = (input.slice(span).reversed_axes(), g.slice(span));
                        match &mut dws[l] {
                            Some(dw) => {
                                gemm_serial(F::one(), a, b, F::zero(), &mut parts[l].view_mut());
                                *dw += &parts[l];
                            }
                            None => dws[l] = Some(matmul_serial(a, b)),
                        }
                    }
                }
                let below = match lower.last_mut() {
                    Some(buf) => Some(buf.slice_mut(s![..rows, ..])),
                    None => dx_rows.map(|d| unsafe { d.block_mut(r0, rows) }),
                };
                if let Some(mut below) = below {
                    gemm_serial(F::one(), g.view(), wts[l].view(), F::zero(), &mut below);
                }
            }
            sums.push(block_sums);
        }
        (dws, sums)
    };
    let chunks: Vec<ChunkGrads<F>> = (0..n.div_ceil(K_CHUNK)).into_par_iter().map(|j| chunk(j * K_CHUNK)).collect();
    let mut dws: Vec<Option<Array2<F>>> = vec![None; depth];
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

/// `A·B` into a new array on the calling thread.
fn matmul_serial<F: Float>(a: ArrayView2<F>, b: ArrayView2<F>) -> Array2<F> {
    let mut c = fresh_one::<F>(a.nrows(), b.ncols());
    gemm_serial(F::one(), a, b, F::zero(), &mut c.view_mut());
    c
}

impl<F: Float> Tape<F> {
    /// The fused trunk: `layers` = `[(W₁, b₁), …]`, each layer
    /// `y_l = act(y_{l−1}·W_l + b_l)` from `y_0 = x` `(n, in)`; returns y_L.
    /// The same values and gradients, bit for bit, as the chain of
    /// [`Tape::linear`] nodes, which it records instead when a layer is wider
    /// than the thin products' [`crate::gemm_thin::MAX_N`] (those products go
    /// through one matrixmultiply call over all rows, which would pack W once
    /// a block here) or when there is one layer.
    #[track_caller]
    pub fn mlp(&mut self, x: Var, layers: &[(Var, Var)], act: Activation) -> Var {
        let thin = |v: Var| self.shape(v).iter().all(|&d| d <= crate::gemm_thin::MAX_N);
        if layers.len() < 2 || !layers.iter().all(|&(w, _)| thin(w)) {
            return layers.iter().fold(x, |h, &(w, b)| self.linear(h, w, b, act));
        }
        let mut width = as2("mlp", self.value(x)).ncols();
        for (i, &(w, b)) in layers.iter().enumerate() {
            let (ws, bs) = (self.shape(w), self.shape(b));
            assert!(
                ws.len() == 2 && ws[0] == width && bs == [ws[1]],
                "mlp: layer {i}: W {ws:?} and b {bs:?} do not follow an input of width {width}"
            );
            width = ws[1];
        }
        let mut ys = {
            let xv = as2("mlp", self.value(x));
            let views: Vec<(ArrayView2<F>, &[F])> = layers
                .iter()
                .map(|&(w, b)| {
                    let bias = self.value(b).view().into_dimensionality::<Ix1>().expect("1-D");
                    (as2("mlp", self.value(w)), bias.to_slice().expect("a parameter is contiguous"))
                })
                .collect();
            trunk_forward(xv, &views, act)
        };
        let out = ys.pop().expect("two layers or more").into_dyn();
        let inputs: Vec<Var> = std::iter::once(x).chain(layers.iter().flat_map(|&(w, b)| [w, b])).collect();
        let v = self.push("mlp", out, &inputs, move |c| trunk_grads(c, &ys, act));
        self.with_graph_rule(v, move |t, c| {
            t.grad_of_composed(c, |t, v| (1..v.len()).step_by(2).fold(v[0], |h, i| t.linear(h, v[i], v[i + 1], act)))
        })
    }
}

/// The gradients of every input of [`Tape::mlp`]: `[∂x, ∂W₁, ∂b₁, …]`.
fn trunk_grads<F: Float>(
    c: crate::BackwardCtx<'_, F>,
    hidden: &[Array2<F>],
    act: Activation,
) -> Vec<Option<ArrayD<F>>> {
    let x = as2("mlp", c.inputs[0]);
    let ws: Vec<ArrayView2<F>> = (1..c.inputs.len()).step_by(2).map(|i| as2("mlp", c.inputs[i])).collect();
    let mut ys: Vec<ArrayView2<F>> = hidden.iter().map(|y| y.view()).collect();
    ys.push(as2("mlp", c.output));
    // Wᵀ with contiguous rows, once a layer, as `linear` takes it.
    let wts: Vec<Array2<F>> = ws.iter().map(|w| w.t().as_standard_layout().into_owned()).collect();
    let mut top = c.grad.into_dimensionality::<Ix2>().expect("2-D");
    if !top.is_standard_layout() {
        top = top.as_standard_layout().into_owned();
    }
    let want_dw: Vec<bool> = (0..ws.len()).map(|l| c.needs_grad[1 + 2 * l]).collect();
    let (dws, sums, dx) = if spans_in_block_pass(top.nrows(), &ws) {
        trunk_backward_chunked(top, x, &ys, &wts, act, (c.needs_grad[0], &want_dw))
    } else {
        let (dz, sums, dx) = trunk_backward_rows(top, &ys, &wts, act, c.needs_grad[0]);
        let dws = (0..ws.len())
            .into_par_iter()
            .map(|l| want_dw[l].then(|| matmul2(if l == 0 { x } else { ys[l - 1] }.t(), dz[l].view())))
            .collect();
        (dws, sums, dx)
    };
    let layer_grads: Vec<[Option<ArrayD<F>>; 2]> = dws
        .into_iter()
        .enumerate()
        .map(|(l, dw)| {
            let dw = dw.map(|d| d.into_dyn());
            let db = c.needs_grad[2 + 2 * l].then(|| {
                let mut db = Array1::zeros(ws[l].ncols());
                for block in &sums {
                    db += &block[l];
                }
                db.into_dyn()
            });
            [dw, db]
        })
        .collect();
    std::iter::once(dx.map(|d| d.into_dyn())).chain(layer_grads.into_iter().flatten()).collect()
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<crate::check::suite::Case> {
    use crate::check::suite::{u, Case};
    use crate::check::uniform_away_from;
    let inputs = vec![
        u(&[6, 4], 70),
        u(&[4, 5], 71),
        uniform_away_from(&[5], -0.5, 0.5, &[0.0], 0.05, 72),
        u(&[5, 3], 73),
        uniform_away_from(&[3], -0.5, 0.5, &[0.0], 0.05, 74),
    ];
    vec![Case::new("mlp (2 relu layers, fused)", inputs, |t, v| {
        t.mlp(v[0], &[(v[1], v[2]), (v[3], v[4])], Activation::Relu)
    })]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{hvpcheck, uniform};
    use ndarray::IxDyn;

    /// The output and every gradient of `mlp` (fused, or the chain of
    /// `linear` nodes) for x `(n, widths[0])` through `widths[1..]`.
    fn run<F: Float>(n: usize, widths: &[usize], act: Activation, fused: bool, seed: u64) -> Vec<ArrayD<F>> {
        let cast = |a: ArrayD<f64>| a.mapv(F::c);
        let mut t = Tape::<F>::new();
        // Odd seeds make x a constant, so that no ∂x is asked for.
        let x = cast(uniform(&[n, widths[0]], -1.0, 1.0, seed));
        let x = if seed % 2 == 1 { t.constant(x) } else { t.leaf(x) };
        let layers: Vec<(Var, Var)> = widths
            .windows(2)
            .enumerate()
            .map(|(i, io)| {
                let w = cast(uniform(&[io[0], io[1]], -0.4, 0.4, seed + 1 + i as u64));
                let b = cast(uniform(&[io[1]], -0.1, 0.1, seed + 50 + i as u64));
                (t.leaf(w), t.leaf(b))
            })
            .collect();
        let y = if fused { t.mlp(x, &layers, act) } else { layers.iter().fold(x, |h, &(w, b)| t.linear(h, w, b, act)) };
        let cot = cast(uniform(&[n, *widths.last().unwrap()], -1.0, 1.0, seed + 99));
        let mut out = vec![t.value(y).clone()];
        let g = t.backward_with(y, cot);
        out.extend(g.get(x).cloned());
        for (w, b) in layers {
            out.extend([g.get(w).unwrap().clone(), g.get(b).unwrap().clone()]);
        }
        out
    }

    fn same_bits<F: Float>(a: &[ArrayD<F>], b: &[ArrayD<F>], what: &str) {
        assert_eq!(a.len(), b.len());
        for (i, (a, b)) in a.iter().zip(b).enumerate() {
            assert_eq!(a.shape(), b.shape(), "{what}: value {i}");
            let differ =
                a.iter().zip(b).filter(|(p, q)| p.to_f64().unwrap().to_bits() != q.to_f64().unwrap().to_bits());
            assert_eq!(
                differ.count(),
                0,
                "{what}: value {i} (0 = output, then ∂x if asked for, then ∂W and ∂b of each layer)"
            );
        }
    }

    /// The fused trunk is the chain of `linear` nodes bit for bit: f32 (the
    /// thin kernels where the CPU has them) and f64, with partial blocks,
    /// with blocks in parallel, with ∂W over long batches in chunks of k
    /// (n > 32,768: ∂W then summed in the block pass), with and without ∂x,
    /// for every activation.
    #[test]
    fn fused_trunk_gives_the_bits_of_the_linear_chain() {
        let cases = [
            (300, vec![5, 7, 3], Activation::Relu),
            (5000, vec![51, 64, 64, 64], Activation::Relu),
            (5000, vec![63, 128, 96, 128], Activation::LeakyRelu(0.2)),
            (2100, vec![64, 32, 16], Activation::Sigmoid),
            (2100, vec![8, 16, 16], Activation::Identity),
            (40_000, vec![51, 64, 64], Activation::Relu),
            (70_000, vec![63, 128, 96, 128], Activation::LeakyRelu(0.2)),
        ];
        for (k, (n, widths, act)) in cases.into_iter().enumerate() {
            let seed = 200 + 11 * k as u64;
            let what = format!("n {n}, widths {widths:?}, {act:?}");
            same_bits(&run::<f32>(n, &widths, act, true, seed), &run::<f32>(n, &widths, act, false, seed), &what);
            if n <= 5000 {
                same_bits(&run::<f64>(n, &widths, act, true, seed), &run::<f64>(n, &widths, act, false, seed), &what);
            }
        }
    }

    /// A layer wider than the thin products, or a single layer, is recorded
    /// as the chain itself.
    #[test]
    fn wide_or_single_layers_fall_back_to_the_chain() {
        let mut t = Tape::<f64>::new();
        let x = t.leaf(uniform(&[4, 3], -1.0, 1.0, 1));
        let w1 = t.leaf(uniform(&[3, 200], -1.0, 1.0, 2));
        let b1 = t.leaf(ArrayD::zeros(IxDyn(&[200])));
        let w2 = t.leaf(uniform(&[200, 2], -1.0, 1.0, 3));
        let b2 = t.leaf(ArrayD::zeros(IxDyn(&[2])));
        let y = t.mlp(x, &[(w1, b1), (w2, b2)], Activation::Relu);
        assert_eq!(t.op_name(y), "linear");
        let y = t.mlp(x, &[(w1, b1)], Activation::Relu);
        assert_eq!(t.op_name(y), "linear");
        let w1 = t.leaf(uniform(&[3, 8], -1.0, 1.0, 4));
        let b1 = t.leaf(ArrayD::zeros(IxDyn(&[8])));
        let w2 = t.leaf(uniform(&[8, 2], -1.0, 1.0, 5));
        let y = t.mlp(x, &[(w1, b1), (w2, b2)], Activation::Relu);
        assert_eq!(t.op_name(y), "mlp");
    }

    /// Shapes that do not chain are named in the panic.
    #[test]
    #[should_panic(expected = "mlp: layer 1")]
    fn mismatched_layers_are_named() {
        let mut t = Tape::<f64>::new();
        let x = t.leaf(uniform(&[4, 3], -1.0, 1.0, 1));
        let (w1, b1) = (t.leaf(uniform(&[3, 8], -1.0, 1.0, 2)), t.leaf(ArrayD::zeros(IxDyn(&[8]))));
        let (w2, b2) = (t.leaf(uniform(&[7, 2], -1.0, 1.0, 3)), t.leaf(ArrayD::zeros(IxDyn(&[2]))));
        t.mlp(x, &[(w1, b1), (w2, b2)], Activation::Relu);
    }

    /// Second order goes through the composed chain: Hessian–vector
    /// products against central differences of the gradient.
    #[test]
    fn hessian_vector_products_of_the_fused_trunk() {
        let inputs = [uniform(&[5, 3], -1.0, 1.0, 1), uniform(&[3, 4], -1.0, 1.0, 2), uniform(&[4], -0.3, 0.3, 3)];
        let (w2, b2) = (uniform(&[4, 2], -1.0, 1.0, 4), uniform(&[2], -0.3, 0.3, 5));
        let r = hvpcheck(
            move |t, v| {
                let (w2, b2) = (t.leaf(w2.clone()), t.leaf(b2.clone()));
                t.mlp(v[0], &[(v[1], v[2]), (w2, b2)], Activation::Sigmoid)
            },
            &inputs,
            &Default::default(),
        )
        .expect("the composed chain has second-order rules");
        assert!(r.passed(), "{r:?}");
    }
}

//! The fused trunk `h = act(…act(act(x·W₁ + b₁)·W₂ + b₂)…·W_L + b_L)`: a
//! stack of thin dense layers of one activation as one node, a block of
//! rows at a time through every layer, so that a block's activations pass
//! from layer to layer in cache instead of through memory; and, with
//! heads, the dense layers that read h, `o_j = act_j(h·V_j + c_j)`, side by
//! side in the node's output `[o_1 | o_2 | …]`.
//!
//! Forward, per block of [`FORWARD_ROWS`](super::linear) rows:
//! `y_l = act(y_{l−1}·W_l + b_l)` (`y_0 = x`), each kept for the backward,
//! then the heads from `y_L` while it is in cache. Backward, per block of
//! [`BACKWARD_ROWS`](super::linear) rows: the heads' `∂z_j = ∂o_j ⊙ act_j′(o_j)`
//! and their sum `∂y_L = Σ_j ∂z_j·V_jᵀ`; then from the top,
//! `∂z_l = ∂y_l ⊙ act′(y_l)`, the block's `Σ ∂z_l`, and
//! `∂y_{l−1} = ∂z_l·W_lᵀ`, which is the next layer's ∂y while still in
//! cache; `∂W_l = y_{l−1}ᵀ·∂z_l` (and `∂V_j = y_Lᵀ·∂z_j`) over all rows are
//! the products [`Tape::linear`] takes, summed inside the block pass where
//! their order allows (`passes.rs`, `chunked.rs`). There, a block whose rows
//! mostly carry no gradient (a NeRF field's samples of zero density) runs
//! on the other rows only, with the same bits (`live.rs`).
//!
//! Each value goes through the same kernels, blocks and order of sums as
//! in the chain of [`Tape::linear`] nodes it replaces (and, with heads, a
//! `linear` node a head and a [`Tape::concat`]), so the output and every
//! gradient are bit for bit the chain's (tested, f32 and f64): the chain
//! is the oracle, and the source of the second derivatives.
//!
//! Why the heads: a head's product is tiny (64 → 1 or 3), but as its own
//! node it reads h (16.8 MB at 65,536 rows) in its forward and again for
//! ∂V, writes its ∂h, and the tape adds the heads' ∂h in one more pass. In
//! the `fast` fit step those passes cost as much as a 64-wide layer.

mod chunked;
mod live;
mod passes;
#[cfg(test)]
mod tests;

use super::linear::Activation;
use super::matmul::as2;
use crate::{Float, Tape, Var};
use ndarray::{Array1, ArrayD, ArrayView2, Ix1, Ix2};
use passes::{Dense, HeadsBack, Top, Trunk};

/// A head on the trunk's output: `act(h·w + b)`, w `(width_L, out)`.
#[derive(Clone, Copy, Debug)]
pub struct Head {
    pub w: Var,
    pub b: Var,
    pub act: Activation,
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
        self.trunk(x, layers, act, &[])
    }

    /// The fused trunk and its heads: `[o_1 | o_2 | …]` `(n, Σ out_j)`, each
    /// `o_j = act_j(y_L·w_j + b_j)` with y_L as [`Tape::mlp`] gives it. The
    /// same bits as `concat([linear(y_L, w_j, b_j, act_j)…], 1)`, which it
    /// records instead when a layer or head is wider than
    /// [`crate::gemm_thin::MAX_N`].
    #[track_caller]
    pub fn mlp_heads(&mut self, x: Var, layers: &[(Var, Var)], act: Activation, heads: &[Head]) -> Var {
        assert!(!heads.is_empty(), "mlp_heads: no heads (use mlp)");
        self.trunk(x, layers, act, heads)
    }

    #[track_caller]
    fn trunk(&mut self, x: Var, layers: &[(Var, Var)], act: Activation, heads: &[Head]) -> Var {
        let thin = |v: Var| self.shape(v).iter().all(|&d| d <= crate::gemm_thin::MAX_N);
        let all_thin = layers.iter().all(|&(w, _)| thin(w)) && heads.iter().all(|h| thin(h.w));
        let fused = !layers.is_empty() && all_thin && (layers.len() >= 2 || !heads.is_empty());
        if !fused {
            return composed(self, x, layers, act, heads);
        }
        check_shapes(self, x, layers, heads);
        let (mut ys, out) = {
            let dense = |w: Var, b: Var, act: Activation| {
                let bias = self.value(b).view().into_dimensionality::<Ix1>().expect("1-D");
                Dense { w: as2("mlp", self.value(w)), bias: bias.to_slice().expect("a parameter is contiguous"), act }
            };
            let trunk: Vec<Dense<F>> = layers.iter().map(|&(w, b)| dense(w, b, act)).collect();
            let tops: Vec<Dense<F>> = heads.iter().map(|h| dense(h.w, h.b, h.act)).collect();
            passes::forward(as2("mlp", self.value(x)), &trunk, &tops)
        };
        // The node's value: the heads' outputs, or y_L (then not kept twice).
        let out = match out {
            Some(o) => o,
            None => ys.pop().expect("two layers or more"),
        };
        let acts: Vec<Activation> = heads.iter().map(|h| h.act).collect();
        let inputs: Vec<Var> = std::iter::once(x)
            .chain(layers.iter().flat_map(|&(w, b)| [w, b]))
            .chain(heads.iter().flat_map(|h| [h.w, h.b]))
            .collect();
        let depth = layers.len();
        let v = self.push("mlp", out.into_dyn(), &inputs, move |c| trunk_grads(c, &ys, act, depth, &acts));
        let heads = heads.to_vec();
        self.with_graph_rule(v, move |t, c| {
            t.grad_of_composed(c, |t, v| {
                let layers: Vec<(Var, Var)> = (0..depth).map(|l| (v[1 + 2 * l], v[2 + 2 * l])).collect();
                let heads: Vec<Head> = heads
                    .iter()
                    .enumerate()
                    .map(|(j, h)| Head { w: v[1 + 2 * (depth + j)], b: v[2 + 2 * (depth + j)], act: h.act })
                    .collect();
                composed(t, v[0], &layers, act, &heads)
            })
        })
    }
}

/// The oracle: the chain of `linear` nodes, and each head as a `linear`
/// node on its output, side by side.
fn composed<F: Float>(t: &mut Tape<F>, x: Var, layers: &[(Var, Var)], act: Activation, heads: &[Head]) -> Var {
    let h = layers.iter().fold(x, |h, &(w, b)| t.linear(h, w, b, act));
    match heads {
        [] => h,
        [one] => t.linear(h, one.w, one.b, one.act),
        _ => {
            let outs: Vec<Var> = heads.iter().map(|o| t.linear(h, o.w, o.b, o.act)).collect();
            t.concat(&outs, 1)
        }
    }
}

/// Every W must follow its input's width and every b match its W.
#[track_caller]
fn check_shapes<F: Float>(t: &Tape<F>, x: Var, layers: &[(Var, Var)], heads: &[Head]) {
    let mut width = as2("mlp", t.value(x)).ncols();
    let dense = layers.iter().map(|&(w, b)| (w, b)).chain(heads.iter().map(|h| (h.w, h.b)));
    for (i, (w, b)) in dense.enumerate() {
        let (ws, bs) = (t.shape(w), t.shape(b));
        let what = if i < layers.len() { format!("layer {i}") } else { format!("head {}", i - layers.len()) };
        assert!(
            ws.len() == 2 && ws[0] == width && bs == [ws[1]],
            "mlp: {what}: W {ws:?} and b {bs:?} do not follow an input of width {width}"
        );
        if i < layers.len() {
            width = ws[1];
        }
    }
}

/// The gradients of every input of the node: `[∂x, ∂W₁, ∂b₁, …, ∂w_h1, ∂b_h1, …]`.
fn trunk_grads<F: Float>(
    c: crate::BackwardCtx<'_, F>,
    hidden: &[ndarray::Array2<F>],
    act: Activation,
    depth: usize,
    head_acts: &[Activation],
) -> Vec<Option<ArrayD<F>>> {
    let ws: Vec<ArrayView2<F>> = (1..c.inputs.len()).step_by(2).map(|i| as2("mlp", c.inputs[i])).collect();
    let mut ys: Vec<ArrayView2<F>> = hidden.iter().map(|y| y.view()).collect();
    let mut grad = c.grad.into_dimensionality::<Ix2>().expect("2-D");
    if !grad.is_standard_layout() {
        grad = grad.as_standard_layout().into_owned();
    }
    // Wᵀ with contiguous rows, once a layer, as `linear` takes it.
    let transposed = |w: &ArrayView2<F>| w.t().as_standard_layout().into_owned();
    let top = if head_acts.is_empty() {
        ys.push(as2("mlp", c.output));
        Top::Given(grad)
    } else {
        let mut col = 0;
        let heads = ws[depth..]
            .iter()
            .zip(head_acts)
            .map(|(w, &a)| {
                col += w.ncols();
                (transposed(w), a, col - w.ncols())
            })
            .collect();
        Top::Heads(HeadsBack { grad: grad.view(), out: as2("mlp", c.output), heads })
    };
    let trunk = Trunk { x: as2("mlp", c.inputs[0]), ys, wts: ws[..depth].iter().map(transposed).collect(), act };
    let want_dw: Vec<bool> = (0..ws.len()).map(|l| c.needs_grad[1 + 2 * l]).collect();
    let shapes: Vec<(usize, usize)> = ws.iter().map(|w| w.dim()).collect();
    let (dws, sums, dx) = if chunked::spans_in_block_pass::<F>(trunk.x.nrows(), &shapes) {
        chunked::backward_chunked(top, &trunk, c.needs_grad[0], &want_dw)
    } else {
        passes::backward_rows(top, &trunk, c.needs_grad[0], &want_dw)
    };
    let dense_grads: Vec<[Option<ArrayD<F>>; 2]> = dws
        .into_iter()
        .enumerate()
        .map(|(l, dw)| {
            let db = c.needs_grad[2 + 2 * l].then(|| {
                let mut db = Array1::zeros(ws[l].ncols());
                for block in &sums {
                    db += &block[l];
                }
                db.into_dyn()
            });
            [dw.map(|d| d.into_dyn()), db]
        })
        .collect();
    std::iter::once(dx.map(|d| d.into_dyn())).chain(dense_grads.into_iter().flatten()).collect()
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<crate::check::suite::Case> {
    use crate::check::suite::{u, Case};
    use crate::check::uniform_away_from;
    let away = |n: usize, seed: u64| uniform_away_from(&[n], -0.5, 0.5, &[0.0], 0.05, seed);
    let trunk = vec![u(&[6, 4], 70), u(&[4, 5], 71), away(5, 72), u(&[5, 3], 73), away(3, 74)];
    let mut with_heads = trunk.clone();
    with_heads.extend([u(&[3, 1], 75), away(1, 76), u(&[3, 2], 77), away(2, 78)]);
    let head = |v: &[Var], i: usize, act| Head { w: v[i], b: v[i + 1], act };
    vec![
        Case::new("mlp (2 relu layers, fused)", trunk, |t, v| {
            t.mlp(v[0], &[(v[1], v[2]), (v[3], v[4])], Activation::Relu)
        }),
        Case::new("mlp_heads (identity 1, sigmoid 2)", with_heads, move |t, v| {
            let heads = [head(v, 5, Activation::Identity), head(v, 7, Activation::Sigmoid)];
            t.mlp_heads(v[0], &[(v[1], v[2]), (v[3], v[4])], Activation::Relu, &heads)
        }),
    ]
}

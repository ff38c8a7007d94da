//! A dense layer on a concatenation, without forming it:
//! `y = act([x₁ | x₂ | …]·W + b) = act(Σᵢ xᵢ·Wᵢ + b)`, Wᵢ the rows of W
//! that meet xᵢ's columns. The NeRF trunk's skip layer reads `[h | γ(x)]`
//! (JaxNeRF), and its view layer `[bottleneck | γ(d)]`.
//!
//! Why: in the `paper` fit step, `concat` copied each of them (196,608
//! rows × 319 floats, 250 MB, for the fine field alone), and its backward
//! copied ∂h out of ∂[h | γ(x)] again; `linear`'s ∂x also took the 63
//! columns of γ(x)'s gradient, which nothing reads.
//!
//! The same bits as `linear(concat(x₁, x₂, …), W, b)`: the gemm paths
//! sum each element over each block of [`KC`] rows of W from zero and
//! add the blocks onto C in order (`matmul::GEMM_KC`; matrixmultiply's
//! `betap`). When every part but the last is a multiple of [`KC`] wide, the
//! parts' products are those same blocks: `x₁·W₁` with β = 0, each next
//! one added with β = 1, the bias and activation on the last store. Each
//! element of ∂W and ∂x is its own chain whatever the other columns, as
//! long as its product takes the path the whole one would: a path may sum
//! differently (the thin one sums a long k by spans, and 37 rows of a
//! 63-column ∂x in other tiles). So ∂W is taken a part at a time, split as
//! the whole one would be (`matmul::gemm_as_rows_of`), and ∂x is one
//! product over W's rows up to the last part whose ∂x is wanted (only h's
//! in the field: γ(x) is a constant), split after. On AVX2 any ∂x over 256
//! columns or more is packed; on AVX-512 the wide thin path takes both W's
//! rows and part of them while `W` has at most 2¹⁸ elements (`wide.rs`),
//! as the field's do. Parts that end inside a k block would
//! regroup the sums, so those (and `kernels::Fast::SplitConcat` left out)
//! take the composed form, which is also the graph rule.

use super::linear::{linear_forward, mask_sums_and_input_grad, Activation};
use super::matmul::{as2, gemm_as_rows_of, GEMM_KC as KC};
use crate::check::suite::Case;
use crate::check::uniform;
use crate::{Float, Tape, Var};
use ndarray::{concatenate, s, Array2, ArrayView2, Axis, Ix1, Ix2};

/// Whether parts of these widths meet k blocks' edges: all but the last a
/// multiple of [`KC`].
fn on_k_blocks(widths: &[usize]) -> bool {
    widths.split_last().is_some_and(|(_, leading)| leading.iter().all(|w| w % KC == 0))
}

impl<F: Float> Tape<F> {
    /// `act([x₁ | x₂ | …]·W + b)` for 2-D parts of equal rows, W
    /// `(Σ colsᵢ, out)`, b `(out)`: the same value and gradients as
    /// `linear(concat(parts, 1), W, b, act)`, and the same bits.
    #[track_caller]
    pub fn linear_cat(&mut self, parts: &[Var], w: Var, b: Var, act: Activation) -> Var {
        let widths: Vec<usize> = parts.iter().map(|&p| as2("linear_cat", self.value(p)).ncols()).collect();
        let split = parts.len() > 1 && on_k_blocks(&widths) && crate::kernels::fast(crate::kernels::Fast::SplitConcat);
        if !split {
            let x = if parts.len() == 1 { parts[0] } else { self.concat(parts, 1) };
            return self.linear(x, w, b, act);
        }
        let (wv, bv) = (as2("linear_cat", self.value(w)), self.value(b));
        let rows = as2("linear_cat", self.value(parts[0])).nrows();
        assert!(
            parts.iter().all(|&p| self.shape(p)[0] == rows)
                && widths.iter().sum::<usize>() == wv.nrows()
                && bv.shape() == [wv.ncols()],
            "linear_cat: parts of widths {widths:?}, W {:?}, b {:?} do not agree",
            wv.shape(),
            bv.shape()
        );
        // W's row where each part starts, and where the last ends.
        let mut edges = vec![0];
        widths.iter().for_each(|w| edges.push(edges[edges.len() - 1] + w));
        let views: Vec<(ArrayView2<F>, ArrayView2<F>)> = parts
            .iter()
            .zip(edges.windows(2))
            .map(|(&p, e)| (as2("linear_cat", self.value(p)), wv.slice_move(s![e[0]..e[1], ..])))
            .collect();
        let bias = bv.view().into_dimensionality::<Ix1>().expect("1-D");
        let y = linear_forward(&views, bias.as_slice().expect("contiguous bias"), act);
        let inputs: Vec<Var> = parts.iter().copied().chain([w, b]).collect();
        let k = parts.len();
        let v = self.push("linear_cat", y.into_dyn(), &inputs, move |c| {
            let wv = as2("linear_cat", c.inputs[k]);
            let xs: Vec<ArrayView2<F>> = (0..k).map(|i| as2("linear_cat", c.inputs[i])).collect();
            // One ∂x product over W's rows up to the last part whose ∂x is
            // wanted (all of them: the concatenation's own product), split after.
            let end = (0..k).rev().find(|&i| c.needs_grad[i]).map_or(0, |i| edges[i + 1]);
            let wx = (end > 0).then(|| wv.slice_move(s![..end, ..]));
            let mut dz = c.grad.into_dimensionality::<Ix2>().expect("2-D");
            if !dz.is_standard_layout() {
                dz = dz.as_standard_layout().into_owned();
            }
            let y = as2("linear_cat", c.output);
            let (dx, dws, db) = if super::linear_live::applies::<F>(dz.nrows(), wv.nrows(), wv.ncols()) {
                super::linear_live::backward(
                    &mut dz,
                    y,
                    &xs,
                    wx,
                    act,
                    c.needs_grad[k],
                    super::linear_live::one_row_pass(),
                )
            } else {
                let (dx, db) = match wx {
                    Some(wx) => mask_sums_and_input_grad(&mut dz, y, wx, act, true),
                    None => mask_sums_and_input_grad(&mut dz, y, wv, act, false),
                };
                let dw = |x: &ArrayView2<F>| {
                    let mut d = Array2::zeros((x.ncols(), dz.ncols()));
                    gemm_as_rows_of(wv.nrows(), F::one(), x.t(), dz.view(), F::zero(), &mut d.view_mut());
                    d
                };
                (dx, c.needs_grad[k].then(|| xs.iter().map(dw).collect()), db)
            };
            let dw = dws.map(|d: Vec<_>| {
                let views: Vec<_> = d.iter().map(|d| d.view()).collect();
                concatenate(Axis(0), &views).expect("the parts' ∂W share W's columns").into_dyn()
            });
            let mut grads: Vec<_> = (0..k)
                .map(|i| {
                    let dx = dx.as_ref().filter(|_| c.needs_grad[i])?;
                    Some(if k == 1 || (edges[i], edges[i + 1]) == (0, end) {
                        dx.clone().into_dyn()
                    } else {
                        dx.slice(s![.., edges[i]..edges[i + 1]]).to_owned().into_dyn()
                    })
                })
                .collect();
            grads.extend([dw, c.needs_grad[k + 1].then(|| db.into_dyn())]);
            grads
        });
        self.with_graph_rule(v, move |t, c| {
            t.grad_of_composed(c, |t, v| {
                let x = t.concat(&v[..k], 1);
                t.linear(x, v[k], v[k + 1], act)
            })
        })
    }
}

/// This file's gradient-check case (`svrf gradcheck` and the suite run it):
/// the split node itself, its first part 256 wide. The bias keeps every
/// ReLU input away from its kink.
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    let (x, e) = (uniform(&[3, 256], -1.0, 1.0, 80), uniform(&[3, 2], -1.0, 1.0, 81));
    let (w, b) = (uniform(&[258, 2], -0.05, 0.05, 82), uniform(&[2], 0.8, 1.0, 83));
    vec![Case::new("linear_cat ([h, e] → 2, relu)", vec![x, e, w, b], |t, v| {
        t.linear_cat(&[v[0], v[1]], v[2], v[3], Activation::Relu)
    })]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, GradcheckOptions};

    /// linear_cat against concat + linear: the same bits in the value and
    /// in every gradient, in f32 and f64, for the `paper` field's two
    /// layers (the skip's [h | γ(x)] and the view branch's [b | γ(d)]), on
    /// a few rows and on enough rows for the wide backward's long-∂W and
    /// dead-row paths (a third of the rows with no gradient), with the last
    /// part a constant (γ(x) is) or not, and with three parts.
    #[test]
    fn the_split_layer_equals_concat_then_linear() {
        fn case<F: Float>(rows: usize, widths: &[usize], out: usize, act: Activation, seed: u64, last_constant: bool) {
            let inputs: Vec<_> =
                widths.iter().enumerate().map(|(i, &w)| uniform(&[rows, w], -1.0, 1.0, seed + i as u64)).collect();
            let k: usize = widths.iter().sum();
            let w = uniform(&[k, out], -0.15, 0.15, seed + 10);
            let b = uniform(&[out], -0.1, 0.1, seed + 11);
            let g =
                uniform(&[rows, out], -1.0, 1.0, seed + 12).mapv(|v| if (v * 1e4) as i64 % 3 == 0 { 0.0 } else { v });
            let run = |split: bool| {
                let mut t = Tape::<F>::new();
                let xs: Vec<Var> = inputs
                    .iter()
                    .enumerate()
                    .map(|(i, x)| match last_constant && i + 1 == inputs.len() {
                        true => t.constant(x.mapv(F::c)),
                        false => t.leaf(x.mapv(F::c)),
                    })
                    .collect();
                let (wv, bv) = (t.leaf(w.mapv(F::c)), t.leaf(b.mapv(F::c)));
                let y = if split {
                    t.linear_cat(&xs, wv, bv, act)
                } else {
                    let x = t.concat(&xs, 1);
                    t.linear(x, wv, bv, act)
                };
                assert_eq!(t.op_name(y), if split { "linear_cat" } else { "linear" });
                let mut out = vec![t.value(y).clone()];
                let gv = t.constant(g.mapv(F::c));
                let l = t.mul(y, gv);
                let l = t.sum(l);
                let grads = t.backward(l);
                out.extend(xs.iter().chain([&wv, &bv]).filter_map(|&v| grads.get(v).cloned()));
                assert_eq!(out.len(), xs.len() + 3 - usize::from(last_constant));
                out
            };
            let (split, composed) = (run(true), run(false));
            for (i, (a, b)) in split.iter().zip(&composed).enumerate() {
                let differ = a.iter().zip(b).filter(|(a, b)| a.f64().to_bits() != b.f64().to_bits()).count();
                assert_eq!(differ, 0, "{} rows of {widths:?} → {out}, {}: array {i}", rows, F::NAME);
            }
        }
        for rows in [37, 16_384, 40_000] {
            for last_constant in [true, false] {
                case::<f32>(rows, &[256, 63], 256, Activation::Relu, 1, last_constant);
                case::<f32>(rows, &[256, 27], 128, Activation::Relu, 2, last_constant);
            }
        }
        case::<f32>(3000, &[512, 256, 5], 130, Activation::Identity, 3, false);
        case::<f64>(300, &[256, 63], 256, Activation::Relu, 4, true);
    }

    /// Parts that end inside a k block take the composed form, and a
    /// gradient check of the split node (f64, central differences).
    #[test]
    fn uneven_parts_are_composed_and_the_split_node_is_gradient_checked() {
        let mut t = Tape::<f32>::new();
        let (a, b) = (
            t.leaf(uniform(&[4, 100], -1.0, 1.0, 1).mapv(|v| v as f32)),
            t.leaf(uniform(&[4, 3], -1.0, 1.0, 2).mapv(|v| v as f32)),
        );
        let (w, bias) = (
            t.leaf(uniform(&[103, 2], -1.0, 1.0, 3).mapv(|v| v as f32)),
            t.leaf(uniform(&[2], -1.0, 1.0, 4).mapv(|v| v as f32)),
        );
        let y = t.linear_cat(&[a, b], w, bias, Activation::Relu);
        assert_eq!(t.op_name(y), "linear");
        let x = [uniform(&[3, 256], -1.0, 1.0, 5), uniform(&[3, 2], -1.0, 1.0, 6)];
        let (w, b) = (uniform(&[258, 2], -0.2, 0.2, 7), uniform(&[2], 0.5, 0.9, 8));
        let r = gradcheck(
            |t, v| t.linear_cat(&[v[0], v[1]], v[2], v[3], Activation::Relu),
            &[x[0].clone(), x[1].clone(), w, b],
            &GradcheckOptions::default(),
        );
        assert!(r.passed(), "{r}");
    }
}

//! Bilinear sampling of a feature map at fixed image positions: the
//! pixel-aligned features of pixelNeRF (Yu et al. 2021, Sec. 4.1; PyTorch's
//! `grid_sample` with bilinear weights and `padding_mode="border"`).
//!
//! For a map `x` of shape `(C, H, W)` and P positions `(uₚ, vₚ)` in pixel
//! units of that map (x right, y down, pixel (i, j)'s centre at
//! (j + ½, i + ½)), let `sₚ = clamp(uₚ − ½, 0, W − 1)`, `tₚ = clamp(vₚ − ½, 0, H − 1)`,
//! `j₀ = ⌊s⌋`, `i₀ = ⌊t⌋`, `a = s − j₀`, `b = t − i₀`, and `j₁ = min(j₀ + 1, W − 1)`
//! (`i₁` likewise). Then
//!
//! `y[p, c] = (1−a)(1−b)·x[c,i₀,j₀] + a(1−b)·x[c,i₀,j₁] + (1−a)b·x[c,i₁,j₀] + ab·x[c,i₁,j₁]`.
//!
//! The map is linear in `x`, so `∂x[c,i,j] = Σₚ wₚ(i,j)·∂y[p,c]`, a scatter-add
//! of the same four weights. The positions are constants (they come from
//! the sample points and the input camera, which carry no gradient in svrf),
//! so no gradient flows to them.

use crate::check::suite::{u, Case};
use crate::{Float, Tape, Var};
use ndarray::Array2;
use rayon::prelude::*;

/// The four taps of one position: flat indices into an `H·W` plane and their weights.
#[derive(Clone, Copy, Debug)]
struct Taps {
    idx: [usize; 4],
    w: [f64; 4],
}

fn taps(u: f32, v: f32, h: usize, w: usize) -> Taps {
    let s = (u as f64 - 0.5).clamp(0.0, (w - 1) as f64);
    let t = (v as f64 - 0.5).clamp(0.0, (h - 1) as f64);
    let (j0, i0) = (s.floor() as usize, t.floor() as usize);
    let (j1, i1) = ((j0 + 1).min(w - 1), (i0 + 1).min(h - 1));
    let (a, b) = (s - j0 as f64, t - i0 as f64);
    Taps {
        idx: [i0 * w + j0, i0 * w + j1, i1 * w + j0, i1 * w + j1],
        w: [(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b],
    }
}

impl<F: Float> Tape<F> {
    /// Samples the `(C, H, W)` map `x` bilinearly at the `(P, 2)` pixel
    /// positions `uv` (see the module docs); returns `(P, C)`. Non-finite
    /// positions are clamped like any outside the map (NaN reads the corner).
    #[track_caller]
    pub fn bilinear_sample(&mut self, x: Var, uv: &Array2<f32>) -> Var {
        let shape = self.value(x).shape().to_vec();
        assert!(shape.len() == 3, "bilinear_sample: the map must be (C, H, W), got {shape:?}");
        assert!(uv.ncols() == 2, "bilinear_sample: positions must be (P, 2), got {:?}", uv.dim());
        let (c, h, w) = (shape[0], shape[1], shape[2]);
        assert!(h > 0 && w > 0, "bilinear_sample: empty map {shape:?}");
        let sanitize = |q: f32| if q.is_finite() { q } else { 0.0 };
        let taps: Vec<Taps> = uv.rows().into_iter().map(|r| taps(sanitize(r[0]), sanitize(r[1]), h, w)).collect();
        // Channels last, (H·W, C): each tap then reads and writes one contiguous row.
        let x_hwc =
            self.value(x).to_shape((c, h * w)).expect("contiguous (C, H, W)").t().as_standard_layout().into_owned();
        let mut y = Array2::<F>::zeros((taps.len(), c));
        let x_rows = x_hwc.as_slice().expect("standard layout");
        // One pass over each output row, the four taps summed in order from zero
        // (the same operations as four `scaled_add`s, without re-reading the row).
        y.as_slice_mut().expect("standard layout").par_chunks_mut(c).zip(&taps[..]).for_each(|(row, tp)| {
            let rows = tp.idx.map(|i| &x_rows[i * c..(i + 1) * c]);
            let w = tp.w.map(F::c);
            for (ch, out) in row.iter_mut().enumerate() {
                *out = F::zero() + w[0] * rows[0][ch] + w[1] * rows[1][ch] + w[2] * rows[2][ch] + w[3] * rows[3][ch];
            }
        });
        self.push("bilinear_sample", y.into_dyn(), &[x], move |ctx| {
            let g = ctx.grad.view().into_dimensionality::<ndarray::Ix2>().expect("(P, C) gradient");
            let g = g.as_standard_layout();
            let g = g.as_slice().expect("standard layout");
            let mut gx = Array2::<F>::zeros((h * w, c));
            // One block of channels per task: the scatter-adds of two tasks never
            // collide, and each task adds in the taps' order.
            let block = c.div_ceil(rayon::current_num_threads().max(1)).max(8);
            let blocks: Vec<std::ops::Range<usize>> = (0..c).step_by(block).map(|b| b..(b + block).min(c)).collect();
            let gx_flat = gx.as_slice_mut().expect("standard layout");
            let parts: Vec<Vec<F>> = blocks
                .par_iter()
                .map(|cols| {
                    let width = cols.len();
                    let mut part = vec![F::zero(); h * w * width];
                    for (tp, gp) in taps.iter().zip(g.chunks_exact(c)) {
                        let gp = &gp[cols.clone()];
                        for k in 0..4 {
                            let (wk, at) = (F::c(tp.w[k]), tp.idx[k] * width);
                            for (o, &gv) in part[at..at + width].iter_mut().zip(gp) {
                                *o += wk * gv;
                            }
                        }
                    }
                    part
                })
                .collect();
            for (cols, part) in blocks.iter().zip(&parts) {
                for (pixel, src) in part.chunks_exact(cols.len()).enumerate() {
                    gx_flat[pixel * c + cols.start..pixel * c + cols.end].copy_from_slice(src);
                }
            }
            let gx = gx.t().as_standard_layout().into_owned();
            vec![Some(gx.into_shape_with_order(ctx.inputs[0].shape()).expect("(C, H, W)").into_dyn())]
        })
    }
}

/// Positions inside, on the border and outside a 4×5 map (clamped), none on a pixel centre's grid line.
fn case_positions() -> Array2<f32> {
    ndarray::arr2(&[[0.7, 1.3], [2.9, 3.6], [4.8, 0.2], [-1.0, 2.2], [6.0, 5.0], [1.55, 2.45]])
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    vec![Case::new("bilinear_sample", vec![u(&[3, 4, 5], 61)], |t, v| t.bilinear_sample(v[0], &case_positions()))]
}

/// The composed oracle: the same sample as an explicit sum over every
/// pixel with its bilinear "hat" weight `max(0, 1 − |s − j|)·max(0, 1 − |t − i|)`.
#[cfg(test)]
fn sample_by_hat_weights(x: &ndarray::ArrayD<f64>, uv: &Array2<f32>) -> Array2<f64> {
    let (c, h, w) = (x.shape()[0], x.shape()[1], x.shape()[2]);
    Array2::from_shape_fn((uv.nrows(), c), |(p, ch)| {
        let s = (uv[[p, 0]] as f64 - 0.5).clamp(0.0, (w - 1) as f64);
        let t = (uv[[p, 1]] as f64 - 0.5).clamp(0.0, (h - 1) as f64);
        let mut acc = 0.0;
        for i in 0..h {
            for j in 0..w {
                let wt = (1.0 - (s - j as f64).abs()).max(0.0) * (1.0 - (t - i as f64).abs()).max(0.0);
                acc += wt * x[[ch, i, j]];
            }
        }
        acc
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, uniform, GradcheckOptions};

    #[test]
    fn matches_the_hat_weight_oracle_and_reads_pixel_centres_exactly() {
        let x = uniform(&[2, 4, 5], -1.0, 1.0, 3);
        let uv = case_positions();
        let mut t = Tape::<f64>::new();
        let xv = t.leaf(x.clone());
        let y = t.bilinear_sample(xv, &uv);
        let want = sample_by_hat_weights(&x, &uv);
        for (a, b) in t.value(y).iter().zip(want.iter()) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        // At a pixel centre the sample is that pixel.
        let centre = ndarray::arr2(&[[2.5f32, 1.5]]);
        let y = t.bilinear_sample(xv, &centre);
        assert_eq!(t.value(y)[[0, 1]], x[[1, 1, 2]]);
    }

    #[test]
    fn gradient_is_the_scatter_of_the_weights() {
        let x = uniform(&[3, 4, 5], -1.0, 1.0, 4);
        let r = gradcheck(|t, v| t.bilinear_sample(v[0], &case_positions()), &[x], &GradcheckOptions::default());
        assert!(r.passed(), "{r}");
    }

    #[test]
    fn non_finite_positions_do_not_poison_the_output() {
        let mut t = Tape::<f64>::new();
        let x = t.leaf(uniform(&[1, 2, 2], -1.0, 1.0, 5));
        let y = t.bilinear_sample(x, &ndarray::arr2(&[[f32::NAN, f32::INFINITY]]));
        assert!(t.value(y).iter().all(|v| v.is_finite()));
    }
}

//! 2-D convolution, NCHW, through im2col + one gemm for the whole batch.
//!
//! Forward (cross-correlation, as PyTorch):
//! `y[n,o,h,w] = b[o] + Σ_{c,i,j} W[o,c,i,j] · x[n,c, h·s−p+i, w·s−p+j]`,
//! with output size `OH = ⌊(H + 2p − kh)/s⌋ + 1`.
//! Written as `Y = Wm · cols`, `cols = im2col(x)` of shape
//! `[C·kh·kw, N·OH·OW]`, `Wm = W` reshaped to `[O, C·kh·kw]`.
//!
//! Backward: `∂Wm = ∂Y · colsᵀ`, `∂b = Σ_{n,h,w} ∂Y`,
//! `∂x = col2im(Wmᵀ · ∂Y)`. col2im is the overlap scatter-add and the exact
//! adjoint of im2col: ⟨im2col(x), c⟩ = ⟨x, col2im(c)⟩ (a proptest checks it).

use super::matmul::matmul2;
use crate::{Float, Tape, Var};
use ndarray::{Array2, ArrayD, Axis, Ix2, IxDyn};
use rayon::prelude::*;

/// The geometry of one conv2d: input `[N,C,H,W]`, kernel `kh×kw`, stride, padding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConvGeom {
    pub n: usize,
    pub c: usize,
    pub h: usize,
    pub w: usize,
    pub kh: usize,
    pub kw: usize,
    pub stride: usize,
    pub pad: usize,
}

impl ConvGeom {
    /// Output height `⌊(H + 2p − kh)/s⌋ + 1`.
    pub fn oh(&self) -> usize {
        (self.h + 2 * self.pad - self.kh) / self.stride + 1
    }
    /// Output width.
    pub fn ow(&self) -> usize {
        (self.w + 2 * self.pad - self.kw) / self.stride + 1
    }
    fn rows(&self) -> usize {
        self.c * self.kh * self.kw
    }
    fn cols(&self) -> usize {
        self.n * self.oh() * self.ow()
    }
    /// Input index for output (oh, ow) and kernel tap (i, j), if inside the image.
    #[inline]
    fn source(&self, oh: usize, ow: usize, i: usize, j: usize) -> Option<(usize, usize)> {
        let ih = (oh * self.stride + i) as isize - self.pad as isize;
        let iw = (ow * self.stride + j) as isize - self.pad as isize;
        (ih >= 0 && iw >= 0 && (ih as usize) < self.h && (iw as usize) < self.w).then(|| (ih as usize, iw as usize))
    }
}

/// Unfolds `x` (`[N,C,H,W]`, standard layout) into `[C·kh·kw, N·OH·OW]`.
pub fn im2col<F: Float>(x: &ArrayD<F>, g: ConvGeom) -> Array2<F> {
    let xs = x.as_standard_layout();
    let xs = xs.as_slice().expect("standard layout");
    let (oh, ow) = (g.oh(), g.ow());
    let mut cols = vec![F::zero(); g.rows() * g.cols()];
    cols.par_chunks_mut(g.cols()).enumerate().for_each(|(r, row)| {
        let (c, i, j) = (r / (g.kh * g.kw), (r / g.kw) % g.kh, r % g.kw);
        for n in 0..g.n {
            let img = &xs[(n * g.c + c) * g.h * g.w..][..g.h * g.w];
            let out = &mut row[n * oh * ow..][..oh * ow];
            for y in 0..oh {
                for x in 0..ow {
                    if let Some((ih, iw)) = g.source(y, x, i, j) {
                        out[y * ow + x] = img[ih * g.w + iw];
                    }
                }
            }
        }
    });
    Array2::from_shape_vec((g.rows(), g.cols()), cols).expect("sized")
}

/// Folds `[C·kh·kw, N·OH·OW]` back into `[N,C,H,W]`, adding overlaps: the
/// adjoint of [`im2col`].
pub fn col2im<F: Float>(cols: &Array2<F>, g: ConvGeom) -> ArrayD<F> {
    let cs = cols.as_standard_layout();
    let cs = cs.as_slice().expect("standard layout");
    let (oh, ow) = (g.oh(), g.ow());
    // Built as [C, N, H, W] so each channel is one contiguous parallel task.
    let mut out = vec![F::zero(); g.c * g.n * g.h * g.w];
    out.par_chunks_mut(g.n * g.h * g.w).enumerate().for_each(|(c, chan)| {
        for i in 0..g.kh {
            for j in 0..g.kw {
                let row = &cs[((c * g.kh + i) * g.kw + j) * g.cols()..][..g.cols()];
                for n in 0..g.n {
                    let img = &mut chan[n * g.h * g.w..][..g.h * g.w];
                    let src = &row[n * oh * ow..][..oh * ow];
                    for y in 0..oh {
                        for x in 0..ow {
                            if let Some((ih, iw)) = g.source(y, x, i, j) {
                                img[ih * g.w + iw] += src[y * ow + x];
                            }
                        }
                    }
                }
            }
        }
    });
    ArrayD::from_shape_vec(IxDyn(&[g.c, g.n, g.h, g.w]), out)
        .expect("sized")
        .permuted_axes(IxDyn(&[1, 0, 2, 3]))
        .as_standard_layout()
        .into_owned()
}

impl<F: Float> Tape<F> {
    /// `y = conv2d(x, W) + b`: x `[N,C,H,W]`, W `[O,C,kh,kw]`, b `[O]`.
    #[track_caller]
    pub fn conv2d(&mut self, x: Var, w: Var, b: Var, stride: usize, pad: usize) -> Var {
        let (xs, ws, bs) = (self.shape(x).to_vec(), self.shape(w).to_vec(), self.shape(b).to_vec());
        assert!(
            xs.len() == 4 && ws.len() == 4 && xs[1] == ws[1] && bs == [ws[0]] && stride > 0,
            "conv2d: shapes x {xs:?} (NCHW), W {ws:?} (OIHW), b {bs:?} do not agree"
        );
        let g = ConvGeom { n: xs[0], c: xs[1], h: xs[2], w: xs[3], kh: ws[2], kw: ws[3], stride, pad };
        assert!(
            xs[2] + 2 * pad >= ws[2] && xs[3] + 2 * pad >= ws[3],
            "conv2d: kernel {ws:?} larger than padded input {xs:?}"
        );
        let o = ws[0];
        let (oh, ow) = (g.oh(), g.ow());
        let cols = im2col(self.value(x), g);
        let wm = self.value(w).view().into_shape_with_order((o, g.rows())).expect("OIHW").to_owned();
        let ym = matmul2(wm.view(), cols.view()); // [O, N·OH·OW]
        let mut y = ym
            .into_shape_with_order((o, g.n, oh, ow))
            .expect("sized")
            .permuted_axes([1, 0, 2, 3])
            .as_standard_layout()
            .into_owned()
            .into_dyn();
        let bias = self.value(b).clone();
        for (oc, mut plane) in y.axis_iter_mut(Axis(1)).enumerate() {
            let bo = bias[[oc]];
            plane.mapv_inplace(|v| v + bo);
        }
        self.push("conv2d", y, &[x, w, b], move |c| {
            // ∂Y as [O, N·OH·OW].
            let gm = c
                .grad
                .view()
                .permuted_axes(IxDyn(&[1, 0, 2, 3]))
                .as_standard_layout()
                .into_owned()
                .into_shape_with_order((o, g.cols()))
                .expect("sized");
            let dw = c.needs_grad[1].then(|| {
                matmul2(gm.view(), cols.t()).into_shape_with_order(IxDyn(&[o, g.c, g.kh, g.kw])).expect("sized")
            });
            let db = c.needs_grad[2].then(|| gm.sum_axis(Axis(1)).into_dyn());
            let dx = c.needs_grad[0].then(|| {
                let wm = c.inputs[1].view().into_shape_with_order((o, g.rows())).expect("OIHW");
                let wm = wm.into_dimensionality::<Ix2>().expect("2-D");
                col2im(&matmul2(wm.t(), gm.view()), g)
            });
            vec![dx, dw, db]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, max_abs_diff, uniform, GradcheckOptions};

    /// Direct 7-loop convolution: the slow oracle.
    fn conv_naive(x: &ArrayD<f64>, w: &ArrayD<f64>, b: &ArrayD<f64>, s: usize, p: usize) -> ArrayD<f64> {
        let (n, c, h, wd) = (x.shape()[0], x.shape()[1], x.shape()[2], x.shape()[3]);
        let (o, kh, kw) = (w.shape()[0], w.shape()[2], w.shape()[3]);
        let g = ConvGeom { n, c, h, w: wd, kh, kw, stride: s, pad: p };
        let mut y = ArrayD::zeros(vec![n, o, g.oh(), g.ow()]);
        for ni in 0..n {
            for oi in 0..o {
                for yy in 0..g.oh() {
                    for xx in 0..g.ow() {
                        let mut acc = b[[oi]];
                        for ci in 0..c {
                            for i in 0..kh {
                                for j in 0..kw {
                                    if let Some((ih, iw)) = g.source(yy, xx, i, j) {
                                        acc += w[[oi, ci, i, j]] * x[[ni, ci, ih, iw]];
                                    }
                                }
                            }
                        }
                        y[[ni, oi, yy, xx]] = acc;
                    }
                }
            }
        }
        y
    }

    #[test]
    fn conv2d_matches_naive_loops() {
        for (s, p, k) in [(1, 0, 3), (2, 1, 4), (1, 1, 3), (2, 0, 2)] {
            let x = uniform(&[2, 3, 7, 6], -1.0, 1.0, 1);
            let w = uniform(&[4, 3, k, k], -1.0, 1.0, 2);
            let b = uniform(&[4], -1.0, 1.0, 3);
            let mut t = Tape::<f64>::new();
            let (xv, wv, bv) = (t.leaf(x.clone()), t.leaf(w.clone()), t.leaf(b.clone()));
            let y = t.conv2d(xv, wv, bv, s, p);
            assert!(max_abs_diff(t.value(y), &conv_naive(&x, &w, &b, s, p)) < 1e-12, "s={s} p={p} k={k}");
        }
    }

    #[test]
    fn gradcheck_conv2d() {
        for (s, p) in [(2, 1), (1, 0)] {
            let x = uniform(&[2, 2, 6, 6], -1.0, 1.0, 4);
            let w = uniform(&[3, 2, 4, 4], -1.0, 1.0, 5);
            let b = uniform(&[3], -1.0, 1.0, 6);
            let r = gradcheck(|t, v| t.conv2d(v[0], v[1], v[2], s, p), &[x, w, b], &GradcheckOptions::default());
            assert!(r.passed(), "s={s} p={p}: {r}");
        }
    }
}

//! 2-D convolution, NCHW, through im2col + one gemm for the whole batch.
//!
//! Forward (cross-correlation, as PyTorch):
//! `y[n,o,h,w] = b[o] + Σ_{c,i,j} W[o,c,i,j] · x[n,c, h·s−p+i, w·s−p+j]`,
//! with output size `OH = ⌊(H + 2p − kh)/s⌋ + 1`.
//! Written as `Y = Wm · cols` with `cols = im2col(x)` of shape
//! `[C·kh·kw, N·OH·OW]` and `Wm = W` reshaped to `[O, C·kh·kw]`. One gemm
//! for the batch packs the weights once (per-sample gemms would pack them N
//! times, which costs more than the small `[O, N, OH·OW] → [N, O, OH·OW]`
//! transpose of the output).
//!
//! Backward: `∂Wm = ∂Y · colsᵀ`, `∂b = Σ_{n,h,w} ∂Y`,
//! `∂x = col2im(Wmᵀ · ∂Y)`. col2im is the overlap scatter-add and the
//! exact adjoint of im2col: ⟨im2col(x), c⟩ = ⟨x, col2im(c)⟩ (a proptest
//! checks it).

use super::matmul::matmul2;
use super::{par_filled, par_written};
use crate::check::suite::{u, Case};
use crate::{Float, Tape, Var};
use ndarray::{Array2, ArrayD, ArrayView2, Axis, CowArray, Ix2, IxDyn};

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
    /// Rows of one sample's column matrix (C·kh·kw).
    pub fn rows(&self) -> usize {
        self.c * self.kh * self.kw
    }
    /// Output pixels of one sample (OH·OW).
    pub fn pixels(&self) -> usize {
        self.oh() * self.ow()
    }
    /// Input row for output row `y` and kernel row `i`, if inside the image.
    #[inline]
    fn src_row(&self, y: usize, i: usize) -> Option<usize> {
        let ih = (y * self.stride + i) as isize - self.pad as isize;
        (ih >= 0 && (ih as usize) < self.h).then_some(ih as usize)
    }
    /// Output columns x whose input column x·s − p + j lies inside the image.
    #[inline]
    fn valid_cols(&self, j: usize) -> std::ops::Range<usize> {
        let (s, p) = (self.stride as isize, self.pad as isize);
        let lo = ((p - j as isize).max(0) + s - 1) / s;
        let hi = ((self.w as isize + p - j as isize + s - 1) / s).clamp(0, self.ow() as isize);
        lo as usize..(hi as usize).max(lo as usize)
    }
    #[inline]
    fn src_col(&self, x: usize, j: usize) -> usize {
        x * self.stride + j - self.pad
    }
}

/// The padding's entry in the index tables below.
pub(super) const NONE: u32 = u32::MAX;

impl ConvGeom {
    /// Where each tap reads: entry `(i·kw + j)·OH·OW + y·OW + x` is the index
    /// in an `H×W` plane of the pixel that output (y, x) of tap (i, j) reads,
    /// or [`NONE`] in the padding. Worked out once a call, so the copies carry
    /// no index arithmetic: a row of W3's small maps is 4 to 16 pixels, where
    /// per-row loops spent more on their bounds than on the copy.
    fn tap_sources(&self) -> Vec<u32> {
        let (px, ow) = (self.pixels(), self.ow());
        assert!(self.h * self.w < NONE as usize, "conv2d: a {}×{} plane is too large to index", self.h, self.w);
        let mut sources = vec![NONE; self.kh * self.kw * px];
        for (tap, table) in sources.chunks_exact_mut(px).enumerate() {
            let (i, j) = (tap / self.kw, tap % self.kw);
            for y in 0..self.oh() {
                let Some(ih) = self.src_row(y, i) else { continue };
                for x in self.valid_cols(j) {
                    table[y * ow + x] = (ih * self.w + self.src_col(x, j)) as u32;
                }
            }
        }
        sources
    }

    /// The inverse of [`Self::tap_sources`], for [`col2im`]'s gather: entry
    /// `slot·H·W + q` is the `slot`-th column-matrix entry that reads pixel
    /// q of an `H×W` plane, in tap order, as `tap·ld + y·OW + x` past its
    /// channel's tap-0 row of its sample (`ld` the rows' stride), or [`NONE`]
    /// once q has no more. A pixel has at most ⌈kh/s⌉·⌈kw/s⌉ readers: 4
    /// slots for W3's 4×4 stride-2 kernels, of 16 taps.
    fn tap_sinks(&self, ld: usize) -> Vec<u32> {
        let (px, hw) = (self.pixels(), self.h * self.w);
        assert!(self.kh * self.kw * ld < i32::MAX as usize, "conv2d: {} columns are too many to index", ld);
        let slots = self.kh.div_ceil(self.stride) * self.kw.div_ceil(self.stride);
        let mut sinks = vec![NONE; slots * hw];
        let mut filled = vec![0; hw];
        for (k, &q) in self.tap_sources().iter().enumerate().filter(|(_, &q)| q != NONE) {
            let (tap, e, q) = (k / px, k % px, q as usize);
            sinks[filled[q] * hw + q] = (tap * ld + e) as u32;
            filled[q] += 1;
        }
        sinks
    }
}

/// Unfolds `x` (`[N,C,H,W]`) into `[C·kh·kw, N·OH·OW]` (rows in parallel):
/// row (c, i, j), sample n, is tap (i, j)'s gather from channel c of sample n.
pub fn im2col<F: Float>(x: &ArrayD<F>, g: ConvGeom) -> Array2<F> {
    let xs = x.as_standard_layout();
    let xs = xs.as_slice().expect("standard layout");
    let (px, hw, taps) = (g.pixels(), g.h * g.w, g.kh * g.kw);
    let sources = g.tap_sources();
    // SAFETY: every element of each row is written.
    let cols = unsafe {
        par_written(g.rows() * g.n * px, g.n * px, |r, row| {
            let (c, table) = (r / taps, &sources[(r % taps) * px..][..px]);
            for (n, seg) in row.chunks_mut(px).enumerate() {
                let plane = &xs[(n * g.c + c) * hw..][..hw];
                // NONE lies outside every plane: the padding reads as zero.
                for (o, &q) in seg.iter_mut().zip(table) {
                    o.write(plane.get(q as usize).copied().unwrap_or(F::zero()));
                }
            }
        })
    };
    Array2::from_shape_vec((g.rows(), g.n * px), cols).expect("sized")
}

/// Folds `[C·kh·kw, N·OH·OW]` back into `[N,C,H,W]`, adding overlaps: the
/// adjoint of [`im2col`]. Each pixel sums, from zero, the entries that read
/// it, in the rows' order (that of `tests::col2im_row_oracle`), so every
/// form below rounds the same.
///
/// In f32 on AVX-512 it is a gather that writes each pixel once
/// ([`super::conv_gather`]); otherwise a scatter-add, row after row
/// (`bench/examples/conv_probe.rs` times the two; a scalar gather, with its
/// per-pixel loop, measured slower than the scatter-add).
pub fn col2im<F: Float>(cols: ArrayView2<F>, g: ConvGeom) -> ArrayD<F> {
    let rows_apart = cols.strides()[1] == 1 && cols.strides()[0] >= cols.ncols() as isize;
    let cols = if rows_apart { CowArray::from(cols) } else { cols.as_standard_layout() };
    let ld = cols.strides()[0] as usize;
    // SAFETY: unit column stride and rows ld ≥ N·OH·OW apart: the rows span
    // (rows − 1)·ld + N·OH·OW elements from the first (none without rows).
    let span = cols.nrows().checked_sub(1).map_or(0, |last| last * ld + cols.ncols());
    let cs = unsafe { std::slice::from_raw_parts(cols.as_ptr(), span) };
    let x = match is_f32::<F>() && super::conv_gather::available() {
        true => col2im_gather(cs, ld, g),
        false => col2im_scatter(cs, ld, g),
    };
    ArrayD::from_shape_vec(IxDyn(&[g.n, g.c, g.h, g.w]), x).expect("sized")
}

/// col2im on AVX-512 (`cs` is f32): one piece of samples per worker,
/// channel-outer inside it, so that channel c's rows, one contiguous block
/// of the column matrix, are read block after block.
fn col2im_gather<F: Float>(cs: &[F], ld: usize, g: ConvGeom) -> Vec<F> {
    let (px, hw, taps) = (g.pixels(), g.h * g.w, g.kh * g.kw);
    let sinks = g.tap_sinks(ld);
    let samples = g.n.div_ceil(rayon::current_num_threads()).max(1);
    // SAFETY: every pixel of each sample's planes is written.
    unsafe {
        par_written(g.n * g.c * hw, samples * g.c * hw, |piece, imgs| {
            for c in 0..g.c {
                for (k, img) in imgs.chunks_exact_mut(g.c * hw).enumerate() {
                    // Row (c, tap 0) of sample n; tap t's row is t·ld further on.
                    let rows = &cs[c * taps * ld + (piece * samples + k) * px..];
                    let plane = img[c * hw..][..hw].as_mut_ptr() as *mut f32;
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: F is f32 and AVX-512F is there; the table's entries index `rows`.
                    super::conv_gather::gather_sum(rows.as_ptr() as *const f32, &sinks, hw, plane);
                    #[cfg(not(target_arch = "x86_64"))]
                    unreachable!("{plane:?}: the gather is x86-64's");
                }
            }
        })
    }
}

/// col2im as a scatter-add (samples in parallel): each row adds into its
/// channel's plane through its tap's table, row after row.
fn col2im_scatter<F: Float>(cs: &[F], ld: usize, g: ConvGeom) -> Vec<F> {
    let (px, hw, taps) = (g.pixels(), g.h * g.w, g.kh * g.kw);
    let sources = g.tap_sources();
    par_filled(g.n * g.c * hw, g.c * hw, |n, img| {
        for (r, table) in (0..g.rows()).zip(sources.chunks_exact(px).cycle()) {
            let plane = &mut img[(r / taps) * hw..][..hw];
            let seg = &cs[r * ld + n * px..][..px];
            // NONE lies outside every plane: the padding's entries add nowhere.
            for (&v, &q) in seg.iter().zip(table) {
                if let Some(p) = plane.get_mut(q as usize) {
                    *p += v;
                }
            }
        }
    })
}

/// Whether `F` is f32, the dtype of the AVX-512 loops.
fn is_f32<F: Float>() -> bool {
    std::any::TypeId::of::<F>() == std::any::TypeId::of::<f32>()
}

/// `∂Y` `[N,O,OH,OW]` as the gemm's `[O, N·OH·OW]`.
fn output_matrix<F: Float>(gy: &ArrayD<F>, o: usize, g: ConvGeom) -> Array2<F> {
    let gy = gy.as_standard_layout();
    let gs = gy.as_slice().expect("standard layout");
    let px = g.pixels();
    // SAFETY: every element of each row is written.
    let gm = unsafe {
        par_written(o * g.n * px, g.n * px, |oc, row| {
            for (n, seg) in row.chunks_mut(px).enumerate() {
                seg.iter_mut().zip(&gs[(n * o + oc) * px..][..px]).for_each(|(d, &s)| _ = d.write(s));
            }
        })
    };
    Array2::from_shape_vec((o, g.n * px), gm).expect("sized")
}

/// The gemm's `[O, N·OH·OW]` as `[N,O,OH,OW]`, adding `bias[o]` on the way.
fn output_nchw<F: Float>(ym: &Array2<F>, g: ConvGeom, bias: Option<&[F]>) -> ArrayD<F> {
    let (o, px) = (ym.nrows(), g.pixels());
    let ys = ym.as_slice().expect("fresh");
    // SAFETY: every element of each sample is written.
    let y = unsafe {
        par_written(g.n * o * px, o * px, |n, yn| {
            for (oc, dst) in yn.chunks_mut(px).enumerate() {
                let src = &ys[(oc * g.n + n) * px..][..px];
                let b = bias.map_or(F::zero(), |b| b[oc]);
                dst.iter_mut().zip(src).for_each(|(d, &s)| _ = d.write(s + b));
            }
        })
    };
    ArrayD::from_shape_vec(IxDyn(&[g.n, o, g.oh(), g.ow()]), y).expect("sized")
}

/// W `[O,C,kh,kw]` as the gemm's `[O, C·kh·kw]`: a view of W itself when it
/// is in standard layout (a parameter always is), so no copy each call.
fn weight_matrix<F: Float>(w: &ArrayD<F>, g: ConvGeom) -> CowArray<'_, F, Ix2> {
    let o = w.shape()[0];
    match w.view().into_shape_with_order((o, g.rows())) {
        Ok(view) => view.into(),
        Err(_) => w.as_standard_layout().into_owned().into_shape_with_order((o, g.rows())).expect("OIHW").into(),
    }
}

/// `conv2d(x, W)` without bias, from x's columns.
fn conv_of_cols<F: Float>(cols: &Array2<F>, w: &ArrayD<F>, g: ConvGeom, bias: Option<&[F]>) -> ArrayD<F> {
    output_nchw(&matmul2(weight_matrix(w, g).view(), cols.view()), g, bias)
}

/// `∂x = col2im(Wmᵀ · ∂Y)`: the adjoint of the convolution in x.
fn conv_input_grad<F: Float>(gm: &Array2<F>, w: &ArrayD<F>, g: ConvGeom) -> ArrayD<F> {
    col2im(matmul2(weight_matrix(w, g).t(), gm.view()).view(), g)
}

/// `∂W = ∂Y · colsᵀ`: the adjoint of the convolution in W.
fn conv_weight_grad<F: Float>(gm: &Array2<F>, cols: &Array2<F>, g: ConvGeom, o: usize) -> ArrayD<F> {
    matmul2(gm.view(), cols.t()).into_shape_with_order(IxDyn(&[o, g.c, g.kh, g.kw])).expect("sized")
}

#[track_caller]
fn geometry(xs: &[usize], ws: &[usize], stride: usize, pad: usize) -> ConvGeom {
    assert!(
        xs.len() == 4 && ws.len() == 4 && xs[1] == ws[1] && stride > 0,
        "conv2d: shapes x {xs:?} (NCHW) and W {ws:?} (OIHW) do not agree"
    );
    assert!(
        xs[2] + 2 * pad >= ws[2] && xs[3] + 2 * pad >= ws[3],
        "conv2d: kernel {ws:?} larger than padded input {xs:?}"
    );
    ConvGeom { n: xs[0], c: xs[1], h: xs[2], w: xs[3], kh: ws[2], kw: ws[3], stride, pad }
}

impl<F: Float> Tape<F> {
    /// `y = conv2d(x, W) + b`: x `[N,C,H,W]`, W `[O,C,kh,kw]`, b `[O]`.
    #[track_caller]
    pub fn conv2d(&mut self, x: Var, w: Var, b: Var, stride: usize, pad: usize) -> Var {
        let (xs, ws, bs) = (self.shape(x).to_vec(), self.shape(w).to_vec(), self.shape(b).to_vec());
        assert!(bs == [ws[0]], "conv2d: bias {bs:?} for W {ws:?}");
        let g = geometry(&xs, &ws, stride, pad);
        let o = ws[0];
        let cols = im2col(self.value(x), g);
        let bias = self.value(b).as_standard_layout().into_owned();
        let y = conv_of_cols(&cols, self.value(w), g, Some(bias.as_slice().expect("contiguous")));
        let v = self.push("conv2d", y, &[x, w, b], move |c| {
            let gm = output_matrix(&c.grad, o, g);
            let dw = c.needs_grad[1].then(|| conv_weight_grad(&gm, &cols, g, o));
            let db = c.needs_grad[2].then(|| gm.sum_axis(Axis(1)).into_dyn());
            let dx = c.needs_grad[0].then(|| conv_input_grad(&gm, c.inputs[1], g));
            vec![dx, dw, db]
        });
        // Second order: the two adjoints as ops of their own.
        self.with_graph_rule(v, move |t, c| {
            let (x, w) = (c.inputs[0], c.inputs[1]);
            let dx = c.needs_grad[0].then(|| t.conv2d_input_grad(c.grad, w, [g.h, g.w], stride, pad));
            let dw = c.needs_grad[1].then(|| t.conv2d_weight_grad(x, c.grad, [g.kh, g.kw], stride, pad));
            let db = c.needs_grad[2].then(|| t.sum_axes(c.grad, &[0, 2, 3], false));
            vec![dx, dw, db]
        })
    }

    /// `x̄ = conv2d_input_grad(ḡ, W)`: the gradient conv2d sends its input x
    /// `[N,C,H,W]` (`hw` = H, W) for the output cotangent ḡ `[N,O,OH,OW]`, a
    /// transposed convolution. It is bilinear in (ḡ, W), and its adjoints are
    /// the other two faces of `B(x, W, ḡ) = ⟨ḡ, conv2d(x, W)⟩`:
    /// `∂⟨X̄, x̄⟩/∂ḡ = conv2d(X̄, W)`, `∂⟨X̄, x̄⟩/∂W = conv2d_weight_grad(X̄, ḡ)`.
    #[track_caller]
    pub fn conv2d_input_grad(&mut self, gy: Var, w: Var, hw: [usize; 2], stride: usize, pad: usize) -> Var {
        let (gs, ws) = (self.shape(gy).to_vec(), self.shape(w).to_vec());
        let g = geometry(&[gs[0], ws[1], hw[0], hw[1]], &ws, stride, pad);
        assert!(gs == [g.n, ws[0], g.oh(), g.ow()], "conv2d_input_grad: cotangent {gs:?} for W {ws:?}, input {hw:?}");
        let o = ws[0];
        let gm = output_matrix(self.value(gy), o, g);
        let x = conv_input_grad(&gm, self.value(w), g);
        self.push("conv2d_input_grad", x, &[gy, w], move |c| {
            let cols = im2col(&c.grad, g);
            let dgy = c.needs_grad[0].then(|| conv_of_cols(&cols, c.inputs[1], g, None));
            let dw = c.needs_grad[1].then(|| conv_weight_grad(&gm, &cols, g, o));
            vec![dgy, dw]
        })
    }

    /// `W̄ = conv2d_weight_grad(x, ḡ)`: the gradient conv2d sends its weight
    /// `[O,C,kh,kw]` (`k` = kh, kw). Bilinear in (x, ḡ):
    /// `∂⟨W̃, W̄⟩/∂x = conv2d_input_grad(ḡ, W̃)`, `∂⟨W̃, W̄⟩/∂ḡ = conv2d(x, W̃)`.
    #[track_caller]
    pub fn conv2d_weight_grad(&mut self, x: Var, gy: Var, k: [usize; 2], stride: usize, pad: usize) -> Var {
        let (xs, gs) = (self.shape(x).to_vec(), self.shape(gy).to_vec());
        let o = gs[1];
        let g = geometry(&xs, &[o, xs[1], k[0], k[1]], stride, pad);
        assert!(gs == [g.n, o, g.oh(), g.ow()], "conv2d_weight_grad: cotangent {gs:?} for input {xs:?}");
        let cols = im2col(self.value(x), g);
        let gm = output_matrix(self.value(gy), o, g);
        let w = conv_weight_grad(&gm, &cols, g, o);
        self.push("conv2d_weight_grad", w, &[x, gy], move |c| {
            let dx = c.needs_grad[0].then(|| conv_input_grad(&gm, &c.grad, g));
            let dgy = c.needs_grad[1].then(|| conv_of_cols(&cols, &c.grad, g, None));
            vec![dx, dgy]
        })
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![
        Case::new("conv2d s2 p1", vec![u(&[2, 3, 6, 6], 45), u(&[4, 3, 4, 4], 46), u(&[4], 47)], |t, v| {
            t.conv2d(v[0], v[1], v[2], 2, 1)
        }),
        Case::new("conv2d s1 p0", vec![u(&[1, 2, 5, 5], 48), u(&[3, 2, 3, 3], 49), u(&[3], 50)], |t, v| {
            t.conv2d(v[0], v[1], v[2], 1, 0)
        }),
        Case::new("conv2d_input_grad s2 p1", vec![u(&[2, 4, 3, 3], 51), u(&[4, 3, 4, 4], 52)], |t, v| {
            t.conv2d_input_grad(v[0], v[1], [6, 6], 2, 1)
        }),
        Case::new("conv2d_weight_grad s2 p1", vec![u(&[2, 3, 6, 6], 53), u(&[2, 4, 3, 3], 54)], |t, v| {
            t.conv2d_weight_grad(v[0], v[1], [4, 4], 2, 1)
        }),
    ];
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, max_abs_diff, uniform, GradcheckOptions};

    /// Where element (y, x) of column-matrix row `r` reads one sample's
    /// `[C,H,W]` image, by the definition: `None` in the padding.
    fn source_pixel(g: &ConvGeom, r: usize, y: usize, x: usize) -> Option<usize> {
        let (c, i, j) = (r / (g.kh * g.kw), (r / g.kw) % g.kh, r % g.kw);
        let ih = (y * g.stride + i) as isize - g.pad as isize;
        let iw = (x * g.stride + j) as isize - g.pad as isize;
        let inside = ih >= 0 && iw >= 0 && (ih as usize) < g.h && (iw as usize) < g.w;
        inside.then(|| (c * g.h + ih as usize) * g.w + iw as usize)
    }

    /// Row `r` of one sample's column matrix, element by element: the
    /// oracle of [`im2col`]'s tap tables.
    fn im2col_row_oracle<F: Float>(img: &[F], g: &ConvGeom, r: usize, out: &mut [F]) {
        for (e, o) in out.iter_mut().enumerate().take(g.pixels()) {
            *o = source_pixel(g, r, e / g.ow(), e % g.ow()).map_or(F::zero(), |p| img[p]);
        }
    }

    /// The adjoint of [`im2col_row_oracle`], element by element, in the same
    /// order as [`col2im`]: its oracle.
    fn col2im_row_oracle<F: Float>(row: &[F], g: &ConvGeom, r: usize, img: &mut [F]) {
        for (e, &v) in row.iter().enumerate().take(g.pixels()) {
            if let Some(p) = source_pixel(g, r, e / g.ow(), e % g.ow()) {
                img[p] += v;
            }
        }
    }

    /// The tap tables give the oracle's bits, in every geometry the
    /// naive-loop test uses and some with overhangs wider than the kernel:
    /// in f64 and in f32, col2im in each of its forms (the gather wherever
    /// the CPU has AVX-512) and on rows with a stride wider than they are.
    #[test]
    fn im2col_and_col2im_match_their_oracles_bit_for_bit() {
        for (s, p, k, h, w) in [
            (1, 0, 3, 7, 6),
            (2, 1, 4, 7, 6),
            (1, 1, 3, 5, 5),
            (2, 0, 2, 4, 9),
            (3, 2, 3, 7, 6),
            (2, 3, 5, 6, 6),
            (2, 1, 4, 32, 32),
            (2, 1, 4, 4, 4),
            (1, 2, 1, 3, 3),
        ] {
            let g = ConvGeom { n: 3, c: 3, h, w, kh: k, kw: k, stride: s, pad: p };
            let x = uniform(&[g.n, g.c, h, w], -1.0, 1.0, 7);
            // col2im's input, random: im2col's output repeats each pixel in
            // all its taps, and a sum of equal terms rounds the same in any order.
            let cols = uniform(&[g.rows(), g.n * g.pixels()], -1.0, 1.0, 8).into_dimensionality().unwrap();
            unfold_and_fold_match_the_oracles(&x, &cols, g);
            unfold_and_fold_match_the_oracles(&x.mapv(|v| v as f32), &cols.mapv(|v| v as f32), g);
        }
    }

    fn unfold_and_fold_match_the_oracles<F: Float>(x: &ArrayD<F>, folded: &Array2<F>, g: ConvGeom) {
        let unfolded = im2col(x, g);
        let (xs, px, chw) = (x.as_slice().unwrap(), g.pixels(), g.c * g.h * g.w);
        let same = |a: &[F], b: &[F]| {
            a.len() == b.len() && a.iter().zip(b).all(|(a, b)| a.f64().to_bits() == b.f64().to_bits())
        };
        let mut want = vec![F::zero(); px];
        for r in 0..g.rows() {
            for n in 0..g.n {
                im2col_row_oracle(&xs[n * chw..][..chw], &g, r, &mut want);
                assert!(same(&unfolded.row(r).to_vec()[n * px..][..px], &want), "im2col {g:?} r={r}");
            }
        }
        let mut want_back = vec![F::zero(); g.n * chw];
        for n in 0..g.n {
            for r in 0..g.rows() {
                let row = folded.row(r).to_vec();
                col2im_row_oracle(&row[n * px..][..px], &g, r, &mut want_back[n * chw..][..chw]);
            }
        }
        let back = col2im(folded.view(), g);
        assert!(same(back.as_slice().unwrap(), &want_back), "col2im {g:?}");
        let mut wide = Array2::zeros((g.rows(), g.n * px + 5));
        wide.slice_mut(ndarray::s![.., ..g.n * px]).assign(folded);
        let ld = g.n * px + 5;
        let cs = &wide.as_slice().unwrap()[..(g.rows() - 1) * ld + g.n * px];
        assert!(same(&col2im_scatter(cs, ld, g), &want_back), "col2im's scatter-add {g:?}");
        if is_f32::<F>() && super::super::conv_gather::available() {
            assert!(same(&col2im_gather(cs, ld, g), &want_back), "col2im's gather {g:?}");
        }
        let strided = col2im(wide.slice(ndarray::s![.., ..g.n * px]), g);
        assert!(same(strided.as_slice().unwrap(), &want_back), "col2im on strided rows {g:?}");
    }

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
                                    let ih = (yy * s + i) as isize - p as isize;
                                    let iw = (xx * s + j) as isize - p as isize;
                                    if ih >= 0 && iw >= 0 && (ih as usize) < h && (iw as usize) < wd {
                                        acc += w[[oi, ci, i, j]] * x[[ni, ci, ih as usize, iw as usize]];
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
        for (s, p, k) in [(1, 0, 3), (2, 1, 4), (1, 1, 3), (2, 0, 2), (3, 2, 3), (2, 3, 5)] {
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

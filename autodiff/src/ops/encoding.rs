//! NeRF's positional encoding as an op (Mildenhall et al. 2020, eq. 4;
//! JaxNeRF's `posenc` layout, identity included):
//! `γ(p) = [p, sin(2⁰p), …, sin(2^{L−1}p), cos(2⁰p), …, cos(2^{L−1}p)]`,
//! for p of shape `(n, d)`, with `sin` block entry `k·d + c = sin(2ᵏ p_c)`.
//! Output `(n, d + 2dL)`.
//!
//! Backward: `∂p_c = g_c + Σₖ 2ᵏ (g_sin,k,c · cos(2ᵏp_c) − g_cos,k,c · sin(2ᵏp_c))`.

use crate::check::suite::{u, Case};
use crate::ops::matmul::as2;
use crate::{Float, Tape, Var};
use ndarray::{Array2, Zip};
use rayon::prelude::*;
use std::mem::MaybeUninit;

/// γ(p) computed directly (no tape). In f32, each coordinate's sines and
/// cosines come from one f64 `sin_cos` and the double-angle recurrence
/// ([`doubling`]); in f64 (the gradient checks) from `sin` and `cos` of
/// every `2ᵏp` ([`direct`], the oracle, also used in f32 under
/// [`crate::kernels::set_reference`]).
pub fn encode<F: Float>(p: ndarray::ArrayView2<F>, l: usize) -> Array2<F> {
    let (n, d) = p.dim();
    let width = d + 2 * d * l;
    if width == 0 {
        return Array2::zeros((n, 0));
    }
    let p = p.as_standard_layout();
    let ps = p.as_slice().expect("standard layout");
    let f32_path = F::NAME == "f32" && !crate::kernels::reference();
    let mut out = Array2::<F>::uninit((n, width));
    let row = |o: &mut [MaybeUninit<F>], x: &[F]| {
        let (ident, rest) = o.split_at_mut(d);
        let (sin, cos) = rest.split_at_mut(d * l);
        for c in 0..d {
            ident[c].write(x[c]);
            let mut put = |k: usize, s: F, co: F| {
                sin[k * d + c].write(s);
                cos[k * d + c].write(co);
            };
            if f32_path {
                doubling(x[c].f64(), l, |k, s, co| put(k, F::c(s), F::c(co)));
            } else {
                direct(x[c], l, put);
            }
        }
    };
    const ROWS: usize = 256;
    let os = out.as_slice_mut().expect("fresh array");
    if n * width >= super::PAR_MIN {
        os.par_chunks_mut(ROWS * width).zip(ps.par_chunks(ROWS * d)).for_each(|(o, x)| {
            o.chunks_exact_mut(width).zip(x.chunks_exact(d)).for_each(|(o, x)| row(o, x));
        });
    } else {
        os.chunks_exact_mut(width).zip(ps.chunks_exact(d)).for_each(|(o, x)| row(o, x));
    }
    // SAFETY: `row` writes all `width` entries of every row: d identities, d·l sines, d·l cosines.
    unsafe { out.assume_init() }
}

/// `(sin 2ᵏx, cos 2ᵏx)` for k < l, from `sin` and `cos` of each `2ᵏx`
/// (exact in floating point: a power of two only moves the exponent).
fn direct<F: Float>(x: F, l: usize, mut put: impl FnMut(usize, F, F)) {
    for k in 0..l {
        let v = F::c((1u64 << k) as f64) * x;
        put(k, v.sin(), v.cos());
    }
}

/// The same from one `sin_cos` of x in f64 and the double-angle identities
/// `sin 2u = 2 sin u cos u`, `cos 2u = 1 − 2 sin²u`. Each doubling at most
/// doubles the error, so after 2⁹ it is ~1e-13, far below half an f32 ulp:
/// rounded to f32 the values agree with f32 `sin`/`cos` of 2ᵏx to an ulp
/// (tested), at one transcendental pair per coordinate instead of L.
fn doubling(x: f64, l: usize, mut put: impl FnMut(usize, f64, f64)) {
    let (mut s, mut c) = x.sin_cos();
    for k in 0..l {
        put(k, s, c);
        (s, c) = (2.0 * s * c, 1.0 - 2.0 * s * s);
    }
}

impl<F: Float> Tape<F> {
    /// `γ(p)` with `l` frequencies (see the module docs).
    #[track_caller]
    pub fn positional_encoding(&mut self, p: Var, l: usize) -> Var {
        let y = encode(as2("positional_encoding", self.value(p)), l).into_dyn();
        self.push("positional_encoding", y, &[p], move |c| {
            // sin and cos of every 2ᵏp are the forward's own outputs.
            let y = as2("positional_encoding", c.output);
            let g = as2("positional_encoding", &c.grad);
            let (n, d) = (y.nrows(), as2("positional_encoding", c.inputs[0]).ncols());
            let mut dp = Array2::<F>::zeros((n, d));
            Zip::from(dp.rows_mut()).and(y.rows()).and(g.rows()).par_for_each(|mut o, y, g| {
                for ch in 0..d {
                    let mut acc = g[ch];
                    for k in 0..l {
                        let f = F::c((1u64 << k) as f64);
                        let (sin, cos) = (y[d + k * d + ch], y[d + d * l + k * d + ch]);
                        acc += f * (g[d + k * d + ch] * cos - g[d + d * l + k * d + ch] * sin);
                    }
                    o[ch] = acc;
                }
            });
            vec![Some(dp.into_dyn())]
        })
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![Case::new("positional_encoding L=4", vec![u(&[4, 3], 68)], |t, v| t.positional_encoding(v[0], 4))];
    c
}

#[cfg(test)]
mod tests {
    use crate::check::{gradcheck, uniform, GradcheckOptions};

    /// The f32 path (one f64 `sin_cos` and doublings) against its oracle,
    /// f32 `sin`/`cos` of every 2ᵏx, over the scene's range and beyond
    /// (|2⁹x| up to ~5000 rad): within an ulp or two of the values' size.
    #[test]
    fn the_doubling_recurrence_matches_direct_sines_and_cosines() {
        let mut worst = 0.0f32;
        for i in 0..20_000 {
            let x = -10.0f32 + 20.0 * (i as f32 / 20_000.0) + 1e-4 * (i % 7) as f32;
            let mut fast = Vec::new();
            super::doubling(x as f64, 10, |_, s, c| fast.extend([s as f32, c as f32]));
            let mut slow = Vec::new();
            super::direct(x, 10, |_, s, c| slow.extend([s, c]));
            for (a, b) in fast.iter().zip(&slow) {
                worst = worst.max((a - b).abs());
            }
        }
        assert!(worst <= 2.5e-7, "largest difference {worst:e}");
    }

    #[test]
    fn gradcheck_positional_encoding() {
        let p = uniform(&[5, 3], -1.0, 1.0, 1);
        let r = gradcheck(|t, v| t.positional_encoding(v[0], 4), &[p], &GradcheckOptions::default());
        assert!(r.passed(), "{r}");
    }

    #[test]
    fn layout_matches_jaxnerf() {
        let p = ndarray::arr2(&[[0.5f64, -1.0, 2.0]]);
        let e = super::encode(p.view(), 2);
        assert_eq!(e.ncols(), 15);
        assert_eq!(e[[0, 1]], -1.0);
        assert!((e[[0, 3 + 3 + 1]] - (-2.0f64).sin()).abs() < 1e-15); // sin, k = 1, c = 1
        assert!((e[[0, 3 + 6 + 2]] - 2.0f64.cos()).abs() < 1e-15); // cos, k = 0, c = 2
    }
}

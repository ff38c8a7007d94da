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

/// γ(p) computed directly (no tape).
pub fn encode<F: Float>(p: ndarray::ArrayView2<F>, l: usize) -> Array2<F> {
    let (n, d) = p.dim();
    let mut out = Array2::zeros((n, d + 2 * d * l));
    Zip::from(out.rows_mut()).and(p.rows()).par_for_each(|mut o, x| {
        for c in 0..d {
            o[c] = x[c];
        }
        for k in 0..l {
            let f = F::c((1u64 << k) as f64);
            for c in 0..d {
                let v = f * x[c];
                o[d + k * d + c] = v.sin();
                o[d + d * l + k * d + c] = v.cos();
            }
        }
    });
    out
}

impl<F: Float> Tape<F> {
    /// `γ(p)` with `l` frequencies (see the module docs).
    #[track_caller]
    pub fn positional_encoding(&mut self, p: Var, l: usize) -> Var {
        let y = encode(as2("positional_encoding", self.value(p)), l).into_dyn();
        self.push("positional_encoding", y, &[p], move |c| {
            let p = as2("positional_encoding", c.inputs[0]);
            let g = as2("positional_encoding", &c.grad);
            let (n, d) = p.dim();
            let mut dp = Array2::<F>::zeros((n, d));
            Zip::from(dp.rows_mut()).and(p.rows()).and(g.rows()).par_for_each(|mut o, x, g| {
                for ch in 0..d {
                    let mut acc = g[ch];
                    for k in 0..l {
                        let f = F::c((1u64 << k) as f64);
                        let v = f * x[ch];
                        acc += f * (g[d + k * d + ch] * v.cos() - g[d + d * l + k * d + ch] * v.sin());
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

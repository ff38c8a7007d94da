//! Exclusive cumulative sum and the volume-rendering weights built on it.
//!
//! `yᵢ = Σ_{j<i} xⱼ` along an axis (y₀ = 0). It is linear, with
//! ∂yᵢ/∂xⱼ = 1 for j < i, so the adjoint is the *reverse* exclusive cumsum:
//! `∂L/∂xⱼ = Σ_{i>j} ∂L/∂yᵢ`.
//!
//! Transmittance `Tᵢ = exp(−Σ_{j<i} σⱼδⱼ)` written this way is stable for
//! any σδ ≥ 0 (NeRF, Mildenhall et al. 2020, eq. 3; the cumprod form
//! `Π(1−αⱼ)` divides by zero in its backward once some αⱼ rounds to 1).

use super::axis_index;
use crate::check::suite::{pos, u, Case};
use crate::{Float, Tape, Var};
use ndarray::{ArrayD, Axis, Zip};

/// Exclusive cumsum along `axis`, forward (`reverse = false`) or from the
/// end (`reverse = true`, the adjoint).
pub fn exclusive_cumsum<F: Float>(x: &ArrayD<F>, axis: usize, reverse: bool) -> ArrayD<F> {
    let mut y = ArrayD::zeros(x.shape());
    Zip::from(y.lanes_mut(Axis(axis))).and(x.lanes(Axis(axis))).for_each(|mut out, inp| {
        let n = inp.len();
        let mut acc = F::zero();
        for k in 0..n {
            let i = if reverse { n - 1 - k } else { k };
            out[i] = acc;
            acc += inp[i];
        }
    });
    y
}

impl<F: Float> Tape<F> {
    /// `yᵢ = Σ_{j<i} xⱼ` along `axis` (negative counts from the end).
    #[track_caller]
    pub fn exclusive_cumsum(&mut self, x: Var, axis: isize) -> Var {
        let ax = axis_index("exclusive_cumsum", axis, self.value(x).ndim());
        let y = exclusive_cumsum(self.value(x), ax, false);
        self.push("exclusive_cumsum", y, &[x], move |c| vec![Some(exclusive_cumsum(&c.grad, ax, true))])
    }

    /// The volume-rendering weights of optical depths `x = σδ ≥ 0` along
    /// the last axis (NeRF, Mildenhall et al. 2020, eq. 3):
    /// `wᵢ = Tᵢ·αᵢ` with `Tᵢ = exp(−Σ_{j<i} xⱼ)` and `αᵢ = −expm1(−xᵢ)`.
    ///
    /// A composite of recorded ops (its gradient is theirs): the exclusive
    /// cumsum keeps T finite and its backward free of divisions for any
    /// x ≥ 0, and `expm1` keeps α accurate for tiny x. The one place svrf
    /// computes these weights: the renderer, the benchmarks and the
    /// gradient-check suite all call it.
    pub fn volume_weights(&mut self, x: Var) -> Var {
        let cs = self.exclusive_cumsum(x, -1);
        let ncs = self.neg(cs);
        let trans = self.exp(ncs);
        let nx = self.neg(x);
        let em = self.expm1(nx);
        let alpha = self.neg(em);
        self.mul(trans, alpha)
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![
        Case::new("exclusive_cumsum", vec![u(&[3, 6], 44)], |t, v| t.exclusive_cumsum(v[0], -1)),
        Case::new("volume_weights (composite)", vec![pos(&[2, 5], 67)], |t, v| t.volume_weights(v[0])),
    ];
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, uniform, GradcheckOptions};
    use ndarray::arr2;

    #[test]
    fn values() {
        let x = arr2(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]).into_dyn();
        assert_eq!(exclusive_cumsum(&x, 1, false), arr2(&[[0.0, 1.0, 3.0], [0.0, 4.0, 9.0]]).into_dyn());
        assert_eq!(exclusive_cumsum(&x, 1, true), arr2(&[[5.0, 3.0, 0.0], [11.0, 6.0, 0.0]]).into_dyn());
        assert_eq!(exclusive_cumsum(&x, 0, false), arr2(&[[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]).into_dyn());
    }

    #[test]
    fn gradcheck_exclusive_cumsum() {
        let x = uniform(&[3, 5, 2], -1.0, 1.0, 4);
        for axis in [0, 1, -1] {
            let r = gradcheck(
                |t, v| t.exclusive_cumsum(v[0], axis),
                std::slice::from_ref(&x),
                &GradcheckOptions::default(),
            );
            assert!(r.passed(), "axis {axis}: {r}");
        }
    }

    /// Hard case: transmittance with σδ up to 1e10 (the last sample's
    /// δ = 1e10) is finite, matches f64, and its gradient has no NaN.
    #[test]
    fn transmittance_with_huge_optical_depth_is_finite() {
        fn run<F: Float>(sd: &[f64]) -> (Vec<f64>, Vec<f64>) {
            let mut t = Tape::<F>::new();
            let x = t.leaf(ndarray::Array1::from_iter(sd.iter().map(|&v| F::c(v))).into_dyn().insert_axis(Axis(0)));
            let w = t.volume_weights(x);
            let s = t.sum(w);
            let wv = t.value(w).iter().map(|v| v.f64()).collect();
            let g = t.backward(s).get(x).unwrap().iter().map(|v| v.f64()).collect();
            (wv, g)
        }
        let sd = [0.0, 1e-8, 0.5, 40.0, 1e6, 1e10];
        let (w64, g64) = run::<f64>(&sd);
        let (w32, g32) = run::<f32>(&sd);
        for v in w64.iter().chain(&g64).chain(&w32).chain(&g32) {
            assert!(v.is_finite(), "non-finite in {w64:?} {g64:?} {w32:?} {g32:?}");
        }
        // Weights sum to 1 once the ray is opaque.
        approx::assert_abs_diff_eq!(w64.iter().sum::<f64>(), 1.0, epsilon = 1e-12);
        for i in 0..sd.len() {
            approx::assert_abs_diff_eq!(w32[i], w64[i], epsilon = 1e-6);
            approx::assert_abs_diff_eq!(g32[i], g64[i], epsilon = 1e-6);
        }
    }
}

//! Activations: tanh, relu, leaky_relu, sigmoid, softplus, clamp.
//! All are written in their numerically stable forms (see docs/design/autodiff.md,
//! "Hard cases").

use crate::check::suite::{kinkless, u, Case};
use crate::{Float, Tape, Var};

/// σ(x) without overflow: 1/(1+e^−x) for x ≥ 0, eˣ/(1+eˣ) for x < 0, so the
/// exponential never exceeds 1.
pub fn stable_sigmoid<F: Float>(x: F) -> F {
    if x >= F::zero() {
        F::one() / (F::one() + (-x).exp())
    } else {
        let e = x.exp();
        e / (F::one() + e)
    }
}

/// softplus(x) = ln(1+eˣ) = max(x, 0) + ln1p(e^−|x|): exact for large |x|
/// and never overflows.
pub fn stable_softplus<F: Float>(x: F) -> F {
    x.max(F::zero()) + (-x.abs()).exp().ln_1p()
}

impl<F: Float> Tape<F> {
    /// `y = tanh x`; y′ = 1 − y².
    pub fn tanh(&mut self, x: Var) -> Var {
        let v = self.unary("tanh", x, |x| x.tanh(), |_, y| F::one() - y * y);
        self.with_graph_rule(v, |t, c| {
            let y2 = t.mul(c.output, c.output);
            let d = t.rsub_scalar(F::one(), y2);
            vec![Some(t.mul(c.grad, d))]
        })
    }

    /// `y = max(x, 0)`; y′ = 1 for x > 0, else 0 (0 at the kink, as PyTorch).
    /// NaN stays NaN, as in PyTorch (`f32::max` would turn it into 0 and
    /// hide a diverged weight from the non-finite-loss check).
    pub fn relu(&mut self, x: Var) -> Var {
        let v = self.unary("relu", x, relu_nan_preserving, |x, _| if x > F::zero() { F::one() } else { F::zero() });
        self.with_graph_rule(v, |t, c| {
            vec![Some(t.times_mask(c, |x| if x > F::zero() { F::one() } else { F::zero() }))]
        })
    }

    /// `y = x` for x > 0, else `αx`; y′ = 1 for x > 0, else α.
    pub fn leaky_relu(&mut self, x: Var, alpha: F) -> Var {
        let slope = move |x: F| if x > F::zero() { F::one() } else { alpha };
        let v = self.unary("leaky_relu", x, move |x| if x > F::zero() { x } else { alpha * x }, move |x, _| slope(x));
        // The slope is piecewise constant: its own derivative is 0 (a.e.).
        self.with_graph_rule(v, move |t, c| vec![Some(t.times_mask(c, slope))])
    }

    /// `y = σ(x) = 1/(1+e^−x)`, stable form; y′ = y(1 − y).
    pub fn sigmoid(&mut self, x: Var) -> Var {
        let v = self.unary("sigmoid", x, stable_sigmoid, |_, y| y * (F::one() - y));
        // ∂x = ḡ·y·(1 − y), from the output node.
        self.with_graph_rule(v, |t, c| {
            let one_minus = t.rsub_scalar(F::one(), c.output);
            let d = t.mul(c.output, one_minus);
            vec![Some(t.mul(c.grad, d))]
        })
    }

    /// `y = softplus(x) = ln(1+eˣ)`, stable form; y′ = σ(x).
    pub fn softplus(&mut self, x: Var) -> Var {
        let v = self.unary("softplus", x, stable_softplus, |x, _| stable_sigmoid(x));
        self.with_graph_rule(v, |t, c| {
            let s = t.sigmoid(c.inputs[0]);
            vec![Some(t.mul(c.grad, s))]
        })
    }

    /// `y = min(max(x, lo), hi)`; y′ = 1 for lo < x < hi, else 0. NaN stays NaN.
    #[track_caller]
    pub fn clamp(&mut self, x: Var, lo: F, hi: F) -> Var {
        assert!(lo <= hi, "clamp: lo {lo} > hi {hi}");
        let inside = move |x: F| if x > lo && x < hi { F::one() } else { F::zero() };
        let v = self.unary("clamp", x, move |x| if x.is_nan() { x } else { x.max(lo).min(hi) }, move |x, _| inside(x));
        self.with_graph_rule(v, move |t, c| vec![Some(t.times_mask(c, inside))])
    }

    /// `ḡ ⊙ m(x)` for a piecewise-constant derivative m of the input (a
    /// constant node: m has zero derivative away from its kinks).
    fn times_mask(&mut self, c: &crate::GraphCtx<'_>, m: impl Fn(F) -> F + Sync + Send) -> Var {
        let mask = super::map(self.value(c.inputs[0]), m);
        let mask = self.constant(mask);
        self.mul(c.grad, mask)
    }
}

/// max(x, 0) that keeps NaN (NaN < 0 is false, so NaN passes through).
pub(crate) fn relu_nan_preserving<F: Float>(x: F) -> F {
    if x < F::zero() {
        F::zero()
    } else {
        x
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![
        Case::new("tanh", vec![u(&[3, 4], 24)], |t, v| t.tanh(v[0])),
        Case::new("relu", vec![kinkless(&[4, 5], 25)], |t, v| t.relu(v[0])),
        Case::new("leaky_relu", vec![kinkless(&[4, 5], 26)], |t, v| t.leaky_relu(v[0], 0.2)),
        Case::new("sigmoid", vec![u(&[4, 5], 27)], |t, v| t.sigmoid(v[0])),
        Case::new("softplus", vec![u(&[4, 5], 28)], |t, v| t.softplus(v[0])),
        Case::new("clamp", vec![kinkless(&[4, 5], 29)], |t, v| t.clamp(v[0], -1.0, 1.0)),
    ];
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A NaN input stays visible through relu and clamp (and the fused
    /// linear+relu), so a diverged weight reaches the loss as NaN.
    #[test]
    fn nan_propagates_through_relu_and_clamp() {
        let mut t = Tape::<f32>::new();
        let x = t.leaf(ndarray::arr1(&[f32::NAN, -1.0, 2.0]).into_dyn());
        let r = t.relu(x);
        let c = t.clamp(x, -0.5, 0.5);
        assert!(t.value(r)[[0]].is_nan() && t.value(c)[[0]].is_nan());
        assert_eq!((t.value(r)[[1]], t.value(r)[[2]]), (0.0, 2.0));
        assert_eq!((t.value(c)[[1]], t.value(c)[[2]]), (-0.5, 0.5));
        let w = t.leaf(ndarray::arr2(&[[1.0f32]]).into_dyn());
        let b = t.leaf(ndarray::arr1(&[0.0f32]).into_dyn());
        let xm = t.leaf(ndarray::arr2(&[[f32::NAN], [-3.0]]).into_dyn());
        let y = t.linear(xm, w, b, crate::Activation::Relu);
        assert!(t.value(y)[[0, 0]].is_nan());
        assert_eq!(t.value(y)[[1, 0]], 0.0);
    }
    use crate::check::{gradcheck, uniform_away_from, GradcheckOptions};
    use ndarray::arr1;

    type Op = fn(&mut Tape<f64>, Var) -> Var;

    #[test]
    fn gradcheck_activations_away_from_kinks() {
        let ops: [(&str, Op); 6] = [
            ("tanh", |t, x| t.tanh(x)),
            ("relu", |t, x| t.relu(x)),
            ("leaky_relu", |t, x| t.leaky_relu(x, 0.2)),
            ("sigmoid", |t, x| t.sigmoid(x)),
            ("softplus", |t, x| t.softplus(x)),
            ("clamp", |t, x| t.clamp(x, -1.0, 1.5)),
        ];
        for (name, f) in ops {
            // Kinks at 0 (relu, leaky) and at the clamp bounds are avoided.
            let x = uniform_away_from(&[6, 4], -3.0, 3.0, &[0.0, -1.0, 1.5], 1e-3, 11);
            let r = gradcheck(|t, v| f(t, v[0]), &[x], &GradcheckOptions::default());
            assert!(r.passed(), "{name}: {r}");
        }
    }

    /// Hard case: sigmoid and softplus at ±1e3 stay finite and exact in f32
    /// and f64 (a naive 1/(1+e^−x) gives NaN·0 in backward; a naive
    /// ln(1+eˣ) overflows to ∞).
    #[test]
    fn sigmoid_softplus_at_plus_minus_1e3() {
        fn run<F: Float>() -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
            let xs = [F::c(-1e3), F::c(-30.0), F::zero(), F::c(30.0), F::c(1e3)];
            let mut t = Tape::<F>::new();
            let x = t.leaf(arr1(&xs).into_dyn());
            let s = t.sigmoid(x);
            let p = t.softplus(x);
            let sum_s = t.sum(s);
            let sum_p = t.sum(p);
            let sv: Vec<f64> = t.value(s).iter().map(|v| v.f64()).collect();
            let pv: Vec<f64> = t.value(p).iter().map(|v| v.f64()).collect();
            let gs = t.backward(sum_s).get(x).unwrap().iter().map(|v| v.f64()).collect();
            let mut t2 = Tape::<F>::new();
            let x2 = t2.leaf(arr1(&xs).into_dyn());
            let p2 = t2.softplus(x2);
            let s2 = t2.sum(p2);
            let gp = t2.backward(s2).get(x2).unwrap().iter().map(|v| v.f64()).collect();
            let _ = sum_p;
            (sv, pv, gs, gp)
        }
        let (s64, p64, gs64, gp64) = run::<f64>();
        let (s32, p32, gs32, gp32) = run::<f32>();
        let reference_sigmoid = |x: f64| 1.0 / (1.0 + (-x).exp());
        let xs = [-1e3, -30.0, 0.0, 30.0, 1e3];
        for i in 0..5 {
            for v in [s64[i], p64[i], gs64[i], gp64[i], s32[i], p32[i], gs32[i], gp32[i]] {
                assert!(v.is_finite());
            }
            approx::assert_relative_eq!(s64[i], reference_sigmoid(xs[i]), max_relative = 1e-14);
            approx::assert_relative_eq!(s32[i], s64[i], max_relative = 1e-6, epsilon = 1e-30);
            approx::assert_relative_eq!(p32[i], p64[i], max_relative = 1e-6, epsilon = 1e-30);
            approx::assert_relative_eq!(gp64[i], s64[i], max_relative = 1e-14);
        }
        assert_eq!(p64[4], 1e3); // softplus(1e3) = 1e3 exactly, not ∞
        assert_eq!(p64[0], 0.0); // e^−1000 underflows to 0, correctly rounded
        approx::assert_relative_eq!(p64[1], (-30f64).exp(), max_relative = 1e-12);
        assert_eq!(gs64[4], 0.0); // σ′(1e3) = e^−1000 → 0, not NaN
    }
}

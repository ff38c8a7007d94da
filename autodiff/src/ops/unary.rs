//! Elementwise unary math: neg, powf, sqrt, exp, expm1, log, sin, cos, detach.
//!
//! Each is `y = f(x)` with backward `∂L/∂x = ∂L/∂y · f′(x, y)`; the
//! derivative may read the input x or the output y, whichever is cheaper.

use super::map;
use crate::check::suite::{pos, u, Case};
use crate::{Float, Tape, Var};
use ndarray::Zip;

impl<F: Float> Tape<F> {
    /// Records `y = f(x)` with derivative `df(x, y)`. Every elementwise op
    /// here and in `activation.rs` is one call of this.
    pub fn unary(
        &mut self,
        op: &'static str,
        x: Var,
        f: impl Fn(F) -> F + Sync + Send,
        df: impl Fn(F, F) -> F + Sync + Send + 'static,
    ) -> Var {
        let y = map(self.value(x), f);
        self.push(op, y, &[x], move |c| {
            let mut g = c.grad;
            let body = |g: &mut F, &x: &F, &y: &F| *g *= df(x, y);
            if g.len() >= super::PAR_MIN {
                Zip::from(&mut g).and(c.inputs[0]).and(c.output).par_for_each(body);
            } else {
                Zip::from(&mut g).and(c.inputs[0]).and(c.output).for_each(body);
            }
            vec![Some(g)]
        })
    }

    /// `y = −x`; y′ = −1.
    pub fn neg(&mut self, x: Var) -> Var {
        let v = self.unary("neg", x, |x| -x, |_, _| -F::one());
        self.with_graph_rule(v, |t, c| vec![Some(t.neg(c.grad))])
    }

    /// `y = xᵖ`; y′ = p·xᵖ⁻¹. For non-integer p, x must be positive.
    pub fn powf(&mut self, x: Var, p: F) -> Var {
        let v = self.unary("powf", x, move |x| x.powf(p), move |x, _| p * x.powf(p - F::one()));
        self.with_graph_rule(v, move |t, c| {
            let d = t.powf(c.inputs[0], p - F::one());
            let d = t.mul_scalar(d, p);
            vec![Some(t.mul(c.grad, d))]
        })
    }

    /// `y = √x`; y′ = 1/(2y). At x = 0 the derivative is +∞, as it should be.
    pub fn sqrt(&mut self, x: Var) -> Var {
        let v = self.unary("sqrt", x, |x| x.sqrt(), |_, y| F::c(0.5) / y);
        self.with_graph_rule(v, |t, c| {
            let half = t.mul_scalar(c.grad, F::c(0.5));
            vec![Some(t.div(half, c.output))]
        })
    }

    /// `y = eˣ`; y′ = y (from the output: no recomputation).
    pub fn exp(&mut self, x: Var) -> Var {
        let v = self.unary("exp", x, |x| x.exp(), |_, y| y);
        self.with_graph_rule(v, |t, c| vec![Some(t.mul(c.grad, c.output))])
    }

    /// `y = eˣ − 1` (exact near 0, where `exp(x) − 1` cancels); y′ = y + 1.
    /// Volume rendering's opacity is α = −expm1(−σδ).
    pub fn expm1(&mut self, x: Var) -> Var {
        let v = self.unary("expm1", x, |x| x.exp_m1(), |_, y| y + F::one());
        self.with_graph_rule(v, |t, c| {
            let d = t.add_scalar(c.output, F::one());
            vec![Some(t.mul(c.grad, d))]
        })
    }

    /// `y = ln x`; y′ = 1/x. ln 0 = −∞ and its derivative +∞; use
    /// [`Tape::log_clamped`] where the input can reach 0.
    pub fn log(&mut self, x: Var) -> Var {
        let v = self.unary("log", x, |x| x.ln(), |x, _| F::one() / x);
        self.with_graph_rule(v, |t, c| vec![Some(t.div(c.grad, c.inputs[0]))])
    }

    /// `y = ln(max(x, ε))`, the clamped log for probabilities that may
    /// reach 0. y′ = 1/x for x > ε, else 0 (the derivative of the clamped
    /// function, so the gradient stays finite).
    pub fn log_clamped(&mut self, x: Var, eps: F) -> Var {
        self.unary(
            "log_clamped",
            x,
            move |x| x.max(eps).ln(),
            move |x, _| if x > eps { F::one() / x } else { F::zero() },
        )
    }

    /// `y = sin x`; y′ = cos x.
    pub fn sin(&mut self, x: Var) -> Var {
        let v = self.unary("sin", x, |x| x.sin(), |x, _| x.cos());
        self.with_graph_rule(v, |t, c| {
            let d = t.cos(c.inputs[0]);
            vec![Some(t.mul(c.grad, d))]
        })
    }

    /// `y = cos x`; y′ = −sin x.
    pub fn cos(&mut self, x: Var) -> Var {
        let v = self.unary("cos", x, |x| x.cos(), |x, _| -x.sin());
        self.with_graph_rule(v, |t, c| {
            let d = t.sin(c.inputs[0]);
            let p = t.mul(c.grad, d);
            vec![Some(t.neg(p))]
        })
    }

    /// `y = x` in the forward pass, ∂y/∂x = 0: stop-gradient. (JaxNeRF stops
    /// the gradient through the fine sample positions.)
    pub fn detach(&mut self, x: Var) -> Var {
        let y = self.value(x).clone();
        self.constant(y)
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![
        Case::new("neg", vec![u(&[3, 4], 15)], |t, v| t.neg(v[0])),
        // The builder itself, as a user would call it for a new elementwise op: y = x³, y′ = 3x².
        Case::new("unary (user op x³)", vec![u(&[3, 4], 71)], |t, v| {
            t.unary("cube", v[0], |x| x * x * x, |x, _| 3.0 * x * x)
        }),
        // detach passes no gradient: x + detach(x) − detach(x) has ∂/∂x = 1 exactly.
        Case::new("detach (composite)", vec![u(&[3, 4], 69)], |t, v| {
            let d = t.detach(v[0]);
            let s = t.add(v[0], d);
            t.sub(s, d)
        }),
        Case::new("powf", vec![pos(&[3, 4], 16)], |t, v| t.powf(v[0], 1.7)),
        Case::new("sqrt", vec![pos(&[3, 4], 17)], |t, v| t.sqrt(v[0])),
        Case::new("exp", vec![u(&[3, 4], 18)], |t, v| t.exp(v[0])),
        Case::new("expm1", vec![u(&[3, 4], 19)], |t, v| t.expm1(v[0])),
        Case::new("log", vec![pos(&[3, 4], 20)], |t, v| t.log(v[0])),
        Case::new("log_clamped", vec![pos(&[3, 4], 21)], |t, v| t.log_clamped(v[0], 1e-12)),
        Case::new("sin", vec![u(&[3, 4], 22)], |t, v| t.sin(v[0])),
        Case::new("cos", vec![u(&[3, 4], 23)], |t, v| t.cos(v[0])),
    ];
    c
}

#[cfg(test)]
mod tests {
    use crate::check::{gradcheck, uniform, GradcheckOptions};
    use crate::{Tape, Var};

    type Op = fn(&mut Tape<f64>, Var) -> Var;

    #[test]
    fn gradcheck_unary_math() {
        let ops: [(&str, Op, f64, f64); 9] = [
            ("neg", |t, x| t.neg(x), -3.0, 3.0),
            ("expm1", |t, x| t.expm1(x), -3.0, 3.0),
            ("powf", |t, x| t.powf(x, 2.5), 0.2, 3.0),
            ("sqrt", |t, x| t.sqrt(x), 0.1, 4.0),
            ("exp", |t, x| t.exp(x), -3.0, 3.0),
            ("log", |t, x| t.log(x), 0.1, 4.0),
            ("log_clamped", |t, x| t.log_clamped(x, 1e-3), 0.01, 4.0),
            ("sin", |t, x| t.sin(x), -4.0, 4.0),
            ("cos", |t, x| t.cos(x), -4.0, 4.0),
        ];
        for (name, f, lo, hi) in ops {
            let x = uniform(&[4, 5], lo, hi, 7);
            let r = gradcheck(|t, v| f(t, v[0]), &[x], &GradcheckOptions::default());
            assert!(r.passed(), "{name}: {r}");
        }
    }

    #[test]
    fn log_near_zero_is_finite_when_clamped() {
        let mut t = Tape::<f64>::new();
        let x = t.leaf(ndarray::arr1(&[0.0, 1e-300, 1e-13, 0.5]).into_dyn());
        let y = t.log_clamped(x, 1e-12);
        let s = t.sum(y);
        let yv = t.value(y).clone();
        let g = t.backward(s);
        assert!(yv.iter().all(|v| v.is_finite()));
        assert!((yv[[0]] - (1e-12f64).ln()).abs() < 1e-12);
        assert!((yv[[3]] - 0.5f64.ln()).abs() < 1e-15);
        let gx = g.get(x).unwrap();
        assert!(gx.iter().all(|v| v.is_finite()));
        assert_eq!(gx[[0]], 0.0);
        assert!((gx[[3]] - 2.0).abs() < 1e-12);
        // The plain log at 0 is −∞, honestly.
        let mut t = Tape::<f64>::new();
        let x = t.leaf(ndarray::arr1(&[0.0]).into_dyn());
        let y = t.log(x);
        assert_eq!(t.value(y)[[0]], f64::NEG_INFINITY);
    }

    #[test]
    fn detach_stops_gradient() {
        let mut t = Tape::<f64>::new();
        let x = t.leaf(ndarray::arr1(&[2.0]).into_dyn());
        let d = t.detach(x);
        let y = t.mul(x, d); // y = x·stop(x) ⇒ dy/dx = stop(x) = 2
        let s = t.sum(y);
        let g = t.backward(s);
        assert_eq!(g.get(x).unwrap()[[0]], 2.0);
    }
}

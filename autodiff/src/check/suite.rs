//! The gradient-check suite: one case per op, run by `svrf gradcheck` and by
//! the test `every_case_in_the_suite_passes`. Each case names the op, its
//! input shapes and a closure; inputs avoid kinks (ReLU at 0, clamp bounds,
//! max ties) so finite differences are valid.

use super::{gradcheck, uniform, uniform_away_from, GradcheckOptions, GradcheckReport};
use crate::ops::matmul::Activation;
use crate::{Tape, Var};
use ndarray::{Array1, ArrayD};

type CaseFn = Box<dyn Fn(&mut Tape<f64>, &[Var]) -> Var + Send + Sync>;

/// One entry of the suite.
pub struct Case {
    /// The op (or composite) under test.
    pub op: &'static str,
    /// Its inputs.
    pub inputs: Vec<ArrayD<f64>>,
    f: CaseFn,
}

impl Case {
    fn new(
        op: &'static str,
        inputs: Vec<ArrayD<f64>>,
        f: impl Fn(&mut Tape<f64>, &[Var]) -> Var + Send + Sync + 'static,
    ) -> Self {
        Case { op, inputs, f: Box::new(f) }
    }

    /// The shapes of the inputs, e.g. `[2,3] [3]`.
    pub fn shapes(&self) -> String {
        self.inputs.iter().map(|x| format!("{:?}", x.shape()).replace(' ', "")).collect::<Vec<_>>().join(" ")
    }

    /// Runs the gradient check.
    pub fn run(&self, opts: &GradcheckOptions) -> GradcheckReport {
        gradcheck(|t, v| (self.f)(t, v), &self.inputs, opts)
    }
}

fn u(shape: &[usize], seed: u64) -> ArrayD<f64> {
    uniform(shape, -1.5, 1.5, seed)
}
fn pos(shape: &[usize], seed: u64) -> ArrayD<f64> {
    uniform(shape, 0.3, 2.0, seed)
}
fn kinkless(shape: &[usize], seed: u64) -> ArrayD<f64> {
    uniform_away_from(shape, -2.0, 2.0, &[0.0, -1.0, 1.0], 1e-3, seed)
}

/// Every op of the crate, with the shapes it is checked at.
pub fn suite() -> Vec<Case> {
    let mut c = vec![
        Case::new("add (broadcast)", vec![u(&[2, 3, 4], 1), u(&[3, 1], 2)], |t, v| t.add(v[0], v[1])),
        Case::new("sub (broadcast)", vec![u(&[3, 4], 3), u(&[4], 4)], |t, v| t.sub(v[0], v[1])),
        Case::new("mul (broadcast)", vec![u(&[2, 1, 4], 5), u(&[3, 1], 6)], |t, v| t.mul(v[0], v[1])),
        Case::new("div (broadcast)", vec![u(&[3, 4], 7), pos(&[1, 4], 8)], |t, v| t.div(v[0], v[1])),
        Case::new("maximum", vec![u(&[4, 5], 9), u(&[4, 5], 10)], |t, v| t.maximum(v[0], v[1])),
        Case::new("add_scalar", vec![u(&[3, 3], 11)], |t, v| t.add_scalar(v[0], 0.7)),
        Case::new("mul_scalar", vec![u(&[3, 3], 12)], |t, v| t.mul_scalar(v[0], -1.3)),
        Case::new("rsub_scalar", vec![u(&[3, 3], 13)], |t, v| t.rsub_scalar(2.0, v[0])),
        Case::new("maximum_scalar", vec![kinkless(&[3, 3], 14)], |t, v| t.maximum_scalar(v[0], 0.0)),
        Case::new("neg", vec![u(&[3, 4], 15)], |t, v| t.neg(v[0])),
        Case::new("powf", vec![pos(&[3, 4], 16)], |t, v| t.powf(v[0], 1.7)),
        Case::new("sqrt", vec![pos(&[3, 4], 17)], |t, v| t.sqrt(v[0])),
        Case::new("exp", vec![u(&[3, 4], 18)], |t, v| t.exp(v[0])),
        Case::new("expm1", vec![u(&[3, 4], 19)], |t, v| t.expm1(v[0])),
        Case::new("log", vec![pos(&[3, 4], 20)], |t, v| t.log(v[0])),
        Case::new("log_clamped", vec![pos(&[3, 4], 21)], |t, v| t.log_clamped(v[0], 1e-12)),
        Case::new("sin", vec![u(&[3, 4], 22)], |t, v| t.sin(v[0])),
        Case::new("cos", vec![u(&[3, 4], 23)], |t, v| t.cos(v[0])),
        Case::new("tanh", vec![u(&[3, 4], 24)], |t, v| t.tanh(v[0])),
        Case::new("relu", vec![kinkless(&[4, 5], 25)], |t, v| t.relu(v[0])),
        Case::new("leaky_relu", vec![kinkless(&[4, 5], 26)], |t, v| t.leaky_relu(v[0], 0.2)),
        Case::new("sigmoid", vec![u(&[4, 5], 27)], |t, v| t.sigmoid(v[0])),
        Case::new("softplus", vec![u(&[4, 5], 28)], |t, v| t.softplus(v[0])),
        Case::new("clamp", vec![kinkless(&[4, 5], 29)], |t, v| t.clamp(v[0], -1.0, 1.0)),
        Case::new("matmul", vec![u(&[5, 4], 30), u(&[4, 3], 31)], |t, v| t.matmul(v[0], v[1])),
        Case::new("sum", vec![u(&[3, 4], 32)], |t, v| t.sum(v[0])),
        Case::new("mean", vec![u(&[3, 4], 33)], |t, v| t.mean(v[0])),
        Case::new("sum_axes [0,2]", vec![u(&[2, 3, 4], 34)], |t, v| t.sum_axes(v[0], &[0, 2], false)),
        Case::new("mean_axes [-1] keepdim", vec![u(&[2, 3, 4], 35)], |t, v| t.mean_axes(v[0], &[-1], true)),
        Case::new("reshape", vec![u(&[2, 6], 36)], |t, v| t.reshape(v[0], &[3, 2, 2])),
        Case::new("permute", vec![u(&[2, 3, 4], 37)], |t, v| t.permute(v[0], &[1, 2, 0])),
        Case::new("transpose", vec![u(&[3, 4], 38)], |t, v| t.transpose(v[0], 0, 1)),
        Case::new("broadcast_to", vec![u(&[3, 1], 39)], |t, v| t.broadcast_to(v[0], &[2, 3, 4])),
        Case::new("concat", vec![u(&[2, 3], 40), u(&[2, 2], 41)], |t, v| t.concat(&[v[0], v[1]], 1)),
        Case::new("slice", vec![u(&[4, 5], 42)], |t, v| t.slice(v[0], 1, 1, 4)),
        Case::new("index_select", vec![u(&[5, 3], 43)], |t, v| t.index_select(v[0], 0, &[4, 0, 4, 2])),
        Case::new("positional_encoding L=4", vec![u(&[4, 3], 68)], |t, v| t.positional_encoding(v[0], 4)),
        Case::new("exclusive_cumsum", vec![u(&[3, 6], 44)], |t, v| t.exclusive_cumsum(v[0], -1)),
        Case::new("conv2d s2 p1", vec![u(&[2, 3, 6, 6], 45), u(&[4, 3, 4, 4], 46), u(&[4], 47)], |t, v| {
            t.conv2d(v[0], v[1], v[2], 2, 1)
        }),
        Case::new("conv2d s1 p0", vec![u(&[1, 2, 5, 5], 48), u(&[3, 2, 3, 3], 49), u(&[3], 50)], |t, v| {
            t.conv2d(v[0], v[1], v[2], 1, 0)
        }),
        Case::new("batch_norm_train", vec![u(&[3, 2, 3, 3], 51), pos(&[2], 52), u(&[2], 53)], |t, v| {
            t.batch_norm_train(v[0], v[1], v[2], 1e-5).expect("valid shapes").0
        }),
        Case::new("batch_norm_eval", vec![u(&[3, 2, 3, 3], 54), pos(&[2], 55), u(&[2], 56)], |t, v| {
            let (rm, rv) = (Array1::from(vec![0.2, -0.1]), Array1::from(vec![0.8, 1.4]));
            t.batch_norm_eval(v[0], v[1], v[2], &rm, &rv, 1e-5).expect("valid shapes")
        }),
        Case::new("mse", vec![u(&[4, 3], 57), u(&[4, 3], 58)], |t, v| t.mse(v[0], v[1])),
        Case::new("weighted_mse", vec![u(&[4, 3], 59), u(&[4, 3], 60)], |t, v| {
            t.weighted_mse(v[0], v[1], &uniform(&[4, 1], 0.1, 2.0, 61))
        }),
        Case::new("bce_with_logits", vec![uniform(&[6], -5.0, 5.0, 62)], |t, v| {
            t.bce_with_logits(v[0], &uniform(&[6], 0.0, 1.0, 63))
        }),
    ];
    for (name, act) in [
        ("linear (identity)", Activation::Identity),
        ("linear (relu)", Activation::Relu),
        ("linear (leaky 0.2)", Activation::LeakyRelu(0.2)),
        ("linear (sigmoid)", Activation::Sigmoid),
    ] {
        c.push(Case::new(
            name,
            vec![u(&[6, 4], 64), u(&[4, 3], 65), uniform_away_from(&[3], -0.5, 0.5, &[0.0], 0.05, 66)],
            move |t, v| t.linear(v[0], v[1], v[2], act),
        ));
    }
    c.push(Case::new("composite: volume-render weights", vec![pos(&[2, 5], 67)], |t, v| {
        // w = exp(−excl_cumsum(x)) · (−expm1(−x)), the transmittance form.
        let cs = t.exclusive_cumsum(v[0], -1);
        let n = t.neg(cs);
        let tr = t.exp(n);
        let nx = t.neg(v[0]);
        let e = t.expm1(nx);
        let a = t.neg(e);
        t.mul(tr, a)
    }));
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_case_in_the_suite_passes() {
        let opts = GradcheckOptions::default();
        let cases = suite();
        assert!(cases.len() >= 50);
        for case in &cases {
            let r = case.run(&opts);
            assert!(r.passed(), "{} {}: {r}", case.op, case.shapes());
            assert!(r.max_abs_err() < 1e-7, "{}: suspiciously large FD error {:.2e}", case.op, r.max_abs_err());
        }
    }
}

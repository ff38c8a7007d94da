//! The gradient-check suite: one case per op, run by `svrf gradcheck` and by
//! the test `every_case_in_the_suite_passes`. Each case names the op, its
//! input shapes and a closure; inputs avoid kinks (ReLU at 0, clamp bounds,
//! max ties) so finite differences are valid.

use super::{gradcheck, hvpcheck, uniform, uniform_away_from, GradcheckOptions, GradcheckReport, HvpReport};
use crate::{Tape, Var};
use ndarray::ArrayD;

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
    pub(crate) fn new(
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

    /// Runs the Hessian–vector-product check ([`super::hvp`]); `None` when
    /// an op of the case has no second-order rule.
    pub fn run_second_order(&self, opts: &GradcheckOptions) -> Option<HvpReport> {
        match hvpcheck(|t, v| (self.f)(t, v), &self.inputs, opts) {
            Ok(r) => Some(r),
            Err(crate::Error::NoSecondOrder(_)) => None,
            Err(e) => panic!("{}: {e}", self.op),
        }
    }
}

pub(crate) fn u(shape: &[usize], seed: u64) -> ArrayD<f64> {
    uniform(shape, -1.5, 1.5, seed)
}
pub(crate) fn pos(shape: &[usize], seed: u64) -> ArrayD<f64> {
    uniform(shape, 0.3, 2.0, seed)
}
pub(crate) fn kinkless(shape: &[usize], seed: u64) -> ArrayD<f64> {
    uniform_away_from(shape, -2.0, 2.0, &[0.0, -1.0, 1.0], 1e-3, seed)
}

/// Every op of the crate: the cases each op file exports, in file order.
pub fn suite() -> Vec<Case> {
    crate::ops::gradcheck_cases()
}

/// The ops whose gradients can be differentiated again (they have a graph
/// rule): the second-order section of `svrf gradcheck` runs every case of
/// the suite whose ops all have one. R1 on the discriminator needs these.
pub const SECOND_ORDER_REQUIRED: [&str; 12] = [
    "conv2d",
    "batch_norm_train",
    "leaky_relu",
    "linear",
    "concat",
    "reshape",
    "bce_with_logits",
    "softplus",
    "sigmoid",
    "sum",
    "mean_axes",
    "div",
];
#[cfg(test)]
mod tests {
    use super::*;

    /// Every public `Tape` method of `src/ops/` (read from the source, so a
    /// new op cannot be forgotten), by name.
    fn tape_methods() -> Vec<(String, String)> {
        let root = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/src/ops"));
        let (mut out, mut dirs, mut files) = (Vec::new(), vec![root.clone()], Vec::new());
        // An op family may be a directory of files (`ops/mlp/`).
        while let Some(dir) = dirs.pop() {
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    dirs.push(path)
                } else {
                    files.push(path)
                }
            }
        }
        files.sort();
        for path in files {
            let src = std::fs::read_to_string(&path).unwrap();
            let file = path.strip_prefix(&root).unwrap().to_string_lossy().to_string();
            for chunk in src.split("pub fn ").skip(1) {
                let name: String = chunk.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                let args = chunk.split_once('(').map_or("", |(_, a)| a).trim_start();
                if args.starts_with("&mut self") {
                    out.push((file.clone(), name));
                }
            }
        }
        out
    }

    #[test]
    fn every_op_has_a_gradcheck_case() {
        let cases = suite();
        let covered: std::collections::HashSet<&str> =
            cases.iter().map(|c| c.op.split(' ').next().unwrap_or(c.op)).collect();
        let methods = tape_methods();
        assert!(methods.len() >= 45, "found only {} ops", methods.len());
        let missing: Vec<String> =
            methods.iter().filter(|(_, m)| !covered.contains(m.as_str())).map(|(f, m)| format!("{f}: {m}")).collect();
        assert!(
            missing.is_empty(),
            "ops without a gradient-check case (add one to the op file's gradcheck_cases): {missing:?}"
        );
    }

    /// Every case whose ops have second-order rules passes the H·v check,
    /// and the ops R1 on the discriminator needs are among them.
    #[test]
    fn every_second_order_case_passes_and_covers_what_r1_needs() {
        let opts = super::super::hvp_options();
        let mut covered = std::collections::HashSet::new();
        for case in suite() {
            let Some(r) = case.run_second_order(&opts) else { continue };
            assert!(r.passed(), "{} {}: {} (grad agreement {:.1e})", case.op, case.shapes(), r.hv, r.grad_agreement);
            covered.insert(case.op.split(' ').next().unwrap_or(case.op).to_string());
        }
        for op in SECOND_ORDER_REQUIRED {
            assert!(covered.contains(op), "no passing second-order case for {op}: {covered:?}");
        }
        assert!(covered.len() >= 30, "only {} ops have second-order cases", covered.len());
    }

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

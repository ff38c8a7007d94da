//! Second-order checking: Hessian–vector products against finite
//! differences of gradients, in f64.
//!
//! For `y = f(x₁, …, xₖ)`, a random cotangent r and a random direction
//! v = (v₁, …, vₖ), let `L(x) = ⟨r, f(x)⟩`. Then
//!
//! * **exact** (two passes of our autodiff): `g = grad(L, x)` recorded on the
//!   tape ([`Tape::grad`]), then `backward(Σₖ ⟨gₖ, vₖ⟩)` gives `H·v`;
//! * **numeric**: `H·v ≈ (∇L(x + h·v) − ∇L(x − h·v)) / 2h`, each ∇L by an
//!   ordinary first-order backward.
//!
//! One pair of backward passes checks all of `H·v` at once (PyTorch's
//! `gradgradcheck` and JAX's `check_grads(order=2)` check the same
//! quantity). The central difference of a gradient has truncation error
//! O(h²·f⁗) and rounding error O(ε·|∇L|/h): with h = 1e-5 both are ≈ 1e-11,
//! far below the tolerances. The recorded gradient `g` must also equal the
//! first-order gradient to rounding ([`HvpReport::grad_agreement`]).

use super::{uniform, GradcheckOptions, GradcheckReport, InputReport};
use crate::{Error, Tape, Var};
use ndarray::ArrayD;

/// The outcome of one Hessian–vector-product check.
#[derive(Clone, Debug)]
pub struct HvpReport {
    /// `H·v` against the central difference of gradients, per input.
    pub hv: GradcheckReport,
    /// max |grad(L) recorded on the tape − backward(L)| over all inputs.
    pub grad_agreement: f64,
}

impl HvpReport {
    /// True when `H·v` passes and the recorded gradient equals the
    /// first-order one to 1e-10.
    pub fn passed(&self) -> bool {
        self.hv.passed() && self.grad_agreement <= 1e-10
    }
}

/// ∇⟨r, f(x)⟩ by one first-order backward.
fn first_order(f: &dyn Fn(&mut Tape<f64>, &[Var]) -> Var, x: &[ArrayD<f64>], r: &ArrayD<f64>) -> Vec<ArrayD<f64>> {
    let mut t = Tape::new();
    let vars: Vec<Var> = x.iter().map(|a| t.leaf(a.clone())).collect();
    let y = f(&mut t, &vars);
    let g = t.backward_with(y, r.clone());
    vars.iter().zip(x).map(|(v, a)| g.get(*v).cloned().unwrap_or_else(|| ArrayD::zeros(a.shape()))).collect()
}

/// Checks `H·v` of `⟨r, f(x)⟩` at `inputs` (module docs). `opts.h` is the
/// step along v (1e-5 suits f64). Errors when an op on the path has no
/// second-order rule.
pub fn hvpcheck(
    f: impl Fn(&mut Tape<f64>, &[Var]) -> Var,
    inputs: &[ArrayD<f64>],
    opts: &GradcheckOptions,
) -> Result<HvpReport, Error> {
    let mut t = Tape::new();
    let vars: Vec<Var> = inputs.iter().map(|x| t.leaf(x.clone())).collect();
    let y = f(&mut t, &vars);
    let r = uniform(t.shape(y), -1.0, 1.0, opts.seed);
    let dirs: Vec<ArrayD<f64>> =
        inputs.iter().enumerate().map(|(k, x)| uniform(x.shape(), -1.0, 1.0, opts.seed + 1 + k as u64)).collect();
    let rv = t.constant(r.clone());
    let ry = t.mul(y, rv);
    let l = t.sum(ry);
    let grads = t.grad(l, &vars)?;
    let recorded: Vec<ArrayD<f64>> = grads
        .iter()
        .zip(inputs)
        .map(|(g, x)| g.map_or_else(|| ArrayD::zeros(x.shape()), |g| t.value(g).clone()))
        .collect();
    // s = Σₖ ⟨gₖ, vₖ⟩, whose gradient is H·v.
    let mut s: Option<Var> = None;
    for (g, v) in grads.iter().zip(&dirs) {
        let Some(g) = *g else { continue };
        let vv = t.constant(v.clone());
        let gv = t.mul(g, vv);
        let term = t.sum(gv);
        s = Some(s.map_or(term, |acc| t.add(acc, term)));
    }
    let exact: Vec<ArrayD<f64>> = match s {
        Some(s) if t.requires_grad(s) => {
            let g = t.backward(s);
            vars.iter()
                .zip(inputs)
                .map(|(v, x)| g.get(*v).cloned().unwrap_or_else(|| ArrayD::zeros(x.shape())))
                .collect()
        }
        // A function linear in every input: H = 0.
        _ => inputs.iter().map(|x| ArrayD::zeros(x.shape())).collect(),
    };
    let shifted =
        |sign: f64| -> Vec<ArrayD<f64>> { inputs.iter().zip(&dirs).map(|(x, v)| x + &(v * (sign * opts.h))).collect() };
    let (up, down) = (first_order(&f, &shifted(1.0), &r), first_order(&f, &shifted(-1.0), &r));
    let at_x = first_order(&f, inputs, &r);
    let grad_agreement = recorded.iter().zip(&at_x).map(|(a, b)| super::max_abs_diff(a, b)).fold(0.0, f64::max);
    let reports = exact
        .iter()
        .zip(up.iter().zip(&down))
        .map(|(a, (u, d))| {
            let numeric = (u - d) / (2.0 * opts.h);
            compare(a, &numeric, opts)
        })
        .collect();
    Ok(HvpReport { hv: GradcheckReport { inputs: reports }, grad_agreement })
}

/// Elementwise `|a − n| ≤ atol + rtol·|n|`, with the worst element.
pub(crate) fn compare(analytic: &ArrayD<f64>, numeric: &ArrayD<f64>, opts: &GradcheckOptions) -> InputReport {
    let mut rep = InputReport {
        shape: analytic.shape().to_vec(),
        max_abs_err: 0.0,
        max_rel_err: 0.0,
        worst_index: 0,
        passed: true,
    };
    let mut worst = f64::NEG_INFINITY;
    for (j, (&a, &n)) in analytic.iter().zip(numeric.iter()).enumerate() {
        let abs = (a - n).abs();
        let excess = abs - (opts.atol + opts.rtol * n.abs());
        rep.max_abs_err = rep.max_abs_err.max(abs);
        rep.max_rel_err = rep.max_rel_err.max(abs / n.abs().max(opts.atol));
        if excess.is_nan() || excess > 0.0 {
            rep.passed = false;
        }
        if excess > worst || excess.is_nan() {
            worst = excess;
            rep.worst_index = j;
        }
    }
    rep
}

/// The step and tolerances of the second-order suite.
pub fn hvp_options() -> GradcheckOptions {
    GradcheckOptions { h: 1e-5, ..GradcheckOptions::default() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::arr1;

    /// f(x) = Σ x³: H = diag(6x), so H·v = 6x⊙v exactly — the worked example
    /// of docs/design/autodiff.md, by hand.
    #[test]
    fn cubic_hessian_vector_product_by_hand() {
        let mut t = Tape::<f64>::new();
        let x = t.leaf(arr1(&[1.0, -2.0, 0.5]).into_dyn());
        let x2 = t.mul(x, x);
        let x3 = t.mul(x2, x);
        let f = t.sum(x3);
        let g = t.grad(f, &[x]).unwrap()[0].unwrap();
        assert_eq!(t.value(g).as_slice().unwrap(), &[3.0, 12.0, 0.75], "3x²");
        let v = t.constant(arr1(&[1.0, 1.0, 2.0]).into_dyn());
        let gv = t.mul(g, v);
        let s = t.sum(gv);
        let hv = t.backward(s);
        assert_eq!(hv.get(x).unwrap().as_slice().unwrap(), &[6.0, -12.0, 6.0], "6x⊙v");
    }

    /// The checker fails a wrong second derivative: a custom op whose first
    /// derivative is right but whose graph rule is off by a factor 2.
    #[test]
    fn a_wrong_graph_rule_fails() {
        let f = |t: &mut Tape<f64>, v: &[Var]| {
            let y = t.value(v[0]).mapv(|x| x * x * x);
            let y = t.push("cube", y, &[v[0]], |c| vec![Some(&c.grad * &c.inputs[0].mapv(|x| 3.0 * x * x))]);
            t.with_graph_rule(y, |t, c| {
                let x2 = t.mul(c.inputs[0], c.inputs[0]);
                let d = t.mul_scalar(x2, 6.0); // should be 3x²
                vec![Some(t.mul(c.grad, d))]
            })
        };
        let r = hvpcheck(f, &[arr1(&[0.7, -1.2]).into_dyn()], &hvp_options()).unwrap();
        assert!(!r.passed(), "{:?}", r);
    }

    /// An op without a rule is a clear error naming it.
    #[test]
    fn missing_rule_names_the_op() {
        let f = |t: &mut Tape<f64>, v: &[Var]| {
            let e = t.exclusive_cumsum(v[0], 0);
            t.mul(e, e)
        };
        let e = hvpcheck(f, &[arr1(&[0.7, -1.2]).into_dyn()], &hvp_options()).unwrap_err();
        assert!(e.to_string().contains("exclusive_cumsum"), "{e}");
    }
}

//! Gradient checking: the analytic gradient against central finite
//! differences, in f64.
//!
//! For `y = f(x₁, …, xₖ)` we draw a random cotangent r (uniform in [−1, 1],
//! seeded) and check the vector–Jacobian product: the tape's
//! `∂⟨r, f(x)⟩/∂x` against
//! `(⟨r, f(x + h·eⱼ)⟩ − ⟨r, f(x − h·eⱼ)⟩) / 2h` for every element j of
//! every input. A random r (rather than `sum`, i.e. r = 1) catches
//! transposition and broadcasting bugs that a plain sum hides (PyTorch's
//! `gradcheck` fast mode and JAX's `check_grads` do the same).
//!
//! Pass criterion per element: `|analytic − numeric| ≤ atol + rtol·|numeric|`.
//! Defaults (f64): h = 1e-6, atol = 1e-5, rtol = 1e-3, PyTorch's gradcheck
//! defaults. Why these: the central-difference truncation error is O(h²·f‴)
//! ≈ 1e-12 and the rounding error is O(ε·|f|/h) ≈ 1e-16/1e-6 = 1e-10, so a
//! correct gradient misses by ~1e-10, five orders below atol, while a wrong
//! formula misses by O(1). docs/design/autodiff.md plots the error against h.

pub mod hcurve;
pub mod hvp;

use hvp::compare;
pub mod suite;

pub use hvp::{hvp_options, hvpcheck, HvpReport};

use crate::{Tape, Var};
use ndarray::ArrayD;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// Step and tolerances of a gradient check.
#[derive(Clone, Debug)]
pub struct GradcheckOptions {
    /// Finite-difference step.
    pub h: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Seed of the random cotangent.
    pub seed: u64,
}

impl Default for GradcheckOptions {
    fn default() -> Self {
        GradcheckOptions { h: 1e-6, atol: 1e-5, rtol: 1e-3, seed: 0x5eed }
    }
}

/// The outcome for one input.
#[derive(Clone, Debug)]
pub struct InputReport {
    /// The input's shape.
    pub shape: Vec<usize>,
    /// max |analytic − numeric|.
    pub max_abs_err: f64,
    /// max |analytic − numeric| / max(|numeric|, atol).
    pub max_rel_err: f64,
    /// Flat index of the worst element (by the pass criterion).
    pub worst_index: usize,
    /// Whether every element met `|a − n| ≤ atol + rtol·|n|`.
    pub passed: bool,
}

/// The outcome of a gradient check, one entry per input.
#[derive(Clone, Debug)]
pub struct GradcheckReport {
    pub inputs: Vec<InputReport>,
}

impl GradcheckReport {
    /// True when every input passed.
    pub fn passed(&self) -> bool {
        self.inputs.iter().all(|r| r.passed)
    }
    /// The largest absolute error over all inputs.
    pub fn max_abs_err(&self) -> f64 {
        self.inputs.iter().map(|r| r.max_abs_err).fold(0.0, f64::max)
    }
    /// The largest relative error over all inputs.
    pub fn max_rel_err(&self) -> f64 {
        self.inputs.iter().map(|r| r.max_rel_err).fold(0.0, f64::max)
    }
}

impl fmt::Display for GradcheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, r) in self.inputs.iter().enumerate() {
            writeln!(
                f,
                "input {k} {:?}: max abs err {:.2e}, max rel err {:.2e}, worst at {} — {}",
                r.shape,
                r.max_abs_err,
                r.max_rel_err,
                r.worst_index,
                if r.passed { "pass" } else { "FAIL" }
            )?;
        }
        Ok(())
    }
}

/// ⟨r, f(x)⟩ without recording a graph.
fn project(f: &dyn Fn(&mut Tape<f64>, &[Var]) -> Var, inputs: &[ArrayD<f64>], r: &ArrayD<f64>) -> f64 {
    let mut t = Tape::new();
    t.no_grad(|t| {
        let vars: Vec<Var> = inputs.iter().map(|x| t.leaf(x.clone())).collect();
        let y = f(t, &vars);
        (t.value(y) * r).sum()
    })
}

/// Checks the gradients of `f` at `inputs` (see the module docs).
pub fn gradcheck(
    f: impl Fn(&mut Tape<f64>, &[Var]) -> Var,
    inputs: &[ArrayD<f64>],
    opts: &GradcheckOptions,
) -> GradcheckReport {
    let mut t = Tape::new();
    let vars: Vec<Var> = inputs.iter().map(|x| t.leaf(x.clone())).collect();
    let y = f(&mut t, &vars);
    let r = uniform(t.shape(y), -1.0, 1.0, opts.seed);
    let grads = t.backward_with(y, r.clone());
    let mut reports = Vec::with_capacity(inputs.len());
    let mut probe = inputs.to_vec();
    for (k, x) in inputs.iter().enumerate() {
        let analytic = grads.get(vars[k]).cloned().unwrap_or_else(|| ArrayD::zeros(x.shape()));
        let mut numeric = ArrayD::zeros(x.shape());
        for j in 0..x.len() {
            let x0 = x.as_slice_memory_order().expect("contiguous input")[j];
            probe[k].as_slice_memory_order_mut().expect("contiguous")[j] = x0 + opts.h;
            let up = project(&f, &probe, &r);
            probe[k].as_slice_memory_order_mut().expect("contiguous")[j] = x0 - opts.h;
            let down = project(&f, &probe, &r);
            probe[k].as_slice_memory_order_mut().expect("contiguous")[j] = x0;
            numeric.as_slice_memory_order_mut().expect("fresh")[j] = (up - down) / (2.0 * opts.h);
        }
        reports.push(compare(&analytic, &numeric, opts));
    }
    GradcheckReport { inputs: reports }
}

/// max |aᵢ − bᵢ| over two arrays of one shape (∞ if the shapes differ).
pub fn max_abs_diff(a: &ArrayD<f64>, b: &ArrayD<f64>) -> f64 {
    if a.shape() != b.shape() {
        return f64::INFINITY;
    }
    a.iter().zip(b.iter()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// A seeded array of values uniform in `[lo, hi)`.
pub fn uniform(shape: &[usize], lo: f64, hi: f64, seed: u64) -> ArrayD<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    ArrayD::from_shape_simple_fn(shape, || rng.gen_range(lo..hi))
}

/// Like [`uniform`], but redraws any value within `margin` of a kink, so
/// finite differences never straddle one (ReLU at 0, clamp bounds).
pub fn uniform_away_from(shape: &[usize], lo: f64, hi: f64, kinks: &[f64], margin: f64, seed: u64) -> ArrayD<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    ArrayD::from_shape_simple_fn(shape, || loop {
        let v = rng.gen_range(lo..hi);
        if kinks.iter().all(|k| (v - k).abs() > margin) {
            return v;
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The checker must catch a wrong gradient: a deliberately broken op
    /// (derivative of sin taken as +sin) fails.
    #[test]
    fn a_wrong_gradient_fails_the_check() {
        let x = uniform(&[3, 3], -2.0, 2.0, 1);
        let r =
            gradcheck(|t, v| t.unary("bad_sin", v[0], |x| x.sin(), |x, _| x.sin()), &[x], &GradcheckOptions::default());
        assert!(!r.passed());
        assert!(r.max_abs_err() > 0.1);
    }

    /// A transposition bug that sum() hides is caught by the random
    /// cotangent: y = xᵀ with backward returning the cotangent untransposed
    /// (and reshaped) passes for r = 1 but not for a random r.
    #[test]
    fn random_cotangent_catches_what_sum_hides() {
        let x = uniform(&[2, 3], -1.0, 1.0, 2);
        let buggy = |t: &mut Tape<f64>, v: &[Var]| {
            let y = t.value(v[0]).t().to_owned();
            t.push("bad_transpose", y, &[v[0]], |c| {
                vec![Some(c.grad.as_standard_layout().into_owned().into_shape_with_order(c.inputs[0].shape()).unwrap())]
            })
        };
        assert!(!gradcheck(buggy, std::slice::from_ref(&x), &GradcheckOptions::default()).passed());
        let summed = |t: &mut Tape<f64>, v: &[Var]| {
            let y = buggy(t, v);
            t.sum(y)
        };
        assert!(gradcheck(summed, &[x], &GradcheckOptions::default()).passed());
    }
}

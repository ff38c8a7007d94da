//! The gradient check's own trade-off: the error of a central finite
//! difference against the step h, in f32 and in f64 — the classic V.
//!
//! For f(x + h) − f(x − h) over 2h, Taylor gives a truncation error of
//! h²·|f‴|/6, falling with h, and rounding contributes about ε·|f|/h
//! (ε the machine epsilon), rising as h shrinks. Their sum is smallest near
//! h* ≈ (3ε|f|/|f‴|)^{1/3}: about 5e-3 in f32 (ε = 1.2e-7) and 6e-6 in f64
//! (ε = 2.2e-16), with best errors around ε^{2/3}: 2e-5 in f32 and 4e-11 in
//! f64. That is why the suite checks in f64 with h = 1e-6 (at the bottom of
//! the f64 V, a decade above its rounding wall) and tolerates 1e-5 absolute
//! plus 1e-3 relative: five orders of magnitude above the f64 floor, so a pass
//! is not luck, and still far below any real derivative bug (which is O(1)).
//! In f32 no h gets below ~1e-5, so an f32 gradient check could not tell a
//! small bug from rounding.

use crate::{Float, Tape, Var};
use ndarray::ArrayD;

/// The ops on the curve; each is reduced to a scalar with a fixed cotangent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurveOp {
    Tanh,
    Softplus,
    Matmul,
    /// exp(−exclusive cumsum): volume rendering's transmittance.
    Transmittance,
}

impl CurveOp {
    pub const ALL: [CurveOp; 4] = [CurveOp::Tanh, CurveOp::Softplus, CurveOp::Matmul, CurveOp::Transmittance];

    pub fn name(self) -> &'static str {
        match self {
            CurveOp::Tanh => "tanh",
            CurveOp::Softplus => "softplus",
            CurveOp::Matmul => "matmul",
            CurveOp::Transmittance => "transmittance",
        }
    }

    fn shape(self) -> Vec<usize> {
        match self {
            CurveOp::Matmul => vec![4, 5],
            _ => vec![3, 6],
        }
    }

    /// Σ c ⊙ op(x) on `tape`.
    fn eval<F: Float>(self, tape: &mut Tape<F>, x: Var) -> Var {
        let y = match self {
            CurveOp::Tanh => tape.tanh(x),
            CurveOp::Softplus => tape.softplus(x),
            CurveOp::Matmul => {
                let w = tape.constant(to_f(&super::uniform(&[5, 3], -1.0, 1.0, 11)));
                tape.matmul(x, w)
            }
            CurveOp::Transmittance => {
                let s = tape.mul(x, x);
                let c = tape.exclusive_cumsum(s, 1);
                let n = tape.neg(c);
                tape.exp(n)
            }
        };
        let shape = tape.shape(y).to_vec();
        let c = tape.constant(to_f(&super::uniform(&shape, -1.0, 1.0, 12)));
        let p = tape.mul(y, c);
        tape.sum(p)
    }
}

fn to_f<F: Float>(a: &ArrayD<f64>) -> ArrayD<F> {
    a.mapv(F::c)
}

fn value<F: Float>(op: CurveOp, x: &ArrayD<f64>) -> f64 {
    let mut t = Tape::<F>::new();
    let v = t.constant(to_f(x));
    let l = op.eval(&mut t, v);
    t.value(l)[[]].to_f64().unwrap_or(f64::NAN)
}

/// The exact gradient (reverse mode, f64).
fn analytic(op: CurveOp, x: &ArrayD<f64>) -> ArrayD<f64> {
    let mut t = Tape::<f64>::new();
    let v = t.leaf(x.clone());
    let l = op.eval(&mut t, v);
    t.backward(l).get(v).expect("a gradient").clone()
}

/// max over the input's entries of |central difference in `F` − exact gradient|.
pub fn fd_error<F: Float>(op: CurveOp, h: f64) -> f64 {
    let x = super::uniform(&op.shape(), -1.0, 1.0, 10);
    let exact = analytic(op, &x);
    let mut worst: f64 = 0.0;
    for i in 0..x.len() {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        // x ± h as F represents them, over the nominal 2h, as a check in F
        // computes it (below F's resolution x ± h rounds back to x: FD = 0).
        let xi = F::c(x.as_slice().expect("contiguous")[i]);
        let (hi, lo) = ((xi + F::c(h)).to_f64().unwrap(), (xi - F::c(h)).to_f64().unwrap());
        xp.as_slice_mut().unwrap()[i] = hi;
        xm.as_slice_mut().unwrap()[i] = lo;
        let fd = (value::<F>(op, &xp) - value::<F>(op, &xm)) / (2.0 * h);
        worst = worst.max((fd - exact.as_slice().unwrap()[i]).abs());
    }
    worst
}

/// One point of the curve.
#[derive(Clone, Debug)]
pub struct CurvePoint {
    pub op: &'static str,
    pub precision: &'static str,
    pub h: f64,
    pub max_abs_err: f64,
}

/// h = 10⁻¹ … 10⁻¹², every op, f32 and f64.
pub fn h_curve() -> Vec<CurvePoint> {
    let mut out = Vec::new();
    for op in CurveOp::ALL {
        for k in 1..=12 {
            let h = 10f64.powi(-k);
            out.push(CurvePoint { op: op.name(), precision: "f32", h, max_abs_err: fd_error::<f32>(op, h) });
            out.push(CurvePoint { op: op.name(), precision: "f64", h, max_abs_err: fd_error::<f64>(op, h) });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The V: in each precision the error falls then rises with shrinking
    /// h, its minimum lies where the error analysis puts it (a linear op has
    /// only the rounding arm), and the suite's
    /// h = 1e-6 in f64 is far inside its tolerance.
    #[test]
    fn the_error_is_v_shaped_with_its_minimum_where_theory_puts_it() {
        for op in CurveOp::ALL {
            let hs: Vec<f64> = (1..=12).map(|k| 10f64.powi(-k)).collect();
            for (prec, best_range, floor) in [("f32", (1e-4, 1e-1), 1e-3), ("f64", (1e-8, 1e-3), 1e-8)] {
                let errs: Vec<f64> = hs
                    .iter()
                    .map(|&h| if prec == "f32" { fd_error::<f32>(op, h) } else { fd_error::<f64>(op, h) })
                    .collect();
                let (k, &best) = errs.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).unwrap();
                assert!(best < floor, "{} {prec}: best error {best:e}", op.name());
                assert!(errs[11] > 10.0 * best, "{} {prec}: {errs:?}", op.name());
                if op == CurveOp::Matmul {
                    // Linear in x: no truncation error, no left arm; only rounding, which grows as h shrinks.
                    assert!(errs.windows(2).take(6).all(|w| w[1] >= w[0]), "{prec}: {errs:?}");
                    continue;
                }
                assert!(
                    (best_range.0..=best_range.1).contains(&hs[k]),
                    "{} {prec}: best h {:e} outside {:?} ({errs:?})",
                    op.name(),
                    hs[k],
                    best_range
                );
                // The left (truncation) arm: worse at the largest h.
                assert!(errs[0] > 3.0 * best, "{} {prec}: {errs:?}", op.name());
            }
            assert!(fd_error::<f64>(op, 1e-6) < 1e-7, "the suite's h is far inside its 1e-5 tolerance");
        }
    }
}

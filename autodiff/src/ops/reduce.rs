//! Reductions: sum and mean, over everything or over given axes.
//!
//! `y = Σᵢ xᵢ` has ∂y/∂xᵢ = 1, so backward broadcasts ∂L/∂y back to the
//! input's shape (the adjoint of summing is broadcasting); the mean scales
//! by 1/n.

use super::axis_index;
use crate::check::suite::{u, Case};
use crate::{Float, Tape, Var};
use ndarray::{ArrayD, Axis, IxDyn};

/// Broadcasts a reduced gradient back over the summed axes.
fn unreduce<F: Float>(g: &ArrayD<F>, in_shape: &[usize], axes: &[usize], keepdim: bool, scale: F) -> ArrayD<F> {
    let mut g = g.clone();
    if !keepdim {
        for &ax in axes {
            // Axes are sorted ascending, so earlier insertions shift nothing.
            g = g.insert_axis(Axis(ax));
        }
    }
    let view = g.broadcast(IxDyn(in_shape)).expect("reduced shape broadcasts back");
    if view.len() >= super::PAR_MIN {
        ndarray::Zip::from(&view).par_map_collect(|&v| v * scale)
    } else {
        view.mapv(|v| v * scale)
    }
}

/// Σ xs by pairwise (cascade) summation: halves summed recursively down to
/// blocks of 32 summed in order, so the rounding error grows as
/// O(ε·log n) instead of a running sum's O(ε·n) (Higham 1993). Summing
/// 65,536 f32 copies of 0.1, a running sum is off by 6.2e-4 relative
/// (ndarray's 8-lane sum by 6.5e-5); this by < 3e-7 (docs/design/autodiff.md,
/// "Hard cases").
pub fn pairwise_sum<F: Float>(xs: &[F]) -> F {
    if xs.len() <= 32 {
        return xs.iter().fold(F::zero(), |a, &b| a + b);
    }
    let (a, b) = xs.split_at(xs.len() / 2);
    pairwise_sum(a) + pairwise_sum(b)
}

/// Σ of every element of `x`, pairwise.
fn total<F: Float>(x: &ArrayD<F>) -> F {
    match x.as_slice_memory_order() {
        Some(s) => pairwise_sum(s),
        None => pairwise_sum(x.as_standard_layout().as_slice().expect("standard layout")),
    }
}

impl<F: Float> Tape<F> {
    /// `y = Σ x` over every element (a 0-D result), summed pairwise.
    pub fn sum(&mut self, x: Var) -> Var {
        let s = ArrayD::from_elem(vec![], total(self.value(x)));
        let v = self.push("sum", s, &[x], |c| vec![Some(ArrayD::from_elem(c.inputs[0].shape(), c.grad[[]]))]);
        self.with_graph_rule(v, |t, c| {
            let shape = t.shape(c.inputs[0]).to_vec();
            vec![Some(t.broadcast_to(c.grad, &shape))]
        })
    }

    /// `y = (1/n) Σ x` over every element.
    pub fn mean(&mut self, x: Var) -> Var {
        let n = F::c(self.value(x).len() as f64);
        let s = ArrayD::from_elem(vec![], total(self.value(x)) / n);
        let v = self.push("mean", s, &[x], move |c| vec![Some(ArrayD::from_elem(c.inputs[0].shape(), c.grad[[]] / n))]);
        self.with_graph_rule(v, move |t, c| {
            let shape = t.shape(c.inputs[0]).to_vec();
            let g = t.broadcast_to(c.grad, &shape);
            vec![Some(t.mul_scalar(g, F::one() / n))]
        })
    }

    /// `y = Σ x` over `axes` (negative axes count from the end); `keepdim`
    /// keeps the summed axes with length 1.
    #[track_caller]
    pub fn sum_axes(&mut self, x: Var, axes: &[isize], keepdim: bool) -> Var {
        self.reduce_axes("sum_axes", x, axes, keepdim, false)
    }

    /// `y = mean of x` over `axes`.
    #[track_caller]
    pub fn mean_axes(&mut self, x: Var, axes: &[isize], keepdim: bool) -> Var {
        self.reduce_axes("mean_axes", x, axes, keepdim, true)
    }

    #[track_caller]
    fn reduce_axes(&mut self, op: &'static str, x: Var, axes: &[isize], keepdim: bool, mean: bool) -> Var {
        let xv = self.value(x);
        let mut ax: Vec<usize> = axes.iter().map(|&a| axis_index(op, a, xv.ndim())).collect();
        ax.sort_unstable();
        ax.dedup();
        let count: usize = ax.iter().map(|&a| xv.shape()[a]).product();
        let scale = if mean { F::one() / F::c(count as f64) } else { F::one() };
        let mut y = xv.clone();
        for &a in ax.iter().rev() {
            y = y.sum_axis(Axis(a));
            if keepdim {
                y = y.insert_axis(Axis(a));
            }
        }
        if mean {
            y.mapv_inplace(|v| v * scale);
        }
        let axes = ax.clone();
        let v =
            self.push(op, y, &[x], move |c| vec![Some(unreduce(&c.grad, c.inputs[0].shape(), &ax, keepdim, scale))]);
        // The same map in tape ops: restore the summed axes, broadcast, scale.
        self.with_graph_rule(v, move |t, c| {
            let shape = t.shape(c.inputs[0]).to_vec();
            let kept: Vec<usize> = (0..shape.len()).map(|a| if axes.contains(&a) { 1 } else { shape[a] }).collect();
            let g = t.reshape(c.grad, &kept);
            let g = t.broadcast_to(g, &shape);
            vec![Some(if mean { t.mul_scalar(g, scale) } else { g })]
        })
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![
        Case::new("sum", vec![u(&[3, 4], 32)], |t, v| t.sum(v[0])),
        Case::new("mean", vec![u(&[3, 4], 33)], |t, v| t.mean(v[0])),
        Case::new("sum_axes [0,2]", vec![u(&[2, 3, 4], 34)], |t, v| t.sum_axes(v[0], &[0, 2], false)),
        Case::new("mean_axes [-1] keepdim", vec![u(&[2, 3, 4], 35)], |t, v| t.mean_axes(v[0], &[-1], true)),
    ];
    c
}

#[cfg(test)]
mod tests {
    use crate::check::{gradcheck, uniform, GradcheckOptions};

    #[test]
    fn gradcheck_reductions() {
        let x = uniform(&[2, 3, 4], -1.0, 1.0, 1);
        let o = GradcheckOptions::default();
        assert!(gradcheck(|t, v| t.sum(v[0]), std::slice::from_ref(&x), &o).passed());
        assert!(gradcheck(|t, v| t.mean(v[0]), std::slice::from_ref(&x), &o).passed());
        for keep in [false, true] {
            for axes in [&[0isize][..], &[1], &[-1], &[0, 2], &[2, 0, 1]] {
                let r = gradcheck(|t, v| t.sum_axes(v[0], axes, keep), std::slice::from_ref(&x), &o);
                assert!(r.passed(), "sum_axes {axes:?} keep={keep}: {r}");
                let r = gradcheck(|t, v| t.mean_axes(v[0], axes, keep), std::slice::from_ref(&x), &o);
                assert!(r.passed(), "mean_axes {axes:?} keep={keep}: {r}");
            }
        }
    }

    #[test]
    fn mean_axes_values() {
        let mut t = crate::Tape::<f64>::new();
        let x = t.leaf(ndarray::arr2(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]).into_dyn());
        let m = t.mean_axes(x, &[1], false);
        assert_eq!(t.value(m).as_slice().unwrap(), &[2.0, 5.0]);
        let k = t.sum_axes(x, &[0], true);
        assert_eq!(t.value(k).shape(), &[1, 3]);
    }
}

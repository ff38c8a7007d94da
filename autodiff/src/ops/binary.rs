//! Elementwise binary ops with numpy broadcasting, and their scalar forms.
//!
//! For `z = f(a, b)` broadcast to a common shape, backward computes the
//! elementwise partials at that shape and then sums them back to each
//! input's own shape ([`sum_to_shape`]), the adjoint of broadcasting.

use super::{broadcast_zip, map, sum_into_shape, sum_to_shape, zip_assign, zip_map};
use crate::check::suite::{kinkless, pos, u, Case};
use crate::{Float, Tape, Var};
use ndarray::{ArrayD, IxDyn};

/// Expands `x` to `shape` (owned), for partials that need both operands.
fn expand<F: Float>(x: &ArrayD<F>, shape: &[usize]) -> ArrayD<F> {
    if x.shape() == shape {
        x.clone()
    } else {
        x.broadcast(IxDyn(shape)).expect("checked").to_owned()
    }
}

impl<F: Float> Tape<F> {
    /// `z = a + b`; ∂z/∂a = 1, ∂z/∂b = 1.
    #[track_caller]
    pub fn add(&mut self, a: Var, b: Var) -> Var {
        let z = broadcast_zip("add", self.value(a), self.value(b), |x, y| x + y);
        let v = self.push("add", z, &[a, b], |c| {
            let (sa, sb) = (c.inputs[0].shape(), c.inputs[1].shape());
            // b's side first: it reads the cotangent, which then becomes a's (no copy).
            let gb = c.needs_grad[1].then(|| sum_to_shape(&c.grad, sb));
            vec![c.needs_grad[0].then(|| sum_into_shape(c.grad, sa)), gb]
        });
        self.with_graph_rule(v, |t, c| {
            let (sa, sb) = (t.shape(c.inputs[0]).to_vec(), t.shape(c.inputs[1]).to_vec());
            vec![
                c.needs_grad[0].then(|| t.sum_to_shape(c.grad, &sa)),
                c.needs_grad[1].then(|| t.sum_to_shape(c.grad, &sb)),
            ]
        })
    }

    /// `z = a − b`; ∂z/∂a = 1, ∂z/∂b = −1.
    #[track_caller]
    pub fn sub(&mut self, a: Var, b: Var) -> Var {
        let z = broadcast_zip("sub", self.value(a), self.value(b), |x, y| x - y);
        let v = self.push("sub", z, &[a, b], |c| {
            let (sa, sb) = (c.inputs[0].shape(), c.inputs[1].shape());
            let gb = c.needs_grad[1].then(|| -sum_to_shape(&c.grad, sb));
            vec![c.needs_grad[0].then(|| sum_into_shape(c.grad, sa)), gb]
        });
        self.with_graph_rule(v, |t, c| {
            let (sa, sb) = (t.shape(c.inputs[0]).to_vec(), t.shape(c.inputs[1]).to_vec());
            let ga = c.needs_grad[0].then(|| t.sum_to_shape(c.grad, &sa));
            let gb = c.needs_grad[1].then(|| {
                let s = t.sum_to_shape(c.grad, &sb);
                t.neg(s)
            });
            vec![ga, gb]
        })
    }

    /// `z = a·b`; ∂z/∂a = b, ∂z/∂b = a.
    #[track_caller]
    pub fn mul(&mut self, a: Var, b: Var) -> Var {
        let z = broadcast_zip("mul", self.value(a), self.value(b), |x, y| x * y);
        let v = self.push("mul", z, &[a, b], |c| {
            let (a, b) = (c.inputs[0], c.inputs[1]);
            // ḡ·a into a new array, then ḡ·b in the cotangent's own buffer.
            let gb = c.needs_grad[1].then(|| sum_into_shape(broadcast_zip("mul", &c.grad, a, |g, x| g * x), b.shape()));
            let ga = c.needs_grad[0].then(|| {
                let mut g = c.grad;
                zip_assign(&mut g, b, |g, y| g * y);
                sum_into_shape(g, a.shape())
            });
            vec![ga, gb]
        });
        self.with_graph_rule(v, |t, c| {
            let (a, b) = (c.inputs[0], c.inputs[1]);
            let side = |t: &mut Tape<F>, other: Var, own: Var| {
                let shape = t.shape(own).to_vec();
                let p = t.mul(c.grad, other);
                t.sum_to_shape(p, &shape)
            };
            vec![c.needs_grad[0].then(|| side(t, b, a)), c.needs_grad[1].then(|| side(t, a, b))]
        })
    }

    /// `z = a / b`; ∂z/∂a = 1/b, ∂z/∂b = −a/b² = −z/b.
    #[track_caller]
    pub fn div(&mut self, a: Var, b: Var) -> Var {
        let z = broadcast_zip("div", self.value(a), self.value(b), |x, y| x / y);
        let v = self.push("div", z, &[a, b], |c| {
            let (a, b) = (c.inputs[0], c.inputs[1]);
            // q = ḡ/b in the cotangent's buffer.
            let mut q = c.grad;
            zip_assign(&mut q, b, |g, y| g / y);
            let gb = c.needs_grad[1].then(|| sum_into_shape(zip_map(&q, c.output, |q, z| -q * z), b.shape()));
            vec![c.needs_grad[0].then(|| sum_into_shape(q, a.shape())), gb]
        });
        // ∂a = ḡ/b, ∂b = −(ḡ/b)·z.
        self.with_graph_rule(v, |t, c| {
            let (a, b) = (c.inputs[0], c.inputs[1]);
            let (sa, sb) = (t.shape(a).to_vec(), t.shape(b).to_vec());
            let q = t.div(c.grad, b);
            let gb = c.needs_grad[1].then(|| {
                let qz = t.mul(q, c.output);
                let s = t.sum_to_shape(qz, &sb);
                t.neg(s)
            });
            vec![c.needs_grad[0].then(|| t.sum_to_shape(q, &sa)), gb]
        })
    }

    /// `z = max(a, b)` elementwise. ∂z/∂a = 1 where a > b, 0 where a < b;
    /// at ties each side gets ½ (the subgradient PyTorch's `maximum` uses).
    #[track_caller]
    pub fn maximum(&mut self, a: Var, b: Var) -> Var {
        let z = broadcast_zip("maximum", self.value(a), self.value(b), |x, y| x.max(y));
        self.push("maximum", z, &[a, b], |c| {
            let (a, b) = (c.inputs[0], c.inputs[1]);
            let s = c.grad.shape();
            let (ax, bx) = (expand(a, s), expand(b, s));
            let half = F::c(0.5);
            let share = |x: F, y: F| {
                if x > y {
                    F::one()
                } else if x < y {
                    F::zero()
                } else {
                    half
                }
            };
            let wa = zip_map(&ax, &bx, share);
            vec![
                c.needs_grad[0].then(|| sum_to_shape(&zip_map(&c.grad, &wa, |g, w| g * w), a.shape())),
                c.needs_grad[1].then(|| sum_to_shape(&zip_map(&c.grad, &wa, |g, w| g * (F::one() - w)), b.shape())),
            ]
        })
    }

    /// `z = a + k` for a scalar k; ∂z/∂a = 1.
    pub fn add_scalar(&mut self, a: Var, k: F) -> Var {
        let z = map(self.value(a), |x| x + k);
        let v = self.push("add_scalar", z, &[a], |c| vec![Some(c.grad)]);
        self.with_graph_rule(v, |_, c| vec![Some(c.grad)])
    }

    /// `z = k·a` for a scalar k; ∂z/∂a = k.
    pub fn mul_scalar(&mut self, a: Var, k: F) -> Var {
        let z = map(self.value(a), |x| x * k);
        let v = self.push("mul_scalar", z, &[a], move |c| vec![Some(map(&c.grad, |g| g * k))]);
        self.with_graph_rule(v, move |t, c| vec![Some(t.mul_scalar(c.grad, k))])
    }

    /// `z = k − a` for a scalar k; ∂z/∂a = −1.
    pub fn rsub_scalar(&mut self, k: F, a: Var) -> Var {
        let z = map(self.value(a), |x| k - x);
        let v = self.push("rsub_scalar", z, &[a], |c| vec![Some(map(&c.grad, |g| -g))]);
        self.with_graph_rule(v, |t, c| vec![Some(t.neg(c.grad))])
    }

    /// `z = a / k` for a scalar k; ∂z/∂a = 1/k.
    pub fn div_scalar(&mut self, a: Var, k: F) -> Var {
        self.mul_scalar(a, F::one() / k)
    }

    /// `z = max(a, k)` for a scalar k; ∂z/∂a = 1 where a > k, ½ at a = k, else 0.
    pub fn maximum_scalar(&mut self, a: Var, k: F) -> Var {
        let z = map(self.value(a), |x| x.max(k));
        self.push("maximum_scalar", z, &[a], move |c| {
            let half = F::c(0.5);
            let w = map(c.inputs[0], |x| {
                if x > k {
                    F::one()
                } else if x < k {
                    F::zero()
                } else {
                    half
                }
            });
            vec![Some(zip_map(&c.grad, &w, |g, w| g * w))]
        })
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![
        Case::new("add (broadcast)", vec![u(&[2, 3, 4], 1), u(&[3, 1], 2)], |t, v| t.add(v[0], v[1])),
        Case::new("sub (broadcast)", vec![u(&[3, 4], 3), u(&[4], 4)], |t, v| t.sub(v[0], v[1])),
        Case::new("mul (broadcast)", vec![u(&[2, 1, 4], 5), u(&[3, 1], 6)], |t, v| t.mul(v[0], v[1])),
        Case::new("div (broadcast)", vec![u(&[3, 4], 7), pos(&[1, 4], 8)], |t, v| t.div(v[0], v[1])),
        Case::new("maximum", vec![u(&[4, 5], 9), u(&[4, 5], 10)], |t, v| t.maximum(v[0], v[1])),
        Case::new("add_scalar", vec![u(&[3, 3], 11)], |t, v| t.add_scalar(v[0], 0.7)),
        Case::new("mul_scalar", vec![u(&[3, 3], 12)], |t, v| t.mul_scalar(v[0], -1.3)),
        Case::new("div_scalar (composite)", vec![u(&[3, 3], 70)], |t, v| t.div_scalar(v[0], 0.4)),
        Case::new("rsub_scalar", vec![u(&[3, 3], 13)], |t, v| t.rsub_scalar(2.0, v[0])),
        Case::new("maximum_scalar", vec![kinkless(&[3, 3], 14)], |t, v| t.maximum_scalar(v[0], 0.0)),
    ];
    c
}

#[cfg(test)]
mod tests {
    use crate::check::{gradcheck, uniform, GradcheckOptions};
    use crate::Tape;
    use ndarray::ArrayD;

    fn check2(shape_a: &[usize], shape_b: &[usize], f: fn(&mut Tape<f64>, crate::Var, crate::Var) -> crate::Var) {
        let a = uniform(shape_a, -2.0, 2.0, 1);
        let b = uniform(shape_b, 0.5, 2.0, 2);
        let r = gradcheck(|t, x| f(t, x[0], x[1]), &[a, b], &GradcheckOptions::default());
        assert!(r.passed(), "{r}");
    }

    #[test]
    fn gradcheck_binary_ops_with_broadcasting() {
        for (sa, sb) in [(&[3, 4][..], &[3, 4][..]), (&[2, 3, 4], &[4]), (&[3, 1], &[1, 4]), (&[5], &[])] {
            check2(sa, sb, |t, a, b| t.add(a, b));
            check2(sa, sb, |t, a, b| t.sub(a, b));
            check2(sa, sb, |t, a, b| t.mul(a, b));
            check2(sa, sb, |t, a, b| t.div(a, b));
            check2(sa, sb, |t, a, b| t.maximum(a, b));
        }
    }

    #[test]
    fn gradcheck_scalar_ops() {
        let a = uniform(&[3, 5], -2.0, 2.0, 3);
        let o = GradcheckOptions::default();
        for f in [
            (|t: &mut Tape<f64>, x: crate::Var| t.add_scalar(x, 1.5)) as fn(&mut Tape<f64>, crate::Var) -> crate::Var,
            |t, x| t.mul_scalar(x, -3.0),
            |t, x| t.rsub_scalar(2.0, x),
            |t, x| t.div_scalar(x, 4.0),
            |t, x| t.maximum_scalar(x, 0.3),
        ] {
            let r = gradcheck(|t, x| f(t, x[0]), std::slice::from_ref(&a), &o);
            assert!(r.passed(), "{r}");
        }
    }

    #[test]
    fn maximum_splits_ties() {
        let mut t = Tape::<f64>::new();
        let a = t.leaf(ArrayD::from_elem(vec![1], 2.0));
        let b = t.leaf(ArrayD::from_elem(vec![1], 2.0));
        let m = t.maximum(a, b);
        let s = t.sum(m);
        let g = t.backward(s);
        assert_eq!(g.get(a).unwrap()[[0]], 0.5);
        assert_eq!(g.get(b).unwrap()[[0]], 0.5);
    }

    #[test]
    #[should_panic(expected = "add: cannot broadcast shapes [2, 3] and [4]")]
    fn mismatched_shapes_name_the_op_and_both_shapes() {
        let mut t = Tape::<f32>::new();
        let a = t.leaf(ArrayD::zeros(vec![2, 3]));
        let b = t.leaf(ArrayD::zeros(vec![4]));
        t.add(a, b);
    }
}

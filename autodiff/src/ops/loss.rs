//! Losses as single fused nodes: mse, weighted mse, bce_with_logits.

use super::activation::{stable_sigmoid, stable_softplus};
use super::zip_map;
use crate::check::suite::{u, Case};
use crate::check::uniform;
use crate::{Float, Tape, Var};
use ndarray::{ArrayD, IxDyn, Zip};

#[track_caller]
fn same_shape(op: &str, a: &[usize], b: &[usize]) {
    assert!(a == b, "{op}: prediction shape {a:?} differs from target shape {b:?}");
}

impl<F: Float> Tape<F> {
    /// `L = (1/N) Σ (pᵢ − tᵢ)²`; ∂L/∂p = 2(p − t)/N, ∂L/∂t = −∂L/∂p.
    #[track_caller]
    pub fn mse(&mut self, pred: Var, target: Var) -> Var {
        same_shape("mse", self.shape(pred), self.shape(target));
        let n = F::c(self.value(pred).len() as f64);
        let d = self.value(pred) - self.value(target);
        let l = d.iter().map(|&v| v * v).sum::<F>() / n;
        let v = self.push("mse", ArrayD::from_elem(vec![], l), &[pred, target], move |c| {
            let k = F::c(2.0) * c.grad[[]] / n;
            let dp = zip_map(c.inputs[0], c.inputs[1], |p, t| k * (p - t));
            let dt = c.needs_grad[1].then(|| dp.mapv(|v| -v));
            vec![c.needs_grad[0].then_some(dp), dt]
        });
        self.with_graph_rule(v, move |t, c| {
            let d = t.sub(c.inputs[0], c.inputs[1]);
            let d = t.mul_scalar(d, F::c(2.0) / n);
            let dp = t.mul(c.grad, d);
            let dt = c.needs_grad[1].then(|| t.neg(dp));
            vec![c.needs_grad[0].then_some(dp), dt]
        })
    }

    /// `L = (1/N) Σ wᵢ (pᵢ − tᵢ)²`, the paper's eq. (5); the weights
    /// broadcast against p (for eq. 6's per-pixel weights, shape `[H, W, 1]`
    /// against `[H, W, 3]`, say) and get no gradient.
    /// ∂L/∂p = 2wᵢ(pᵢ − tᵢ)/N.
    #[track_caller]
    pub fn weighted_mse(&mut self, pred: Var, target: Var, weights: &ArrayD<F>) -> Var {
        same_shape("weighted_mse", self.shape(pred), self.shape(target));
        let shape = self.shape(pred).to_vec();
        let w = weights
            .broadcast(IxDyn(&shape))
            .unwrap_or_else(|| panic!("weighted_mse: weights {:?} do not broadcast to {shape:?}", weights.shape()))
            .to_owned();
        let n = F::c(shape.iter().product::<usize>() as f64);
        let mut l = F::zero();
        Zip::from(self.value(pred)).and(self.value(target)).and(&w).for_each(|&p, &t, &w| l += w * (p - t) * (p - t));
        self.push("weighted_mse", ArrayD::from_elem(vec![], l / n), &[pred, target], move |c| {
            let k = F::c(2.0) * c.grad[[]] / n;
            let mut dp = zip_map(c.inputs[0], c.inputs[1], |p, t| k * (p - t));
            dp *= &w;
            let dt = c.needs_grad[1].then(|| dp.mapv(|v| -v));
            vec![c.needs_grad[0].then_some(dp), dt]
        })
    }

    /// Binary cross-entropy on logits x against labels y ∈ [0, 1], mean over
    /// all elements: `ℓ = max(x, 0) − x·y + ln1p(e^−|x|)`, which equals
    /// `softplus(x) − x·y` and never overflows. ∂ℓ/∂x = σ(x) − y (finite at
    /// any logit); the labels get no gradient.
    #[track_caller]
    pub fn bce_with_logits(&mut self, logits: Var, labels: &ArrayD<F>) -> Var {
        same_shape("bce_with_logits", self.shape(logits), labels.shape());
        let n = F::c(labels.len() as f64);
        let l =
            Zip::from(self.value(logits)).and(labels).fold(F::zero(), |acc, &x, &y| acc + stable_softplus(x) - x * y)
                / n;
        let (y, labels) = (labels.clone(), labels.clone());
        let v = self.push("bce_with_logits", ArrayD::from_elem(vec![], l), &[logits], move |c| {
            let k = c.grad[[]] / n;
            vec![Some(zip_map(c.inputs[0], &y, |x, y| k * (stable_sigmoid(x) - y)))]
        });
        // ∂x = ḡ·(σ(x) − y)/N: the stable sigmoid keeps ∂²ℓ/∂x² = σ(1 − σ) finite at any logit.
        self.with_graph_rule(v, move |t, c| {
            let s = t.sigmoid(c.inputs[0]);
            let y = t.constant(labels.clone());
            let d = t.sub(s, y);
            let d = t.mul_scalar(d, F::one() / n);
            vec![Some(t.mul(c.grad, d))]
        })
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![
        Case::new("mse", vec![u(&[4, 3], 57), u(&[4, 3], 58)], |t, v| t.mse(v[0], v[1])),
        Case::new("weighted_mse", vec![u(&[4, 3], 59), u(&[4, 3], 60)], |t, v| {
            t.weighted_mse(v[0], v[1], &uniform(&[4, 1], 0.1, 2.0, 61))
        }),
        Case::new("bce_with_logits", vec![uniform(&[6], -5.0, 5.0, 62)], |t, v| {
            t.bce_with_logits(v[0], &uniform(&[6], 0.0, 1.0, 63))
        }),
    ];
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, uniform, GradcheckOptions};

    #[test]
    fn gradcheck_losses() {
        let p = uniform(&[4, 3], -1.0, 1.0, 1);
        let t = uniform(&[4, 3], -1.0, 1.0, 2);
        let w = uniform(&[4, 1], 0.1, 2.0, 3);
        let o = GradcheckOptions::default();
        let r = gradcheck(|tp, v| tp.mse(v[0], v[1]), &[p.clone(), t.clone()], &o);
        assert!(r.passed(), "mse: {r}");
        let r = gradcheck(|tp, v| tp.weighted_mse(v[0], v[1], &w), &[p.clone(), t.clone()], &o);
        assert!(r.passed(), "weighted_mse: {r}");
        let labels = uniform(&[4, 3], 0.0, 1.0, 4);
        let r = gradcheck(|tp, v| tp.bce_with_logits(v[0], &labels), &[p.mapv(|x| 4.0 * x)], &o);
        assert!(r.passed(), "bce_with_logits: {r}");
    }

    /// Hard case: BCE with logits ±1e4 against labels 0 and 1 is finite and
    /// equals the exact values: ℓ(1e4, 1) = 0, ℓ(−1e4, 1) = 1e4,
    /// ℓ(1e4, 0) = 1e4, ℓ(−1e4, 0) = 0; gradients (σ(x) − y)/N are 0 or ±1/N.
    #[test]
    fn bce_with_logits_at_plus_minus_1e4() {
        fn run<F: Float>() -> (f64, Vec<f64>) {
            let xs = [F::c(1e4), F::c(-1e4), F::c(1e4), F::c(-1e4)];
            let ys = [F::one(), F::one(), F::zero(), F::zero()];
            let mut t = Tape::<F>::new();
            let x = t.leaf(ndarray::arr1(&xs).into_dyn());
            let l = t.bce_with_logits(x, &ndarray::arr1(&ys).into_dyn());
            let lv = t.value(l)[[]].f64();
            (lv, t.backward(l).get(x).unwrap().iter().map(|v| v.f64()).collect())
        }
        for (l, g) in [run::<f64>(), run::<f32>()] {
            approx::assert_relative_eq!(l, 2e4 / 4.0, max_relative = 1e-7);
            assert_eq!(g, vec![0.0, -0.25, 0.25, 0.0]);
        }
    }

    #[test]
    fn weighted_mse_with_uniform_weights_is_mse() {
        let p = uniform(&[5, 3], -1.0, 1.0, 5);
        let q = uniform(&[5, 3], -1.0, 1.0, 6);
        let mut t = Tape::<f64>::new();
        let (a, b) = (t.leaf(p), t.constant(q));
        let m = t.mse(a, b);
        let w = t.weighted_mse(a, b, &ArrayD::ones(vec![1]));
        approx::assert_relative_eq!(t.value(m)[[]], t.value(w)[[]], max_relative = 1e-14);
    }
}

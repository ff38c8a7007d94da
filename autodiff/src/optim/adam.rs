//! Adam (Kingma & Ba 2015, Alg. 1) with PyTorch's defaults and formula:
//! `g ← g + λθ` (L2 weight decay, optional), `m ← β₁m + (1−β₁)g`,
//! `v ← β₂v + (1−β₂)g²`, `m̂ = m/(1−β₁ᵗ)`, `v̂ = v/(1−β₂ᵗ)`,
//! `θ ← θ − lr·m̂/(√v̂ + ε)`, t counted from 1.

use crate::io::TensorFile;
use crate::nn::{ParamId, ParamStore};
use crate::{Error, Float, Gradients};
use ndarray::{ArrayD, Zip};
use std::path::Path;

/// Adam's hyper-parameters and state.
#[derive(Clone, Debug)]
pub struct Adam<F> {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
    /// Steps taken (t).
    pub t: u64,
    m: Vec<Option<ArrayD<F>>>,
    v: Vec<Option<ArrayD<F>>>,
}

impl<F: Float> Adam<F> {
    /// PyTorch's defaults, `betas = (0.9, 0.999)`, `eps = 1e-8`, no weight decay.
    pub fn new(lr: f64) -> Self {
        Adam { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, weight_decay: 0.0, t: 0, m: Vec::new(), v: Vec::new() }
    }

    /// With L2 weight decay λ (added to the gradient, as `torch.optim.Adam`).
    pub fn with_weight_decay(mut self, wd: f64) -> Self {
        self.weight_decay = wd;
        self
    }

    /// One update of every trainable parameter of `store` that has a
    /// gradient, at learning rate `self.lr`. Gradients of other stores'
    /// parameters (a discriminator's, on the same tape) are left alone.
    pub fn step(&mut self, store: &mut ParamStore<F>, grads: &Gradients<F>) {
        self.t += 1;
        let t = self.t as i32;
        let (b1, b2) = (F::c(self.beta1), F::c(self.beta2));
        let bc1 = F::c(1.0 - self.beta1.powi(t));
        let bc2 = F::c(1.0 - self.beta2.powi(t));
        let (lr, eps, wd) = (F::c(self.lr), F::c(self.eps), F::c(self.weight_decay));
        let one = F::one();
        for (id, g) in grads.params() {
            if !store.owns(id) || !store.is_trainable(id) {
                continue;
            }
            let k = id.index;
            if self.m.len() <= k {
                self.m.resize(k + 1, None);
                self.v.resize(k + 1, None);
            }
            let shape = store.value(id).shape().to_vec();
            let m = self.m[k].get_or_insert_with(|| ArrayD::zeros(shape.clone()));
            let v = self.v[k].get_or_insert_with(|| ArrayD::zeros(shape));
            let p = store.value_mut(id);
            let update = |p: &mut F, &g: &F, m: &mut F, v: &mut F| {
                let g = g + wd * *p;
                *m = b1 * *m + (one - b1) * g;
                *v = b2 * *v + (one - b2) * g * g;
                let mhat = *m / bc1;
                let vhat = *v / bc2;
                *p -= lr * mhat / (vhat.sqrt() + eps);
            };
            let z = Zip::from(p).and(g).and(m).and(v);
            if shape_len(g) >= crate::ops::PAR_MIN {
                z.par_for_each(update);
            } else {
                z.for_each(update);
            }
        }
    }

    /// The state as named tensors (`{prefix}m/<param>`, `{prefix}v/<param>`)
    /// plus the step count, for a checkpoint.
    pub fn to_tensors(&self, store: &ParamStore<F>, prefix: &str) -> Vec<(String, ArrayD<F>)> {
        let mut out = Vec::new();
        for id in store.ids() {
            if let (Some(Some(m)), Some(Some(v))) = (self.m.get(id.index), self.v.get(id.index)) {
                out.push((format!("{prefix}m/{}", store.name(id)), m.clone()));
                out.push((format!("{prefix}v/{}", store.name(id)), v.clone()));
            }
        }
        out
    }

    /// Restores state written by [`Self::to_tensors`]; `t` comes from the
    /// checkpoint's metadata.
    pub fn load_tensors(
        &mut self,
        store: &ParamStore<F>,
        file: &TensorFile<F>,
        prefix: &str,
        t: u64,
        path: &Path,
    ) -> Result<(), Error> {
        self.t = t;
        self.m = vec![None; store.len()];
        self.v = vec![None; store.len()];
        for id in store.ids() {
            let name = store.name(id);
            for (slot, kind) in [(&mut self.m, "m"), (&mut self.v, "v")] {
                if let Some(a) = file.get(&format!("{prefix}{kind}/{name}")) {
                    if a.shape() != store.value(id).shape() {
                        return Err(Error::Format {
                            path: path.to_path_buf(),
                            msg: format!(
                                "Adam state {kind}/{name} has shape {:?}, parameter has {:?}",
                                a.shape(),
                                store.value(id).shape()
                            ),
                        });
                    }
                    slot[id.index] = Some(a.clone());
                }
            }
        }
        Ok(())
    }

    /// The first moment of a parameter, if it has been updated.
    pub fn first_moment(&self, id: ParamId) -> Option<&ArrayD<F>> {
        self.m.get(id.index).and_then(|m| m.as_ref())
    }
}

fn shape_len<F>(a: &ArrayD<F>) -> usize {
    a.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Tape;
    use ndarray::arr1;

    fn step_once(lr: f64, x0: &[f64], grad_scale: f64) -> (Vec<f64>, Vec<f32>) {
        fn run<F: Float>(lr: f64, x0: &[f64], k: f64) -> Vec<f64> {
            let mut s = ParamStore::<F>::new();
            let id = s.add("x", arr1(&x0.iter().map(|&v| F::c(v)).collect::<Vec<_>>()).into_dyn());
            let mut adam = Adam::new(lr);
            for _ in 0..3 {
                let mut t = Tape::new();
                let x = t.param(&s, id);
                let y = t.mul_scalar(x, F::c(k)); // ∂/∂x Σ k·x = k
                let l = t.sum(y);
                let g = t.backward(l);
                adam.step(&mut s, &g);
            }
            s.value(id).iter().map(|v| v.f64()).collect()
        }
        let a = run::<f64>(lr, x0, grad_scale);
        let b = run::<f32>(lr, x0, grad_scale).into_iter().map(|v| v as f32).collect();
        (a, b)
    }

    /// The first step moves each parameter by ≈ lr·sign(g).
    #[test]
    fn first_step_is_lr_times_sign() {
        let mut s = ParamStore::<f64>::new();
        let id = s.add("x", arr1(&[1.0, -1.0]).into_dyn());
        let mut adam = Adam::new(0.01);
        let mut t = Tape::new();
        let x = t.param(&s, id);
        let w = t.constant(arr1(&[3.0, -0.001]).into_dyn());
        let y = t.mul(x, w);
        let l = t.sum(y);
        let g = t.backward(l);
        adam.step(&mut s, &g);
        approx::assert_relative_eq!(s.value(id)[[0]], 1.0 - 0.01, max_relative = 1e-6);
        approx::assert_relative_eq!(s.value(id)[[1]], -1.0 + 0.01, max_relative = 1e-4);
    }

    /// Hard case: zero gradients leave parameters exactly where they are
    /// (m = v = 0 ⇒ update 0/(0 + ε) = 0), with no NaN.
    #[test]
    fn zero_gradients_change_nothing() {
        let (a, b) = step_once(1e-3, &[0.5, -2.0], 0.0);
        assert_eq!(a, vec![0.5, -2.0]);
        assert_eq!(b, vec![0.5, -2.0]);
    }

    /// Hard case: very large (1e6) and very small (1e-30) learning rates stay
    /// finite, and f32 matches the f64 reference.
    #[test]
    fn extreme_learning_rates_stay_finite() {
        for lr in [1e6, 1e-30] {
            let (a, b) = step_once(lr, &[0.5, -2.0], 0.7);
            for (x, y) in a.iter().zip(&b) {
                assert!(x.is_finite() && y.is_finite());
                approx::assert_relative_eq!(*x, *y as f64, max_relative = 1e-5);
            }
            if lr > 1.0 {
                // Three steps of ≈ lr·sign(g).
                approx::assert_relative_eq!(a[0], 0.5 - 3.0 * lr, max_relative = 1e-3);
            } else {
                assert_eq!(a, vec![0.5, -2.0]);
            }
        }
    }

    #[test]
    fn weight_decay_adds_l2_gradient() {
        let mut s = ParamStore::<f64>::new();
        let id = s.add("x", arr1(&[2.0]).into_dyn());
        let mut adam = Adam::new(0.1).with_weight_decay(0.5);
        let mut t = Tape::new();
        let x = t.param(&s, id);
        let z = t.mul_scalar(x, 0.0);
        let l = t.sum(z);
        let g = t.backward(l);
        adam.step(&mut s, &g);
        // g = 0 + 0.5·2 = 1 > 0, so the first step is −lr.
        approx::assert_relative_eq!(s.value(id)[[0]], 1.9, max_relative = 1e-6);
    }
}

//! SGD with momentum, PyTorch's formula: `b ← μb + g` (b = g at the first
//! step), `θ ← θ − lr·b`.

use crate::nn::ParamStore;
use crate::{Float, Gradients};
use ndarray::{ArrayD, Zip};

/// Plain SGD (`momentum = 0`) or SGD with momentum.
#[derive(Clone, Debug)]
pub struct Sgd<F> {
    pub lr: f64,
    pub momentum: f64,
    buf: Vec<Option<ArrayD<F>>>,
}

impl<F: Float> Sgd<F> {
    /// SGD at `lr` with `momentum` μ.
    pub fn new(lr: f64, momentum: f64) -> Self {
        Sgd { lr, momentum, buf: Vec::new() }
    }

    /// One update of every trainable parameter that has a gradient.
    pub fn step(&mut self, store: &mut ParamStore<F>, grads: &Gradients<F>) {
        let (lr, mu) = (F::c(self.lr), F::c(self.momentum));
        for (id, g) in grads.params() {
            if !store.owns(id) || !store.is_trainable(id) {
                continue;
            }
            if self.buf.len() <= id.index {
                self.buf.resize(id.index + 1, None);
            }
            let b = match &mut self.buf[id.index] {
                Some(b) => {
                    Zip::from(&mut *b).and(g).for_each(|b, &g| *b = mu * *b + g);
                    b
                }
                slot @ None => slot.insert(g.clone()),
            };
            Zip::from(store.value_mut(id)).and(&*b).for_each(|p, &b| *p -= lr * b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Tape;

    /// Minimising ½x² with momentum 0.9 converges, and the first two steps
    /// match the formula by hand.
    #[test]
    fn momentum_steps_by_hand_and_convergence() {
        let mut s = ParamStore::<f64>::new();
        let id = s.add("x", ndarray::arr1(&[1.0]).into_dyn());
        let mut opt = Sgd::new(0.1, 0.9);
        let mut xs = Vec::new();
        for _ in 0..200 {
            let mut t = Tape::new();
            let x = t.param(&s, id);
            let x2 = t.mul(x, x);
            let l = t.mul_scalar(x2, 0.5);
            let l = t.sum(l);
            let g = t.backward(l);
            opt.step(&mut s, &g);
            xs.push(s.value(id)[[0]]);
        }
        approx::assert_relative_eq!(xs[0], 0.9, max_relative = 1e-14); // b = 1
        approx::assert_relative_eq!(xs[1], 0.9 - 0.1 * (0.9 + 0.9), max_relative = 1e-14); // b = 0.9·1 + 0.9
        assert!(xs[199].abs() < 1e-3);
    }
}

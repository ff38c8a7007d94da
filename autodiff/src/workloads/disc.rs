//! W3 `disc`: one step of the conditional discriminator on 16×6×32×32
//! (see ../shared/peers/README.md): three 4×4 stride-2 convolutions
//! (6→64→128→256), BatchNorm after the last two, LeakyReLU 0.2, a dense
//! 4096→1 logit, BCE with logits against label 1, backward w.r.t. every
//! weight *and the input images*, Adam.

use super::{fixture_file, LR};
use crate::io::read_npy_f32;
use crate::nn::{BatchNorm2d, Init, ParamStore};
use crate::optim::Adam;
use crate::{Activation, Error, Float, Tape};
use ndarray::ArrayD;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const CHANNELS: [usize; 4] = [6, 64, 128, 256];

/// The discriminator workload.
pub struct DiscWorkload<F: Float = f32> {
    pub params: ParamStore<F>,
    bns: Vec<BatchNorm2d>,
    adam: Adam<F>,
    tape: Tape<F>,
    x: ArrayD<F>,
    /// ∂L/∂x from the last step (the gradient a generator would receive).
    pub input_grad: Option<ArrayD<F>>,
}

impl<F: Float> DiscWorkload<F> {
    fn build(mut params: ParamStore<F>, x: ArrayD<F>) -> Self {
        let mut bns = Vec::new();
        for (i, &c) in CHANNELS.iter().enumerate().skip(2) {
            let k = i - 1;
            bns.push(BatchNorm2d {
                gamma: params.id(&format!("bn{k}_g")).expect("registered"),
                beta: params.id(&format!("bn{k}_b")).expect("registered"),
                running_mean: params.add_buffer(format!("bn{k}_running_mean"), ArrayD::zeros(vec![c])),
                running_var: params.add_buffer(format!("bn{k}_running_var"), ArrayD::ones(vec![c])),
                eps: 1e-5,
                momentum: 0.1,
            });
        }
        DiscWorkload { params, bns, adam: Adam::new(LR), tape: Tape::new(), x, input_grad: None }
    }

    /// The peers' exact weights and input (`fixtures/disc/*.npy`).
    pub fn from_fixtures() -> Result<Self, Error> {
        let load = |n: &str| -> Result<ArrayD<F>, Error> {
            Ok(read_npy_f32(&fixture_file("disc", &format!("{n}.npy"))?)?.mapv(|v| F::c(v as f64)))
        };
        let mut p = ParamStore::new();
        for i in 0..3 {
            p.add(format!("conv{i}_w"), load(&format!("conv{i}_w"))?);
            p.add(format!("conv{i}_b"), load(&format!("conv{i}_b"))?);
            if i > 0 {
                p.add(format!("bn{i}_g"), load(&format!("bn{i}_g"))?);
                p.add(format!("bn{i}_b"), load(&format!("bn{i}_b"))?);
            }
        }
        p.add("fc_w", load("fc_w")?);
        p.add("fc_b", load("fc_b")?);
        let x = load("x")?;
        if x.shape() != [16, 6, 32, 32] || p.value(p.id("fc_w").expect("added")).shape() != [4096, 1] {
            return Err(Error::Shape("disc fixtures: unexpected shapes".into()));
        }
        Ok(Self::build(p, x))
    }

    /// Our own seeded initialisation of the same shapes (He-uniform convs,
    /// Glorot-uniform dense, zero biases, γ = 1, β = 0; x uniform in [−1, 1]).
    pub fn from_seed(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut p = ParamStore::new();
        for i in 0..3 {
            let (ci, co) = (CHANNELS[i], CHANNELS[i + 1]);
            p.add(format!("conv{i}_w"), Init::HeUniform.tensor(&[co, ci, 4, 4], ci * 16, co, &mut rng));
            p.add(format!("conv{i}_b"), ArrayD::zeros(vec![co]));
            if i > 0 {
                p.add(format!("bn{i}_g"), ArrayD::ones(vec![co]));
                p.add(format!("bn{i}_b"), ArrayD::zeros(vec![co]));
            }
        }
        p.add("fc_w", Init::GlorotUniform.tensor(&[4096, 1], 4096, 1, &mut rng));
        p.add("fc_b", ArrayD::zeros(vec![1]));
        let x = ArrayD::from_shape_simple_fn(vec![16, 6, 32, 32], || F::c(rng.gen_range(-1.0..1.0)));
        Self::build(p, x)
    }

    /// One step; returns the loss before the update.
    pub fn step(&mut self) -> Result<F, Error> {
        let t = &mut self.tape;
        t.clear();
        let x = t.leaf(self.x.clone());
        let mut h = x;
        for i in 0..3 {
            let id = |n: String| self.params.id(&n).expect("registered");
            let w = t.param(&self.params, id(format!("conv{i}_w")));
            let b = t.param(&self.params, id(format!("conv{i}_b")));
            h = t.conv2d(h, w, b, 2, 1);
            if i > 0 {
                h = self.bns[i - 1].forward(t, &mut self.params, h, true)?;
            }
            h = t.leaky_relu(h, F::c(0.2));
        }
        let n = t.shape(h)[0];
        let flat = t.reshape(h, &[n, 4096]);
        let fw = t.param(&self.params, self.params.id("fc_w").expect("registered"));
        let fb = t.param(&self.params, self.params.id("fc_b").expect("registered"));
        let logit = t.linear(flat, fw, fb, Activation::Identity);
        let loss = t.bce_with_logits(logit, &ArrayD::ones(vec![n, 1]));
        let value = t.value(loss)[[]];
        let grads = t.backward(loss);
        self.input_grad = grads.get(x).cloned();
        self.adam.step(&mut self.params, &grads);
        Ok(value)
    }

    /// Nominal FLOPs of one step: 3 × forward conv and dense FLOPs.
    pub fn step_flops() -> f64 {
        let mut hw = 32;
        let mut f = 0usize;
        for i in 0..3 {
            hw /= 2;
            f += 2 * 16 * hw * hw * CHANNELS[i + 1] * CHANNELS[i] * 16;
        }
        f += 2 * 16 * 4096;
        3.0 * f as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeded_step_gives_finite_input_gradient() {
        let mut w = DiscWorkload::<f32>::from_seed(1);
        let l0 = w.step().unwrap();
        let g = w.input_grad.clone().unwrap();
        assert_eq!(g.shape(), &[16, 6, 32, 32]);
        assert!(g.iter().all(|v| v.is_finite()) && g.iter().any(|v| *v != 0.0));
        let l1 = w.step().unwrap();
        assert!(l1 < l0, "{l0} → {l1}");
        approx::assert_relative_eq!(DiscWorkload::<f32>::step_flops(), 1.762e9, max_relative = 1e-3);
    }
}

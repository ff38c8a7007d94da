//! W3 `disc` (../shared/peers/README.md) on the shipping code: gan's
//! [`Discriminator`] with its default layout (6→64→128→256 4×4 stride-2
//! convolutions, batch norm after the last two, LeakyReLU 0.2, a dense
//! 4096→1 logit) on 16 views × their conditions (16×6×32×32 together), BCE
//! with logits against label 1, backward w.r.t. every weight *and the input
//! images*, Adam.

use crate::peers::{fixture_file, LR};
use autodiff::io::read_npy_f32;
use autodiff::nn::ParamStore;
use autodiff::optim::Adam;
use autodiff::{Error, Float, Tape};
use gan::discriminator::{DiscConfig, Discriminator};
use ndarray::{ArrayD, Axis, Slice};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The discriminator workload, in f32 or f64.
pub struct DiscWorkload<F: Float = f32> {
    pub params: ParamStore<F>,
    disc: Discriminator,
    adam: Adam<F>,
    tape: Tape<F>,
    /// The views and their conditions, the two halves of the peers' 6 channels.
    views: ArrayD<F>,
    conditions: ArrayD<F>,
    /// ∂L/∂(views, conditions) from the last step, as the peers' 6 channels.
    pub input_grad: Option<ArrayD<F>>,
}

/// (peer name, our name) of every tensor.
const NAMES: [(&str, &str); 12] = [
    ("conv0_w", "disc.conv0.w"),
    ("conv0_b", "disc.conv0.b"),
    ("conv1_w", "disc.conv1.w"),
    ("conv1_b", "disc.conv1.b"),
    ("bn1_g", "disc.bn1.gamma"),
    ("bn1_b", "disc.bn1.beta"),
    ("conv2_w", "disc.conv2.w"),
    ("conv2_b", "disc.conv2.b"),
    ("bn2_g", "disc.bn2.gamma"),
    ("bn2_b", "disc.bn2.beta"),
    ("fc_w", "disc.fc.w"),
    ("fc_b", "disc.fc.b"),
];

impl<F: Float> DiscWorkload<F> {
    fn build(x: ArrayD<F>, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = ParamStore::new();
        let disc =
            Discriminator::new(DiscConfig::default(), &mut params, "disc", &mut rng).expect("the default layout");
        let half = |k: usize| x.slice_axis(Axis(1), Slice::from(3 * k..3 * k + 3)).to_owned();
        let (views, conditions) = (half(0), half(1));
        DiscWorkload { params, disc, adam: Adam::new(LR), tape: Tape::new(), views, conditions, input_grad: None }
    }

    /// The peers' exact weights and input (`fixtures/disc/*.npy`).
    pub fn from_fixtures() -> Result<Self, Error> {
        let load = |n: &str| -> Result<ArrayD<F>, Error> {
            Ok(read_npy_f32(&fixture_file("disc", &format!("{n}.npy"))?)?.mapv(|v| F::c(v as f64)))
        };
        let x = load("x")?;
        if x.shape() != [16, 6, 32, 32] {
            return Err(Error::Shape(format!("disc/x.npy: shape {:?}, expected [16, 6, 32, 32]", x.shape())));
        }
        let mut w = Self::build(x, 0);
        for (peer, ours) in NAMES {
            let t = load(peer)?;
            let id = w.params.id(ours).expect("the discriminator has every layer");
            if t.shape() != w.params.value(id).shape() {
                return Err(Error::Shape(format!(
                    "disc/{peer}: shape {:?}, expected {:?}",
                    t.shape(),
                    w.params.value(id).shape()
                )));
            }
            *w.params.value_mut(id) = t;
        }
        Ok(w)
    }

    /// The discriminator's own seeded initialisation; inputs uniform in [−1, 1].
    pub fn from_seed(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 1);
        let x = ArrayD::from_shape_simple_fn(vec![16, 6, 32, 32], || F::c(rng.gen_range(-1.0..1.0)));
        Self::build(x, seed)
    }

    /// Times each op of every later step (`autodiff::profile`).
    pub fn set_op_profiling(&mut self, on: bool) {
        self.tape.set_profiling(on);
    }

    /// The per-op times since profiling was switched on.
    pub fn op_profile(&self) -> Option<&autodiff::profile::OpProfile> {
        self.tape.profile()
    }

    /// [`DiscWorkload::step`]'s body, compiled once a precision ([`DiscPrecision`]).
    fn step_body(&mut self) -> Result<F, Error> {
        let t = &mut self.tape;
        t.clear();
        let (x, c) = (t.leaf(self.views.clone()), t.leaf(self.conditions.clone()));
        let logit = self.disc.forward(t, &mut self.params, x, c, true)?;
        let n = self.views.shape()[0];
        let loss = t.bce_with_logits(logit, &ArrayD::ones(vec![n, 1]));
        let value = t.value(loss)[[]];
        let grads = t.backward(loss);
        self.input_grad = match (grads.get(x), grads.get(c)) {
            (Some(gx), Some(gc)) => ndarray::concatenate(Axis(1), &[gx.view(), gc.view()]).ok(),
            _ => None,
        };
        self.adam.step(&mut self.params, &grads);
        Ok(value)
    }
}

/// f32 or f64, with the workload's step compiled in this crate: optimised
/// builds do not share generic instances between crates, so a caller of a
/// generic `step` (the peer test, the `workload` example, the bench) would
/// compile the discriminator and its ops again (`nerf::precision` says more).
pub trait DiscPrecision: Float + sealed::Sealed {
    /// [`DiscWorkload::step`].
    fn disc_step(w: &mut DiscWorkload<Self>) -> Result<Self, Error>;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

impl DiscPrecision for f32 {
    fn disc_step(w: &mut DiscWorkload<f32>) -> Result<f32, Error> {
        w.step_body()
    }
}

impl DiscPrecision for f64 {
    fn disc_step(w: &mut DiscWorkload<f64>) -> Result<f64, Error> {
        w.step_body()
    }
}

impl<F: DiscPrecision> DiscWorkload<F> {
    /// One step; returns the loss before the update.
    pub fn step(&mut self) -> Result<F, Error> {
        F::disc_step(self)
    }

    /// Nominal FLOPs of one step: 3 × forward conv and dense FLOPs.
    pub fn step_flops() -> f64 {
        let channels = [6usize, 64, 128, 256];
        let (mut hw, mut f) = (32usize, 0usize);
        for i in 0..3 {
            hw /= 2;
            f += 2 * 16 * hw * hw * channels[i + 1] * channels[i] * 16;
        }
        f += 2 * 16 * 4096;
        3.0 * f as f64
    }
}

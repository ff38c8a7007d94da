//! W1 `nerf-coarse` and W2 `nerf-tiny` (../shared/peers/README.md,
//! "Workload definitions") on the shipping code: nerf's [`Field`]
//! configured as the workload, its compositing
//! ([`composite::weighted_colour`]), the pixel MSE and Adam — one training
//! step on fixed points, positional encoding inside the step as the peers do.
//!
//! `autodiff/benches`, `bench/examples/workload.rs` and the peer-fixture
//! tests (`tests/tests/peer_fields_fixtures.rs`) run this code.

use crate::peers::{fixture_file, LR};
use autodiff::io::read_npy_f32;
use autodiff::nn::ParamStore;
use autodiff::optim::Adam;
use autodiff::{Error, Tape, Var};
use ndarray::{Array2, ArrayD, Ix2};
use nerf::composite;
use nerf::field::{DensityActivation, Field, FieldConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A NeRF workload's shape: rays × samples through a field.
#[derive(Clone, Debug, PartialEq)]
pub struct NerfShape {
    pub rays: usize,
    pub samples: usize,
    pub field: FieldConfig,
}

impl NerfShape {
    /// W1: JaxNeRF's coarse network as the peers define it (skip before trunk layer 4).
    pub fn coarse() -> NerfShape {
        NerfShape { rays: 1024, samples: 64, field: FieldConfig { skip: Some(4), ..FieldConfig::paper() } }
    }

    /// W2: 4×64, no skip, view branch 32, 32 samples.
    pub fn tiny() -> NerfShape {
        let field = FieldConfig {
            encoding: nerf::field::Encoding::Frequency,
            depth: 4,
            width: 64,
            skip: None,
            l_xyz: 10,
            l_dir: 4,
            use_viewdirs: true,
            view_width: 32,
            density: DensityActivation::Relu,
            density_noise: 0.0,
        };
        NerfShape { rays: 1024, samples: 32, field }
    }

    /// Points per step.
    pub fn points(&self) -> usize {
        self.rays * self.samples
    }

    /// `(peer name, our name, fan_in, fan_out)` of every dense layer, in the peers' order.
    pub fn layers(&self) -> Vec<(String, String, usize, usize)> {
        let f = &self.field;
        let (dx, dd, w) = (3 + 6 * f.l_xyz, 3 + 6 * f.l_dir, f.width);
        let mut v = Vec::new();
        for i in 0..f.depth {
            let fan_in = match (i, f.skip) {
                (0, _) => dx,
                (i, Some(s)) if s == i => w + dx,
                _ => w,
            };
            v.push((format!("trunk{i}"), format!("coarse.trunk.{i}"), fan_in, w));
        }
        v.push(("sigma".into(), "coarse.sigma".into(), w, 1));
        v.push(("bottleneck".into(), "coarse.bottleneck".into(), w, w));
        v.push(("view".into(), "coarse.view".into(), w + dd, f.view_width));
        v.push(("rgb".into(), "coarse.rgb".into(), f.view_width, 3));
        v
    }

    /// Nominal FLOPs of one train step: 3 × forward dense FLOPs (the peers' count).
    pub fn step_flops(&self) -> f64 {
        let per_point: usize = self.layers().iter().map(|(_, _, i, o)| i * o).sum();
        3.0 * 2.0 * (self.points() * per_point) as f64
    }
}

/// One NeRF workload: the field, its parameters, Adam and the fixed inputs.
pub struct NerfWorkload {
    pub shape: NerfShape,
    pub params: ParamStore<f32>,
    field: Field,
    adam: Adam<f32>,
    tape: Tape<f32>,
    xyz: Array2<f32>,
    dirs: Array2<f32>,
    deltas: ArrayD<f32>,
    target: ArrayD<f32>,
}

impl NerfWorkload {
    /// The peers' exact weights and inputs (`fixtures/<workload>/*.npy`).
    pub fn from_fixtures(shape: NerfShape, workload: &str) -> Result<Self, Error> {
        let load = |n: &str| read_npy_f32(&fixture_file(workload, &format!("{n}.npy"))?);
        let two = |n: &str| -> Result<Array2<f32>, Error> {
            load(n)?.into_dimensionality::<Ix2>().map_err(|e| Error::Shape(format!("{workload}/{n}.npy: {e}")))
        };
        let mut w = Self::from_seed(shape, 0);
        for (peer, ours, i, o) in w.shape.layers() {
            for (suffix, want) in [("w", vec![i, o]), ("b", vec![o])] {
                let t = load(&format!("{peer}_{suffix}"))?;
                if t.shape() != want.as_slice() {
                    return Err(Error::Shape(format!(
                        "{workload}/{peer}_{suffix}: shape {:?}, expected {want:?}",
                        t.shape()
                    )));
                }
                let id = w.params.id(&format!("{ours}.{suffix}")).expect("the field has every layer");
                *w.params.value_mut(id) = t;
            }
        }
        let (xyz, dirs, deltas, target) = (two("xyz")?, two("dirs")?, load("deltas")?, load("target")?);
        let (n, r, s) = (w.shape.points(), w.shape.rays, w.shape.samples);
        if xyz.dim() != (n, 3) || dirs.dim() != (n, 3) || deltas.shape() != [r, s] || target.shape() != [r, 3] {
            return Err(Error::Shape(format!("{workload}: input shapes do not match the workload")));
        }
        (w.xyz, w.dirs, w.deltas, w.target) = (xyz, dirs, deltas, target);
        Ok(w)
    }

    /// The field's own seeded initialisation, and rays drawn as the peers draw them.
    pub fn from_seed(shape: NerfShape, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = ParamStore::new();
        let field = Field::new(shape.field.clone(), &mut params, "coarse", &mut rng);
        let (r, s) = (shape.rays, shape.samples);
        let mut xyz = Array2::zeros((r * s, 3));
        let mut dirs = Array2::zeros((r * s, 3));
        let mut deltas = ArrayD::zeros(vec![r, s]);
        for ray in 0..r {
            let o: [f32; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            let mut d: [f32; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            let norm = d.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-6);
            d.iter_mut().for_each(|v| *v /= norm);
            let ts: Vec<f32> = (0..s).map(|k| 2.0 + 4.0 * (k as f32 + rng.gen_range(0.0..1.0)) / s as f32).collect();
            for k in 0..s {
                for c in 0..3 {
                    xyz[[ray * s + k, c]] = o[c] + ts[k] * d[c];
                    dirs[[ray * s + k, c]] = d[c];
                }
                deltas[[ray, k]] = if k + 1 < s { ts[k + 1] - ts[k] } else { 1e10 };
            }
        }
        let target = ArrayD::from_shape_simple_fn(vec![r, 3], || rng.gen_range(0.0..1.0));
        NerfWorkload { shape, params, field, adam: Adam::new(LR), tape: Tape::new(), xyz, dirs, deltas, target }
    }

    /// Field → compositing → MSE, on the workload's tape.
    fn forward(&mut self) -> Var {
        let t = &mut self.tape;
        let out = self.field.forward(t, &self.params, &self.xyz, &self.dirs, None);
        let delta = t.constant(self.deltas.clone());
        let (color, _) = composite::weighted_colour(t, out.sigma, out.rgb, delta, self.shape.rays, self.shape.samples);
        let target = t.constant(self.target.clone());
        t.mse(color, target)
    }

    /// The loss at the current weights, without a step.
    pub fn loss(&mut self) -> f32 {
        self.tape.clear();
        let l = self.forward();
        self.tape.value(l)[[]]
    }

    /// Times each op of every later step (`autodiff::profile`).
    pub fn set_op_profiling(&mut self, on: bool) {
        self.tape.set_profiling(on);
    }

    /// The per-op times since profiling was switched on.
    pub fn op_profile(&self) -> Option<&autodiff::profile::OpProfile> {
        self.tape.profile()
    }

    /// One train step (forward, backward w.r.t. the weights, Adam); returns
    /// the loss before the update.
    pub fn step(&mut self) -> f32 {
        self.tape.clear();
        let l = self.forward();
        let loss = self.tape.value(l)[[]];
        let grads = self.tape.backward(l);
        self.adam.step(&mut self.params, &grads);
        loss
    }
}

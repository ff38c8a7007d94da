//! W1 `nerf-coarse` and W2 `nerf-tiny`: one NeRF training step on fixed
//! rays (see ../shared/peers/README.md, "Workload definitions").

use super::{fixture_file, LR};
use crate::io::read_npy_f32;
use crate::nn::{Init, Linear, ParamStore};
use crate::ops::encoding::encode;
use crate::optim::Adam;
use crate::{Activation, Error, Tape, Var};
use ndarray::{Array2, ArrayD, Ix2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Shapes of a NeRF workload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NerfConfig {
    pub rays: usize,
    pub samples: usize,
    pub depth: usize,
    pub width: usize,
    /// Concatenate γ(x) before this trunk layer (0-based).
    pub skip: Option<usize>,
    pub bottleneck: usize,
    pub view_width: usize,
    pub l_xyz: usize,
    pub l_dir: usize,
}

impl NerfConfig {
    /// W1: JaxNeRF's coarse network.
    pub const COARSE: NerfConfig = NerfConfig {
        rays: 1024,
        samples: 64,
        depth: 8,
        width: 256,
        skip: Some(4),
        bottleneck: 256,
        view_width: 128,
        l_xyz: 10,
        l_dir: 4,
    };
    /// W2: 4×64, no skip.
    pub const TINY: NerfConfig = NerfConfig {
        rays: 1024,
        samples: 32,
        depth: 4,
        width: 64,
        skip: None,
        bottleneck: 64,
        view_width: 32,
        l_xyz: 10,
        l_dir: 4,
    };

    /// Points per step.
    pub fn points(&self) -> usize {
        self.rays * self.samples
    }

    /// `(name, fan_in, fan_out)` of every dense layer, in the peers' order.
    pub fn layer_shapes(&self) -> Vec<(String, usize, usize)> {
        let (dx, dd) = (3 + 6 * self.l_xyz, 3 + 6 * self.l_dir);
        let mut v = Vec::new();
        let mut fan_in = dx;
        for i in 0..self.depth {
            if self.skip == Some(i) {
                fan_in = self.width + dx;
            }
            v.push((format!("trunk{i}"), fan_in, self.width));
            fan_in = self.width;
        }
        v.push(("sigma".into(), self.width, 1));
        v.push(("bottleneck".into(), self.width, self.bottleneck));
        v.push(("view".into(), self.bottleneck + dd, self.view_width));
        v.push(("rgb".into(), self.view_width, 3));
        v
    }

    /// Nominal FLOPs of one train step: 3 × forward dense FLOPs (the peers' count).
    pub fn step_flops(&self) -> f64 {
        let per_point: usize = self.layer_shapes().iter().map(|(_, i, o)| i * o).sum();
        3.0 * 2.0 * (self.points() * per_point) as f64
    }
}

/// One NeRF workload: its parameters, Adam state and fixed inputs.
pub struct NerfWorkload {
    pub cfg: NerfConfig,
    pub params: ParamStore<f32>,
    layers: Vec<Linear>,
    adam: Adam<f32>,
    tape: Tape<f32>,
    xyz: Array2<f32>,
    dirs: Array2<f32>,
    deltas: ArrayD<f32>,
    target: ArrayD<f32>,
}

impl NerfWorkload {
    fn with_params(
        cfg: NerfConfig,
        params: ParamStore<f32>,
        xyz: Array2<f32>,
        dirs: Array2<f32>,
        deltas: ArrayD<f32>,
        target: ArrayD<f32>,
    ) -> Self {
        let layers = cfg
            .layer_shapes()
            .iter()
            .map(|(name, i, o)| Linear {
                w: params.id(&format!("{name}.w")).expect("registered"),
                b: params.id(&format!("{name}.b")).expect("registered"),
                in_dim: *i,
                out_dim: *o,
            })
            .collect();
        NerfWorkload { cfg, params, layers, adam: Adam::new(LR), tape: Tape::new(), xyz, dirs, deltas, target }
    }

    /// The peers' exact weights and inputs (`fixtures/<workload>/*.npy`).
    pub fn from_fixtures(cfg: NerfConfig, workload: &str) -> Result<Self, Error> {
        let load =
            |n: &str| -> Result<ArrayD<f32>, Error> { read_npy_f32(&fixture_file(workload, &format!("{n}.npy"))?) };
        let two = |n: &str| -> Result<Array2<f32>, Error> {
            load(n)?.into_dimensionality::<Ix2>().map_err(|e| Error::Shape(format!("{workload}/{n}.npy: {e}")))
        };
        let mut params = ParamStore::new();
        for (name, i, o) in cfg.layer_shapes() {
            let w = load(&format!("{name}_w"))?;
            let b = load(&format!("{name}_b"))?;
            if w.shape() != [i, o] || b.shape() != [o] {
                return Err(Error::Shape(format!(
                    "{workload}/{name}: shapes {:?} {:?}, expected [{i}, {o}] [{o}]",
                    w.shape(),
                    b.shape()
                )));
            }
            params.add(format!("{name}.w"), w);
            params.add(format!("{name}.b"), b);
        }
        let (xyz, dirs) = (two("xyz")?, two("dirs")?);
        let (deltas, target) = (load("deltas")?, load("target")?);
        let n = cfg.points();
        if xyz.dim() != (n, 3)
            || dirs.dim() != (n, 3)
            || deltas.shape() != [cfg.rays, cfg.samples]
            || target.shape() != [cfg.rays, 3]
        {
            return Err(Error::Shape(format!("{workload}: input shapes do not match the workload")));
        }
        Ok(Self::with_params(cfg, params, xyz, dirs, deltas, target))
    }

    /// Our own seeded initialisation of the same shapes (Glorot-uniform
    /// kernels, zero biases; rays as the peers draw them).
    pub fn from_seed(cfg: NerfConfig, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = ParamStore::new();
        for (name, i, o) in cfg.layer_shapes() {
            Linear::new(&mut params, &name, i, o, Init::GlorotUniform, &mut rng);
        }
        let (r, s) = (cfg.rays, cfg.samples);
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
        Self::with_params(cfg, params, xyz, dirs, deltas, target)
    }

    /// Forward pass to the loss (on the workload's tape).
    fn forward(&mut self) -> Var {
        let cfg = self.cfg;
        let t = &mut self.tape;
        let p = &self.params;
        let pe_x = t.constant(encode(self.xyz.view(), cfg.l_xyz).into_dyn());
        let pe_d = t.constant(encode(self.dirs.view(), cfg.l_dir).into_dyn());
        let mut h = pe_x;
        for i in 0..cfg.depth {
            if cfg.skip == Some(i) {
                h = t.concat(&[h, pe_x], 1);
            }
            h = self.layers[i].forward(t, p, h, Activation::Relu);
        }
        let d = cfg.depth;
        let sigma = self.layers[d].forward(t, p, h, Activation::Identity);
        let bottleneck = self.layers[d + 1].forward(t, p, h, Activation::Identity);
        let v = t.concat(&[bottleneck, pe_d], 1);
        let v = self.layers[d + 2].forward(t, p, v, Activation::Relu);
        let rgb = self.layers[d + 3].forward(t, p, v, Activation::Sigmoid);
        // Compositing: w = exp(−excl_cumsum(σδ))·(1 − e^−σδ), c = Σ w·rgb.
        let (r, s) = (cfg.rays, cfg.samples);
        let sigma = t.reshape(sigma, &[r, s]);
        let sigma = t.relu(sigma);
        let deltas = t.constant(self.deltas.clone());
        let sd = t.mul(sigma, deltas);
        let cs = t.exclusive_cumsum(sd, 1);
        let ncs = t.neg(cs);
        let trans = t.exp(ncs);
        let nsd = t.neg(sd);
        let em = t.expm1(nsd);
        let alpha = t.neg(em);
        let w = t.mul(trans, alpha);
        let w = t.reshape(w, &[r, s, 1]);
        let rgb = t.reshape(rgb, &[r, s, 3]);
        let wc = t.mul(w, rgb);
        let color = t.sum_axes(wc, &[1], false);
        let target = t.constant(self.target.clone());
        t.mse(color, target)
    }

    /// The loss at the current weights, without a step.
    pub fn loss(&mut self) -> f32 {
        self.tape.clear();
        let l = self.forward();
        self.tape.value(l)[[]]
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_counts_match_the_peers() {
        let count = |c: NerfConfig| c.layer_shapes().iter().map(|(_, i, o)| i * o + o).sum::<usize>();
        assert_eq!(count(NerfConfig::COARSE), 595_844);
        assert_eq!(count(NerfConfig::TINY), 23_844);
        approx::assert_relative_eq!(NerfConfig::COARSE.step_flops(), 233.34e9, max_relative = 1e-4);
        approx::assert_relative_eq!(NerfConfig::TINY.step_flops(), 4.618e9, max_relative = 1e-3);
    }

    #[test]
    fn seeded_tiny_workload_trains() {
        let cfg = NerfConfig { rays: 64, ..NerfConfig::TINY };
        let mut w = NerfWorkload::from_seed(cfg, 3);
        let first = w.step();
        let mut last = first;
        for _ in 0..30 {
            last = w.step();
        }
        assert!(last.is_finite() && last < 0.7 * first, "{first} → {last}");
    }
}

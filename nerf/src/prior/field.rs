//! The conditioned radiance field: γ(x_in) → `depth` ReLU layers of `width`,
//! where layer l computes `h ← ReLU(W_l h + b_l + c_l)` and `c_l` is that
//! layer's share of the condition (see the module docs of `prior`) → a σ
//! head (ReLU, raw density as JaxNeRF) and an rgb head (sigmoid).

use super::CondFieldConfig;
use autodiff::nn::{Init, Linear, ParamStore};
use autodiff::{Activation, Tape, Var};
use ndarray::Array2;
use rand::Rng;

/// The field's layers.
#[derive(Clone, Debug)]
pub struct CondField {
    pub cfg: CondFieldConfig,
    trunk: Vec<Linear>,
    sigma: Linear,
    rgb: Linear,
}

impl CondField {
    /// Registers `{name}.trunk.{l}`, `{name}.sigma`, `{name}.rgb`.
    pub fn new(cfg: CondFieldConfig, store: &mut ParamStore<f32>, name: &str, rng: &mut impl Rng) -> CondField {
        let mut d_in = 3 + 6 * cfg.l_xyz;
        let trunk = (0..cfg.depth)
            .map(|l| {
                let layer = Linear::new(store, &format!("{name}.trunk.{l}"), d_in, cfg.width, Init::GlorotUniform, rng);
                d_in = cfg.width;
                layer
            })
            .collect();
        let sigma = Linear::new(store, &format!("{name}.sigma"), cfg.width, 1, Init::GlorotUniform, rng);
        let rgb = Linear::new(store, &format!("{name}.rgb"), cfg.width, 3, Init::GlorotUniform, rng);
        CondField { cfg, trunk, sigma, rgb }
    }

    /// Evaluates the field at points `(P, 3)` in the input view's frame,
    /// with one condition per trunk layer, each `(P, width)` or `(1, width)`
    /// (broadcast). Returns σ ≥ 0 `(P, 1)` and rgb `(P, 3)`.
    pub fn forward(
        &self,
        tape: &mut Tape<f32>,
        store: &ParamStore<f32>,
        points: &Array2<f32>,
        conditions: &[Var],
    ) -> (Var, Var) {
        assert_eq!(conditions.len(), self.trunk.len(), "one condition per trunk layer");
        let p = tape.constant(points.clone().into_dyn());
        let mut h = tape.positional_encoding(p, self.cfg.l_xyz);
        for (layer, &c) in self.trunk.iter().zip(conditions) {
            let z = layer.forward(tape, store, h, Activation::Identity);
            let z = tape.add(z, c);
            h = tape.relu(z);
        }
        let raw = self.sigma.forward(tape, store, h, Activation::Identity);
        let sigma = tape.relu(raw);
        let rgb = self.rgb.forward(tape, store, h, Activation::Sigmoid);
        (sigma, rgb)
    }
}

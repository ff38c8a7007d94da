//! Weight initialisers, always from a seeded generator.

use crate::Float;
use ndarray::ArrayD;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// How a weight tensor is initialised.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Init {
    /// Glorot/Xavier uniform: U(−a, a), a = √(6/(fan_in + fan_out))
    /// (Glorot & Bengio 2010, eq. 16); JaxNeRF's dense default.
    GlorotUniform,
    /// He/Kaiming uniform: U(−a, a), a = √(6/fan_in) (He et al. 2015, for ReLU).
    HeUniform,
    /// He/Kaiming normal: N(0, 2/fan_in).
    HeNormal,
    /// All zeros (biases).
    Zeros,
    /// All ones (normalisation scales).
    Ones,
}

impl Init {
    /// A tensor of `shape` with the given fans.
    pub fn tensor<F: Float>(self, shape: &[usize], fan_in: usize, fan_out: usize, rng: &mut impl Rng) -> ArrayD<F> {
        let (fi, fo) = (fan_in.max(1) as f64, fan_out.max(1) as f64);
        match self {
            Init::GlorotUniform => {
                let a = (6.0 / (fi + fo)).sqrt();
                ArrayD::from_shape_simple_fn(shape, || F::c(rng.gen_range(-a..a)))
            }
            Init::HeUniform => {
                let a = (6.0 / fi).sqrt();
                ArrayD::from_shape_simple_fn(shape, || F::c(rng.gen_range(-a..a)))
            }
            Init::HeNormal => {
                let s = (2.0 / fi).sqrt();
                ArrayD::from_shape_simple_fn(shape, || {
                    let z: f64 = StandardNormal.sample(rng);
                    F::c(s * z)
                })
            }
            Init::Zeros => ArrayD::zeros(shape),
            Init::Ones => ArrayD::ones(shape),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn bounds_and_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let g: ArrayD<f64> = Init::GlorotUniform.tensor(&[256, 128], 256, 128, &mut rng);
        let a = (6.0f64 / 384.0).sqrt();
        assert!(g.iter().all(|v| v.abs() <= a));
        // Var of U(−a, a) is a²/3.
        let var = g.mapv(|v| v * v).mean().unwrap();
        approx::assert_relative_eq!(var, a * a / 3.0, max_relative = 0.02);
        let h: ArrayD<f64> = Init::HeNormal.tensor(&[512, 64], 512, 64, &mut rng);
        approx::assert_relative_eq!(h.mapv(|v| v * v).mean().unwrap(), 2.0 / 512.0, max_relative = 0.03);
        // Same seed, same weights.
        let a1: ArrayD<f32> = Init::HeUniform.tensor(&[4, 4], 4, 4, &mut ChaCha8Rng::seed_from_u64(9));
        let a2: ArrayD<f32> = Init::HeUniform.tensor(&[4, 4], 4, 4, &mut ChaCha8Rng::seed_from_u64(9));
        assert_eq!(a1, a2);
    }
}

//! Normalisation layers and LeakyReLU.

use super::{ParamId, ParamStore};
use crate::{Error, Float, Tape, Var};
use ndarray::{Array1, ArrayD, Ix1};

/// BatchNorm2d as PyTorch's `BatchNorm2d(C, eps=1e-5, momentum=0.1)`:
/// learnable γ (ones) and β (zeros); running mean (zeros) and running
/// variance (ones) as buffers, updated in training with
/// `r ← (1 − momentum)·r + momentum·batch`, the variance unbiased
/// (`σ²·m/(m−1)`), as PyTorch does.
#[derive(Clone, Debug)]
pub struct BatchNorm2d {
    pub gamma: ParamId,
    pub beta: ParamId,
    pub running_mean: ParamId,
    pub running_var: ParamId,
    pub eps: f64,
    pub momentum: f64,
}

impl BatchNorm2d {
    /// Registers `{name}.gamma`, `{name}.beta` and the running-statistics buffers.
    pub fn new<F: Float>(store: &mut ParamStore<F>, name: &str, channels: usize) -> Self {
        BatchNorm2d {
            gamma: store.add(format!("{name}.gamma"), ArrayD::ones(vec![channels])),
            beta: store.add(format!("{name}.beta"), ArrayD::zeros(vec![channels])),
            running_mean: store.add_buffer(format!("{name}.running_mean"), ArrayD::zeros(vec![channels])),
            running_var: store.add_buffer(format!("{name}.running_var"), ArrayD::ones(vec![channels])),
            eps: 1e-5,
            momentum: 0.1,
        }
    }

    /// Training mode (batch statistics, running statistics updated) or
    /// evaluation mode (running statistics, nothing updated).
    pub fn forward<F: Float>(
        &self,
        tape: &mut Tape<F>,
        store: &mut ParamStore<F>,
        x: Var,
        train: bool,
    ) -> Result<Var, Error> {
        let (g, b) = (tape.param(store, self.gamma), tape.param(store, self.beta));
        let eps = F::c(self.eps);
        if !train {
            let rm = to1(store.value(self.running_mean));
            let rv = to1(store.value(self.running_var));
            return tape.batch_norm_eval(x, g, b, &rm, &rv, eps);
        }
        let (y, stats) = tape.batch_norm_train(x, g, b, eps)?;
        let mom = F::c(self.momentum);
        let keep = F::one() - mom;
        let unbias = F::c(stats.count as f64 / (stats.count as f64 - 1.0));
        let rm = store.value_mut(self.running_mean);
        ndarray::Zip::from(rm).and(&stats.mean.view().into_dyn()).for_each(|r, &m| *r = keep * *r + mom * m);
        let rv = store.value_mut(self.running_var);
        ndarray::Zip::from(rv).and(&stats.var.view().into_dyn()).for_each(|r, &v| *r = keep * *r + mom * v * unbias);
        Ok(y)
    }
}

fn to1<F: Float>(a: &ArrayD<F>) -> Array1<F> {
    a.view().into_dimensionality::<Ix1>().expect("1-D buffer").to_owned()
}

/// InstanceNorm2d (Ulyanov et al. 2016): each (sample, channel) plane is
/// normalised over its own H·W values, `y = γ(x − μ)/√(σ² + ε) + β`, with
/// optional affine γ, β. Composed from differentiable ops, so its gradient
/// comes for free (and is checked in the tests).
#[derive(Clone, Debug)]
pub struct InstanceNorm2d {
    pub affine: Option<(ParamId, ParamId)>,
    pub eps: f64,
}

impl InstanceNorm2d {
    /// With `affine`, registers `{name}.gamma` and `{name}.beta` `[C]`.
    pub fn new<F: Float>(store: &mut ParamStore<F>, name: &str, channels: usize, affine: bool) -> Self {
        let affine = affine.then(|| {
            (
                store.add(format!("{name}.gamma"), ArrayD::ones(vec![channels])),
                store.add(format!("{name}.beta"), ArrayD::zeros(vec![channels])),
            )
        });
        InstanceNorm2d { affine, eps: 1e-5 }
    }

    /// Normalises an NCHW input.
    pub fn forward<F: Float>(&self, tape: &mut Tape<F>, store: &ParamStore<F>, x: Var) -> Var {
        let mu = tape.mean_axes(x, &[2, 3], true);
        let d = tape.sub(x, mu);
        let d2 = tape.mul(d, d);
        let var = tape.mean_axes(d2, &[2, 3], true);
        let ve = tape.add_scalar(var, F::c(self.eps));
        let sd = tape.sqrt(ve);
        let xhat = tape.div(d, sd);
        let Some((g, b)) = self.affine else { return xhat };
        let c = tape.shape(x)[1];
        let (g, b) = (tape.param(store, g), tape.param(store, b));
        let g = tape.reshape(g, &[1, c, 1, 1]);
        let b = tape.reshape(b, &[1, c, 1, 1]);
        let y = tape.mul(xhat, g);
        tape.add(y, b)
    }
}

/// LeakyReLU with slope α for negative inputs (the paper's discriminator
/// uses α = 0.2).
#[derive(Clone, Copy, Debug)]
pub struct LeakyRelu {
    pub alpha: f64,
}

impl LeakyRelu {
    /// Applies `x > 0 ? x : αx`.
    pub fn forward<F: Float>(&self, tape: &mut Tape<F>, x: Var) -> Var {
        tape.leaky_relu(x, F::c(self.alpha))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, uniform, GradcheckOptions};

    /// Running statistics follow PyTorch: after one batch from the initial
    /// (0, 1), r_μ = 0.1·μ and r_σ² = 0.9 + 0.1·σ²·m/(m−1).
    #[test]
    fn running_statistics_update_as_pytorch() {
        let mut s = ParamStore::<f64>::new();
        let bn = BatchNorm2d::new(&mut s, "bn", 1);
        let x = ndarray::Array::from_shape_vec(vec![2, 1, 1, 2], vec![1.0, 2.0, 3.0, 6.0]).unwrap();
        let mut t = Tape::new();
        let xv = t.constant(x);
        bn.forward(&mut t, &mut s, xv, true).unwrap();
        let (mean, var_b) = (3.0, (4.0 + 1.0 + 0.0 + 9.0) / 4.0);
        approx::assert_relative_eq!(s.value(bn.running_mean)[[0]], 0.1 * mean, max_relative = 1e-14);
        approx::assert_relative_eq!(s.value(bn.running_var)[[0]], 0.9 + 0.1 * var_b * 4.0 / 3.0, max_relative = 1e-14);
        // Evaluation mode uses them and changes nothing.
        let before = s.value(bn.running_mean).clone();
        let y = bn.forward(&mut t, &mut s, xv, false).unwrap();
        assert_eq!(s.value(bn.running_mean), &before);
        let expect = (1.0 - 0.3) / (s.value(bn.running_var)[[0]] + 1e-5f64).sqrt();
        approx::assert_relative_eq!(t.value(y)[[0, 0, 0, 0]], expect, max_relative = 1e-12);
    }

    #[test]
    fn gradcheck_instance_norm() {
        let mut s = ParamStore::<f64>::new();
        let inorm = InstanceNorm2d::new(&mut s, "in", 2, true);
        let x = uniform(&[2, 2, 3, 3], -1.0, 1.0, 5);
        let r = gradcheck(|t, v| inorm.forward(t, &s, v[0]), std::slice::from_ref(&x), &GradcheckOptions::default());
        assert!(r.passed(), "{r}");
        let mut t = Tape::new();
        let xv = t.constant(x);
        let y = inorm.forward(&mut t, &s, xv);
        let m = t.mean_axes(y, &[2, 3], false);
        assert!(t.value(m).iter().all(|v| v.abs() < 1e-12));
    }
}

//! The adversarial losses, from logits z = D(x | c) (σ(z) is the
//! probability that x is real), in the softplus form of BCE-with-logits:
//! −log σ(z) = softplus(−z) and −log(1 − σ(z)) = softplus(z).
//!
//! * Generator, eq. (1) (the non-saturating form of Goodfellow et al. 2014):
//!   `L_G = −E[log D(G(p) | c)] = mean softplus(−z_fake)`.
//! * Discriminator, eq. (3):
//!   `L_D = −E[log D(x | c)] − E[log(1 − D(G(p) | c))]
//!        = mean softplus(−z_real) + mean softplus(z_fake)`.
//! * R1 (Mescheder et al. 2018, "Which training methods for GANs do
//!   actually converge?"): `γ/2 · E‖∇ₓD(x | c)‖²` on real views, estimated
//!   by a directional finite difference (see [`r1_penalty`]).

use autodiff::{Float, Tape, Var};
use ndarray::ArrayD;

/// Eq. (1): the generator wants its views judged real.
pub fn generator_loss<F: Float>(tape: &mut Tape<F>, fake_logits: Var) -> Var {
    let ones = ArrayD::from_elem(tape.shape(fake_logits).to_vec(), F::one());
    tape.bce_with_logits(fake_logits, &ones)
}

/// Eq. (3): real views judged real, generated views judged fake.
pub fn discriminator_loss<F: Float>(tape: &mut Tape<F>, real_logits: Var, fake_logits: Var) -> Var {
    let ones = ArrayD::from_elem(tape.shape(real_logits).to_vec(), F::one());
    let zeros = ArrayD::from_elem(tape.shape(fake_logits).to_vec(), F::zero());
    let real = tape.bce_with_logits(real_logits, &ones);
    let fake = tape.bce_with_logits(fake_logits, &zeros);
    tape.add(real, fake)
}

/// Eq. (3) with mismatched pairs (GAN-CLS, Reed et al. 2016): real pairs
/// judged real, generated and mismatched pairs judged fake, each negative
/// kind weighted ½ so the negatives together weigh as much as the reals.
pub fn gan_cls_loss<F: Float>(tape: &mut Tape<F>, real_logits: Var, fake_logits: Var, mismatched_logits: Var) -> Var {
    let ones = ArrayD::from_elem(tape.shape(real_logits).to_vec(), F::one());
    let real = tape.bce_with_logits(real_logits, &ones);
    let negative = |t: &mut Tape<F>, z: Var| {
        let zeros = ArrayD::from_elem(t.shape(z).to_vec(), F::zero());
        let l = t.bce_with_logits(z, &zeros);
        t.mul_scalar(l, F::c(0.5))
    };
    let (f, m) = (negative(tape, fake_logits), negative(tape, mismatched_logits));
    let neg = tape.add(f, m);
    tape.add(real, neg)
}

/// The exact R1 penalty `γ/2 · meanᵢ ‖∂(Σⱼ D(xⱼ))/∂xᵢ‖²` (Mescheder et al.
/// 2018) over the real batch `real_views` `(N, …)`, whose logits are
/// `real_logits`: the input gradient is recorded on the tape
/// ([`Tape::grad`]), so backward differentiates it again (∂²D/∂x∂θ).
/// With batch norm in training mode the gradient includes the coupling of
/// the samples through the batch statistics, as training sees it.
pub fn r1_exact<F: Float>(
    tape: &mut Tape<F>,
    real_logits: Var,
    real_views: Var,
    gamma: f64,
) -> Result<Var, autodiff::Error> {
    let n = tape.shape(real_views)[0];
    let total = tape.sum(real_logits);
    let g = tape.grad(total, &[real_views])?[0]
        .ok_or_else(|| autodiff::Error::Shape("R1: the logits do not depend on the real views".into()))?;
    let g2 = tape.mul(g, g);
    let sq = tape.sum(g2);
    Ok(tape.mul_scalar(sq, F::c(gamma / (2.0 * n as f64))))
}

/// The R1 penalty `γ/2 · E‖∇ₓD(x)‖²` from logits of real views and of the
/// same views perturbed by `σ·n`, n ~ N(0, I) drawn per pixel.
///
/// Our tape does not differentiate its own backward pass, so ‖∇ₓD‖² is not
/// available as a differentiable quantity. Its directional finite
/// difference is: D(x + σn) − D(x) = σ ∇ₓD·n + O(σ²), and
/// E_n[(∇ₓD·n)²] = ∇ₓDᵀ E[nnᵀ] ∇ₓD = ‖∇ₓD‖², so
/// `E[(D(x+σn) − D(x))²] / σ²` is an estimate of ‖∇ₓD‖² (one noise draw
/// per real view and step: unbiased up to O(σ²), noisy), and it is an
/// ordinary function of D's parameters, which the tape does differentiate.
pub fn r1_penalty<F: Float>(
    tape: &mut Tape<F>,
    real_logits: Var,
    perturbed_logits: Var,
    sigma: f64,
    gamma: f64,
) -> Var {
    let d = tape.sub(perturbed_logits, real_logits);
    let sq = tape.mul(d, d);
    let m = tape.mean(sq);
    tape.mul_scalar(m, F::c(gamma / (2.0 * sigma * sigma)))
}

/// The mean of σ(z) over logits `z`: the share D gives "real", for logs.
pub fn mean_sigmoid(z: &ArrayD<f32>) -> f32 {
    z.iter().map(|&v| 1.0 / (1.0 + (-v).exp())).sum::<f32>() / z.len().max(1) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::arr1;

    #[test]
    fn losses_match_their_definitions_and_stay_finite() {
        let mut t = Tape::<f64>::new();
        let zr = t.leaf(arr1(&[2.0, -1.0, 1e4]).into_dyn());
        let zf = t.leaf(arr1(&[-3.0, 0.5, -1e4]).into_dyn());
        let lg = generator_loss(&mut t, zf);
        let ld = discriminator_loss(&mut t, zr, zf);
        let sig = |z: f64| 1.0 / (1.0 + (-z).exp());
        let want_g = (-(sig(-3.0).ln()) - sig(0.5).ln() + 1e4) / 3.0;
        let want_d = (-(sig(2.0).ln()) - sig(-1.0).ln() + 0.0) / 3.0
            + (-(1.0 - sig(-3.0)).ln() - (1.0 - sig(0.5)).ln() + 0.0) / 3.0;
        approx::assert_relative_eq!(t.value(lg)[[]], want_g, max_relative = 1e-12);
        approx::assert_relative_eq!(t.value(ld)[[]], want_d, max_relative = 1e-12);
        let g = t.backward(ld);
        assert!(g.all_finite());
        // ∂L_D/∂z_real = (σ(z) − 1)/N, ∂L_D/∂z_fake = σ(z)/N.
        approx::assert_relative_eq!(g.get(zr).unwrap()[[0]], (sig(2.0) - 1.0) / 3.0, max_relative = 1e-12);
        approx::assert_relative_eq!(g.get(zf).unwrap()[[1]], sig(0.5) / 3.0, max_relative = 1e-12);
    }

    /// The finite-difference R1 estimate matches γ/2·‖∇ₓD‖² computed
    /// exactly by the tape (first-order gradient w.r.t. the input), on a
    /// discriminator without batch statistics.
    #[test]
    fn r1_estimate_matches_the_exact_input_gradient_norm() {
        use crate::discriminator::{DiscConfig, Discriminator, Norm};
        use autodiff::nn::ParamStore;
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let cfg = DiscConfig { image_size: 8, widths: vec![4, 8], norm: Norm::None, ..DiscConfig::default() };
        let mut store = ParamStore::<f64>::new();
        let disc = Discriminator::new(cfg, &mut store, "d", &mut rng).unwrap();
        let x = ArrayD::from_shape_fn(vec![1, 3, 8, 8], |ix| ((ix[1] * 64 + ix[2] * 8 + ix[3]) as f64 * 0.37).sin());
        let c = x.mapv(|v| 0.5 * v);
        // Exact: backward of D(x) to the input leaf.
        let mut t = Tape::new();
        let (xv, cv) = (t.leaf(x.clone()), t.constant(c.clone()));
        let z = disc.forward(&mut t, &mut store, xv, cv, true).unwrap();
        let zs = t.sum(z);
        let g = t.backward(zs);
        let gamma = 10.0;
        let exact = gamma / 2.0 * g.get(xv).unwrap().iter().map(|v| v * v).sum::<f64>();
        // Estimate: mean over many noise draws (σ small, f64).
        let sigma = 1e-4;
        let draws = 4000;
        let mut est = 0.0;
        for _ in 0..draws {
            let n: ArrayD<f64> = ArrayD::from_shape_fn(x.raw_dim(), |_| StandardNormal.sample(&mut rng));
            let mut t = Tape::new();
            let (xv, pv, cv) = (t.constant(x.clone()), t.constant(&x + &(n * sigma)), t.constant(c.clone()));
            let zr = disc.forward(&mut t, &mut store, xv, cv, true).unwrap();
            let zp = disc.forward(&mut t, &mut store, pv, cv, true).unwrap();
            let r1 = r1_penalty(&mut t, zr, zp, sigma, gamma);
            est += t.value(r1)[[]] / draws as f64;
        }
        // The estimator's relative standard error is sqrt(2/draws) ≈ 2.2 %.
        assert!(exact > 0.0);
        approx::assert_relative_eq!(est, exact, max_relative = 0.08);
    }
}

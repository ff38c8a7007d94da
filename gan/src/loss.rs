//! The adversarial losses, from logits z = D(x | c) (σ(z) is the
//! probability that x is real), in the softplus form of BCE-with-logits:
//! −log σ(z) = softplus(−z) and −log(1 − σ(z)) = softplus(z).
//!
//! * Generator, eq. (1) (the non-saturating form of Goodfellow et al. 2014):
//!   `L_G = −E[log D(G(p) | c)] = mean softplus(−z_fake)`.
//! * Discriminator, eq. (3):
//!   `L_D = −E[log D(x | c)] − E[log(1 − D(G(p) | c))]
//!        = mean softplus(−z_real) + mean softplus(z_fake)`.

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
}

//! # gan — the paper's adversarial half (Secs. 2.5–2.7, Fig. 2)
//!
//! * [`discriminator`] — the conditional discriminator: a generated or real
//!   view concatenated channel-wise with the canonical view, 4×4 stride-2
//!   convolutions, LeakyReLU 0.2, batch normalisation, a final dense logit;
//!   instance norm and spectral norm as options.
//! * [`loss`] — the generator loss of eq. (1) and the discriminator loss of
//!   eq. (3), from logits in the stable softplus form.
//!
//! The per-scene adversarial training loop, `svrf experiment paper` and
//! `svrf demo` build on these (issue 5, in progress).

pub mod discriminator;
pub mod loss;

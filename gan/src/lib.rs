//! # gan — the paper's adversarial half (Secs. 2.5–2.7, Fig. 2)
//!
//! * [`discriminator`] — the conditional discriminator: a generated or real
//!   view concatenated channel-wise with the canonical view, 4×4 stride-2
//!   convolutions, LeakyReLU 0.2, batch normalisation, a final dense logit;
//!   instance norm and spectral norm as options.
//! * [`loss`] — the generator loss of eq. (1) and the discriminator loss of
//!   eq. (3), from logits in the stable softplus form.
//!
//! * [`train`] — one iteration of the training flow of Fig. 2: a D step on
//!   real views of other cars against the generator's views, then a G step
//!   with the pixel loss on the canonical view plus λ × eq. (1).
//!
//! * [`checkpoint`] — its errors and checkpoints (G, D, both optimizers,
//!   the random stream), from which a run resumes bit for bit.
//!
//! `svrf fit --adversarial`, `svrf experiment paper` and `svrf demo` build
//! on these; docs/paper.md maps every equation and figure to its code.

pub mod checkpoint;
pub mod discriminator;
pub mod loss;
pub mod train;

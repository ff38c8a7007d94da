//! # gan — the paper's adversarial half (Secs. 2.5–2.7, Fig. 2)
//!
//! In the order data flows (… → composite → loss ← discriminator):
//!
//! * [`config`] — every adversarial default, written once.
//! * [`reals`] — the discriminator's real views from a dataset's train cars.
//! * [`discriminator`] — the conditional discriminator: a view concatenated
//!   channel-wise with the canonical view, 4×4 stride-2 convolutions,
//!   LeakyReLU 0.2, batch norm, a final dense logit; instance and spectral
//!   norm as options.
//! * [`loss`] — eqs. (1) and (3) from logits in the stable softplus form, and R1.
//! * [`train`] — one iteration of Fig. 2: D steps, then a G step.
//! * [`checkpoint`] — its checkpoints (G, D, both optimizers, the random
//!   stream), resumable bit for bit, and its run for the one run loop.
//! * [`error`] — what stops training.
//! * [`prior`] — the adversarial losses of a learned prior: across cars
//!   (the paper's multi-scene baseline, `--loss cs236`) and in fine-tuning
//!   on one input (`prior-finetune-adversarial`).
//!
//! docs/design/paper.md maps every equation and figure to its code.

pub mod checkpoint;
pub mod config;
pub mod discriminator;
pub mod error;
pub mod loss;
pub mod pairing;
pub mod prior;
pub mod reals;
pub mod train;

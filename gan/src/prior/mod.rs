//! The adversarial losses of a learned prior (`nerf::prior`), each a term
//! the prior's trainer adds to its pixel loss:
//!
//! * [`across_cars`] — the paper's multi-scene baseline (Sec. 2.10, its
//!   CS236 project; `svrf prior train --loss cs236`): the canonical-view
//!   pixel loss plus a conditional adversarial loss on views at other poses.
//! * [`finetune`] — `prior-finetune-adversarial`: fine-tuning on one input
//!   with the same discriminator loss beside the pixel loss.

pub mod across_cars;
pub mod finetune;

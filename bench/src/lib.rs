//! # bench — how fast svrf is, beside the peers
//!
//! The four reference workloads of `../shared/peers/README.md` on the
//! shipping code, for the criterion benches (`benches/`), the probes and
//! A/B runs (`examples/`) and the fixture tests that start from the peers'
//! exact weights (`tests/`):
//!
//! * [`peers`] — the peers' fixtures and losses, and W4 (sgemm);
//! * [`fields`] — W1 `nerf-coarse` and W2 `nerf-tiny`: nerf's field and compositing;
//! * [`disc`] — W3 `disc`: gan's discriminator step.
//!
//! Nothing depends on this crate. Results and how to read them:
//! docs/perf/README.md.

pub mod disc;
pub mod fields;
pub mod peers;

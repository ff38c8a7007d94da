//! # svrf — what the `svrf` command calls
//!
//! The application on top of the pipeline (`nerf`), the scenes (`scene`)
//! and the adversarial half (`gan`):
//!
//! * [`fit`] — `svrf fit`'s modes that go past a plain pixel fit: the
//!   adversarial fit, the prior (feed-forward and fine-tuned) and drawings;
//! * [`experiment`] — the paper's experiment, the comparison of every
//!   method on held-out cars, the main job (`svrf demo`) and the sweep;
//! * [`report`] — what they write for people: the one-page HTML report and
//!   the plots;
//! * [`input`] — a user's photo made into a training view (GrabCut and masks);
//! * [`export`] — a field out as a mesh or point cloud (GLB, PLY, OBJ);
//! * [`eval`] — a fitted field against ground-truth views;
//! * [`preview`] — a mesh or procedural car seen at ring angles;
//! * [`output`] and [`error`] — what every job writes and what stops it;
//! * [`lock`] — one writer per output folder.

pub mod error;
pub mod eval;
pub mod experiment;
pub mod export;
pub mod fit;
pub mod input;
pub mod lock;
pub mod output;
pub mod preview;
pub mod report;

//! # nerf — svrf's generator and its data, in the order data flows
//!
//! pose → rays → samples → field → composite → loss:
//!
//! * [`bound`] — the scene's bounding sphere: near/far and the field's frame.
//! * [`rays`] — one ray per pixel, with its camera's near/far.
//! * [`sampling`] — stratified and hierarchical depths along rays.
//! * [`field`] — the radiance field (JaxNeRF's MLP and a CPU preset).
//! * [`composite`] — volume rendering: colour, opacity, depth.
//! * [`model`] — field + renderer: rays and whole images; [`render`] — what any renderable field offers.
//! * [`views`] — training views, eq. (6)'s weights, the supervised views, ray batches.
//! * [`loss`] — the pixel loss (eqs. 5–6).
//! * [`config`] — presets, model and training configurations (every default once).
//! * [`train`] — the pixel-loss trainer; [`checkpoint`] — its file format.
//! * [`run`] — the one run loop (progress, CSV, checkpoints, resume); [`fit`] — `svrf fit` as one call.
//! * [`eval`] — the one evaluator (per-angle metrics, the paper's signals).
//!
//! Beside the pipeline: [`occupancy`] (the grid that skips empty space),
//! [`precision`] (f32 or f64 fits) and [`prior`] (the learned prior: encoder,
//! conditioning, training, feed-forward and fine-tuned fits, and the
//! drawing read as a car's strokes, fills and silhouette that the sketch
//! prior trains on and is applied to).
//!
//! The camera, rig, images and metrics are `geometry`'s; the scenes and
//! datasets are `scene`'s.

pub mod bound;
pub mod checkpoint;
pub mod composite;
pub mod config;
pub mod eval;
pub mod field;
pub mod fit;
pub mod loss;
pub mod model;
pub mod occupancy;
#[cfg(test)]
mod occupancy_tests;
pub mod precision;
pub mod prior;
pub mod rays;
pub mod render;
pub mod run;
pub mod sampling;
pub mod train;
pub mod views;

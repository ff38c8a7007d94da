//! # nerf — svrf's generator and its data, in the order data flows
//!
//! pose → rays → samples → field → composite → loss:
//!
//! * [`camera`] — the paper's pinhole camera (eqs. 1–2, 4) and conventions.
//! * [`rig`] — the ring of cameras, the crop and resize, pose ↔ ring angle.
//! * [`bound`] — the scene's bounding sphere: near/far and the field's frame.
//! * [`rays`] — one ray per pixel, with its camera's near/far.
//! * [`sampling`] — stratified and hierarchical depths along rays.
//! * [`field`] — the radiance field (JaxNeRF's MLP and a CPU preset).
//! * [`composite`] — volume rendering: colour, opacity, depth.
//! * [`model`] — field + renderer: rays and whole images.
//! * [`views`] — training views, eq. (6)'s weights, the supervised views, ray batches.
//! * [`loss`] — the pixel loss (eqs. 5–6).
//! * [`config`] — presets, model and training configurations (every default once).
//! * [`train`] — the pixel-loss trainer; [`checkpoint`] — its file format.
//! * [`run`] — the one run loop (progress, CSV, checkpoints, resume); [`fit`] — `svrf fit` as one call.
//! * [`workload`] — the peers' W1/W2 benchmarks on this code.
//! * [`eval`] — the one evaluator (per-angle metrics, the paper's signals); [`metrics`] — PSNR/SSIM/IoU.
//!
//! And the data: [`scene`] (procedural cars, mesh import, the ray tracer
//! standing in for ShapeNet + pbrt), [`dataset`] (NeRF-synthetic/SRN formats,
//! the car dataset), [`image`] (RGBA images, PNG/GIF), [`input`] (a
//! user's photo made into a training view) and [`drawing`] (a drawing read
//! as a car's strokes, fills and silhouette).

pub mod bound;
pub mod camera;
pub mod checkpoint;
pub mod composite;
pub mod config;
pub mod dataset;
pub mod drawing;
pub mod eval;
pub mod export;
pub mod field;
pub mod fit;
pub mod image;
pub mod input;
pub mod loss;
pub mod metrics;
pub mod model;
pub mod occupancy;
#[cfg(test)]
mod occupancy_tests;
pub mod precision;
pub mod prior;
pub mod rays;
pub mod rig;
pub mod run;
pub mod sampling;
pub mod scene;
pub mod segment;
pub mod train;
pub mod views;
pub mod workload;

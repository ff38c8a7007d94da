//! # nerf — svrf's generator and its data
//!
//! * [`camera`] — the paper's pinhole camera (eqs. 1–2), the ring, the
//!   field-of-view crop (eq. 4), conventions.
//! * [`scene`] — procedural cars, OBJ/glTF import, a BVH ray tracer with
//!   declared effects: our stand-in for ShapeNet + pbrt.
//! * [`dataset`] — NeRF-synthetic and SRN layouts, pose conventions, and the
//!   car dataset generator.
//! * [`image`] — RGBA images, crop, area resize, PNG.
//! * [`field`], [`volume`], [`fit`], [`metrics`] — the radiance field, sampling and
//!   volume rendering, per-scene fitting with checkpoints, and PSNR/SSIM/IoU.

pub mod camera;
pub mod dataset;
pub mod field;
pub mod fit;
pub mod image;
pub mod metrics;
pub mod scene;
pub mod volume;

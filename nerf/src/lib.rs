//! # nerf — svrf's generator and its data
//!
//! * [`camera`] — the paper's pinhole camera (eqs. 1–2), the ring, the
//!   field-of-view crop (eq. 4), conventions.
//! * [`scene`] — procedural cars, OBJ/glTF import, a BVH ray tracer with
//!   declared effects: our stand-in for ShapeNet + pbrt.
//! * [`dataset`] — NeRF-synthetic and SRN layouts, pose conventions, and the
//!   car dataset generator.
//! * [`image`] — RGBA images, crop, area resize, PNG.

pub mod camera;
pub mod dataset;
pub mod image;
pub mod scene;

//! # geometry — what every stage of svrf shares
//!
//! * [`camera`] — the paper's pinhole camera (eqs. 1–2, 4), rays and poses.
//! * [`rig`] — the ring of cameras, the crop and resize, pose ↔ ring angle.
//! * [`image`] — RGBA images in linear light, PNG/GIF in and out.
//! * [`metrics`] — PSNR, SSIM, silhouette IoU, width and colour error.
//! * [`colour`] — the sRGB transfer curve.
//! * [`error`] — the file error the domain crates share.

pub mod camera;
pub mod colour;
pub mod error;
pub mod guard;
pub mod image;
pub mod metrics;
pub mod rig;

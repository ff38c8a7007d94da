//! The scene bound: the sphere the scene lies in, where every ray's near and
//! far depths come from, and the frame the field sees.
//!
//! A camera at distance d from the centre sees the scene between depths
//! `d − r` and `d + r` ([`SceneBound::near_far`]). Our own scenes are
//! normalised to a unit bounding-box diagonal (radius 0.5 around the
//! origin), so their bound is [`SceneBound::OBJECT`]: radius 0.6, the 0.5
//! plus a margin. A posed dataset's bound comes from its poses
//! ([`SceneBound::from_cameras`]) or from the user (`--bound`).
//!
//! The field sees points in the *field frame*, `(x − c)·(0.6 / r)`: every
//! scene enters the positional encoding at the scale our presets were tuned
//! for, and the object bound's frame is the world's (so the fits of our own
//! scenes are unchanged).

use geometry::camera::Camera;
use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// The radius of [`SceneBound::OBJECT`], and of the field frame's sphere.
pub const OBJECT_RADIUS: f32 = 0.6;

/// A sphere around the scene, in world units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneBound {
    pub centre: [f32; 3],
    pub radius: f32,
}

impl Default for SceneBound {
    fn default() -> Self {
        SceneBound::OBJECT
    }
}

/// A bound that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BoundError {
    #[error("the scene bound must be finite and > 0, not {0}")]
    Radius(f32),
    #[error("no cameras to derive a scene bound from")]
    NoCameras,
    #[error("camera {index} lies inside the scene bound (distance {distance:.3} ≤ radius {radius:.3}): give a smaller --bound")]
    CameraInside { index: usize, distance: f32, radius: f32 },
}

impl SceneBound {
    /// Our normalised object (radius 0.5 around the origin) plus a 0.1 margin.
    pub const OBJECT: SceneBound = SceneBound { centre: [0.0; 3], radius: OBJECT_RADIUS };

    /// A sphere of `radius` around `centre`, checked.
    pub fn new(centre: Vec3, radius: f32) -> Result<SceneBound, BoundError> {
        if !(radius.is_finite() && radius > 0.0 && centre.is_finite()) {
            return Err(BoundError::Radius(radius));
        }
        Ok(SceneBound { centre: centre.to_array(), radius })
    }

    /// The centre as a vector.
    pub fn centre(&self) -> Vec3 {
        Vec3::from_array(self.centre)
    }

    /// Near and far depths of `camera`: its distance to the centre ∓ the
    /// radius (near no closer than the camera's near plane).
    pub fn near_far(&self, camera: &Camera) -> (f32, f32) {
        let d = (camera.position() - self.centre()).length();
        ((d - self.radius).max(camera.near), d + self.radius)
    }

    /// The factor from world units to the field frame, `0.6 / r`.
    pub fn scale(&self) -> f32 {
        OBJECT_RADIUS / self.radius
    }

    /// A world point in the field frame, `(x − c)·(0.6 / r)`.
    pub fn to_field(&self, x: Vec3) -> Vec3 {
        (x - self.centre()) * self.scale()
    }

    /// The default bound of a posed dataset, from its poses alone (ours):
    /// - the centre is the point nearest to every camera's optical axis (least
    ///   squares, as Instant-NGP centres its scenes), or the origin when the
    ///   axes are nearly parallel;
    /// - the radius is the median over cameras of `d·sin(θ)`, where d is the
    ///   camera's distance to the centre and θ half its diagonal field of
    ///   view: the sphere whose outline passes through the image's corners.
    ///   An object every camera frames whole lies inside it.
    ///
    /// On the paper's ring (radius 3, 22°, cropped by eq. 4) this gives 0.62;
    /// for NeRF-synthetic cameras (radius 4, 0.69 rad) 1.82.
    pub fn from_cameras(cameras: &[Camera]) -> Result<SceneBound, BoundError> {
        SceneBound::of_cameras(cameras, None)
    }

    /// [`SceneBound::from_cameras`], with the radius `radius` when given
    /// (`--bound`); the centre is still the cameras' focus point.
    pub fn of_cameras(cameras: &[Camera], radius: Option<f32>) -> Result<SceneBound, BoundError> {
        if cameras.is_empty() {
            return Err(BoundError::NoCameras);
        }
        let centre = focus_point(cameras);
        if let Some(r) = radius {
            let bound = SceneBound::new(centre, r)?;
            bound.check_cameras_outside(cameras)?;
            return Ok(bound);
        }
        let mut radii: Vec<f32> = cameras
            .iter()
            .map(|c| {
                let half_diag = (0.5 * c.fov_x).tan() * (c.width as f32).hypot(c.height as f32) / c.width as f32;
                (c.position() - centre).length() * half_diag.atan().sin()
            })
            .collect();
        radii.sort_by(f32::total_cmp);
        let bound = SceneBound::new(centre, radii[radii.len() / 2])?;
        bound.check_cameras_outside(cameras)?;
        Ok(bound)
    }

    /// Every camera must see the sphere from outside.
    pub fn check_cameras_outside(&self, cameras: &[Camera]) -> Result<(), BoundError> {
        for (index, c) in cameras.iter().enumerate() {
            let distance = (c.position() - self.centre()).length();
            if distance <= self.radius {
                return Err(BoundError::CameraInside { index, distance, radius: self.radius });
            }
        }
        Ok(())
    }
}

/// The least-squares point nearest to every camera's optical axis:
/// `p = (Σ (I − ddᵀ))⁻¹ Σ (I − ddᵀ) o`. Nearly parallel axes (a
/// forward-facing capture) leave it undetermined; then the origin.
fn focus_point(cameras: &[Camera]) -> Vec3 {
    let (mut a, mut b) = (Mat3::ZERO, Vec3::ZERO);
    for c in cameras {
        let d = -c.c2w.z_axis.truncate().normalize();
        let m = Mat3::IDENTITY - Mat3::from_cols(d * d.x, d * d.y, d * d.z);
        a += m;
        b += m * c.position();
    }
    let a = a * (1.0 / cameras.len() as f32);
    let b = b * (1.0 / cameras.len() as f32);
    // The smallest eigenvalue of a is ≥ det / (largest²); a tiny det means parallel axes.
    if a.determinant().abs() < 1e-3 {
        return Vec3::ZERO;
    }
    a.inverse() * b
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::rig::Rig;

    #[test]
    fn the_ring_and_nerf_synthetic_bounds_come_from_the_poses() {
        let rig = Rig::default();
        let ring: Vec<Camera> = (0..6).map(|k| rig.camera(60.0 * k as f32)).collect();
        let b = SceneBound::from_cameras(&ring).unwrap();
        assert!(b.centre().length() < 1e-4, "{b:?}");
        assert!((b.radius - 0.618).abs() < 0.01, "{b:?}");
        // A hemisphere at radius 4 around (1, 0, −2), Blender's 0.6911 rad.
        let c = Vec3::new(1.0, 0.0, -2.0);
        let cams: Vec<Camera> = (0..8)
            .map(|k| {
                let mut cam = Camera::on_ring(45.0 * k as f32, 10.0 + 5.0 * k as f32, 4.0, 39.6, 800, 800);
                cam.c2w.w_axis += c.extend(0.0);
                cam
            })
            .collect();
        let b = SceneBound::from_cameras(&cams).unwrap();
        assert!((b.centre() - c).length() < 1e-3, "{b:?}");
        assert!((b.radius - 1.82).abs() < 0.02, "{b:?}");
        let (near, far) = b.near_far(&cams[0]);
        assert!((near - (4.0 - b.radius)).abs() < 1e-3 && (far - (4.0 + b.radius)).abs() < 1e-3);
        assert!((b.to_field(c + Vec3::X * b.radius) - Vec3::X * OBJECT_RADIUS).length() < 1e-5);
    }

    #[test]
    fn parallel_axes_centre_on_the_origin_and_bad_bounds_are_errors() {
        let cams: Vec<Camera> = (0..3)
            .map(|k| {
                let mut cam = Camera::paper(0.0, 32);
                cam.c2w.w_axis.x += k as f32;
                cam
            })
            .collect();
        assert_eq!(focus_point(&cams), Vec3::ZERO);
        assert!(matches!(SceneBound::new(Vec3::ZERO, f32::NAN), Err(BoundError::Radius(_))));
        let e = SceneBound::new(Vec3::ZERO, 5.0).unwrap().check_cameras_outside(&cams).unwrap_err();
        assert!(e.to_string().contains("camera 0 lies inside"), "{e}");
        assert_eq!(SceneBound::from_cameras(&[]), Err(BoundError::NoCameras));
        let (near, far) = SceneBound::default().near_far(&Camera::paper(0.0, 8));
        assert!((near - 2.4).abs() < 1e-5 && (far - 3.6).abs() < 1e-5);
    }
}

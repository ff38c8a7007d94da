//! The pinhole camera of the paper (Sec. 2.9.3, Fig. 4; eqs. 1–2 and 4).
//!
//! # Conventions (tested in this file)
//! * World: right-handed, **y up**. Normalised cars face **+x** (their
//!   front) and are mirror-symmetric under z → −z (see `scene::import`).
//! * Camera: OpenGL/Blender, +x right, +y up, looking down **−z**. `c2w` maps
//!   camera coordinates to world coordinates; its columns are the camera's
//!   right, up and backward axes and its position.
//! * The ring: a camera at angle θ (degrees, about +y, right-handed) sits at
//!   `r·(sin θ, 0, cos θ)` and looks at the origin. **θ = 0 looks along −z at
//!   the car's side** (the paper's canonical view: its mirror image is the
//!   view from θ = 180°, Sec. 2.8); θ = 90° sits on +x and sees the front.
//! * Pixels: (0, 0) is the top-left pixel; pixel (i, j) has its centre at
//!   (i + ½, j + ½); the image y axis points down.
//!
//! # The paper's symbols
//! Eqs. (1)–(2) write the intrinsics K and `T_c2w = RK` loosely. Here K is
//! the standard pinhole matrix `[[f, 0, W/2], [0, f, H/2], [0, 0, 1]]` with
//! `f = (W/2) / tan(fov_x/2)` (22° → f = 2.586·W/2), and `c2w = [R | t]` is a
//! rigid transform: a pixel's ray direction is `R · (K⁻¹ (u, v, 1))` with the
//! y and z signs flipped for the OpenGL camera, and its origin is t.
//! Eq. (4): cropping the width to αW narrows the field of view to
//! `2·atan(α·tan(fov/2))` ([`Camera::cropped`]).

use glam::{Mat3, Mat4, Vec3, Vec4};

/// A ray `o + t·d`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
}

impl Ray {
    /// The point at distance `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }
}

/// Why a pose was rejected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PoseError {
    #[error("pose holds non-finite values")]
    NonFinite,
    #[error("pose rotation is not orthonormal (error {0:.2e}); a camera-to-world matrix must be a rigid transform")]
    NotRigid(f32),
    #[error("pose's last row is {0:?}, expected [0, 0, 0, 1]")]
    NotAffine([f32; 4]),
    #[error("field of view {0}° is outside (0°, 180°)")]
    BadFov(f32),
    #[error("image size {0}×{1} is empty")]
    EmptyImage(u32, u32),
}

/// A pinhole camera with square pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Camera-to-world rigid transform (OpenGL camera axes).
    pub c2w: Mat4,
    pub width: u32,
    pub height: u32,
    /// Horizontal field of view, radians.
    pub fov_x: f32,
    /// Near plane distance (the paper's 0.01).
    pub near: f32,
}

/// The paper's ring: radius 3, fov 22°, near plane 0.01 (Sec. 2.9.3).
pub const RING_RADIUS: f32 = 3.0;
/// Field of view of the paper's renders, degrees.
pub const PAPER_FOV_DEG: f32 = 22.0;
/// Near plane of the paper's renders.
pub const PAPER_NEAR: f32 = 0.01;

/// A camera-to-world matrix at `eye` looking at `target` with `up` (OpenGL axes).
pub fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let back = (eye - target).normalize();
    let right = up.cross(back).normalize();
    let true_up = back.cross(right);
    Mat4::from_cols(right.extend(0.0), true_up.extend(0.0), back.extend(0.0), eye.extend(1.0))
}

impl Camera {
    /// A camera on the paper's ring at `theta_deg` (about +y) and
    /// `elevation_deg` above the xz-plane, looking at the origin.
    pub fn on_ring(theta_deg: f32, elevation_deg: f32, radius: f32, fov_deg: f32, width: u32, height: u32) -> Camera {
        let (t, e) = (theta_deg.to_radians(), elevation_deg.to_radians());
        let eye = radius * Vec3::new(e.cos() * t.sin(), e.sin(), e.cos() * t.cos());
        Camera { c2w: look_at(eye, Vec3::ZERO, Vec3::Y), width, height, fov_x: fov_deg.to_radians(), near: PAPER_NEAR }
    }

    /// The paper's camera at `theta_deg` on the xz ring, `size`×`size`.
    pub fn paper(theta_deg: f32, size: u32) -> Camera {
        Camera::on_ring(theta_deg, 0.0, RING_RADIUS, PAPER_FOV_DEG, size, size)
    }

    /// Checks the pose is finite and rigid and the intrinsics sensible.
    pub fn validate(&self) -> Result<(), PoseError> {
        validate_c2w(&self.c2w)?;
        let fov = self.fov_x.to_degrees();
        if !(fov > 0.0 && fov < 180.0) {
            return Err(PoseError::BadFov(fov));
        }
        if self.width == 0 || self.height == 0 {
            return Err(PoseError::EmptyImage(self.width, self.height));
        }
        Ok(())
    }

    /// Focal length in pixels, `f = (W/2)/tan(fov_x/2)`.
    pub fn focal(&self) -> f32 {
        0.5 * self.width as f32 / (0.5 * self.fov_x).tan()
    }

    /// The intrinsics K (pixel coordinates, y down).
    pub fn intrinsics(&self) -> Mat3 {
        let f = self.focal();
        Mat3::from_cols(
            Vec3::new(f, 0.0, 0.0),
            Vec3::new(0.0, f, 0.0),
            Vec3::new(0.5 * self.width as f32, 0.5 * self.height as f32, 1.0),
        )
    }

    /// The camera's position in the world.
    pub fn position(&self) -> Vec3 {
        self.c2w.w_axis.truncate()
    }

    /// The ray through continuous pixel coordinates (x right, y down);
    /// pixel (i, j)'s centre is (i + 0.5, j + 0.5).
    pub fn ray(&self, px: f32, py: f32) -> Ray {
        let d = self.camera_dir(px, py);
        let dir = self.c2w.transform_vector3(d).normalize();
        Ray { origin: self.position(), dir }
    }

    /// The un-normalised camera-space direction `((x − W/2)/f, −(y − H/2)/f, −1)`
    /// (JaxNeRF's convention: z = −1, so a sample at t lies at depth t).
    pub fn camera_dir(&self, px: f32, py: f32) -> Vec3 {
        let f = self.focal();
        Vec3::new((px - 0.5 * self.width as f32) / f, -(py - 0.5 * self.height as f32) / f, -1.0)
    }

    /// Eq. (4): removes `crop` pixels from every side; the field of view
    /// shrinks to `2·atan(α·tan(fov/2))`, α = (W − 2·crop)/W, so each kept
    /// pixel keeps its ray.
    pub fn cropped(&self, crop: u32) -> Camera {
        let w = self.width.saturating_sub(2 * crop);
        let h = self.height.saturating_sub(2 * crop);
        let alpha = w as f32 / self.width as f32;
        Camera { width: w, height: h, fov_x: 2.0 * (alpha * (0.5 * self.fov_x).tan()).atan(), ..*self }
    }

    /// The same view at another resolution (the field of view is kept).
    pub fn resized(&self, width: u32, height: u32) -> Camera {
        Camera { width, height, ..*self }
    }
}

/// Checks a camera-to-world matrix is finite, affine and rigid.
pub fn validate_c2w(m: &Mat4) -> Result<(), PoseError> {
    if !m.to_cols_array().iter().all(|v| v.is_finite()) {
        return Err(PoseError::NonFinite);
    }
    let row = m.row(3);
    if (row - Vec4::new(0.0, 0.0, 0.0, 1.0)).abs().max_element() > 1e-4 {
        return Err(PoseError::NotAffine(row.to_array()));
    }
    let r = Mat3::from_mat4(*m);
    let err = (r.transpose() * r - Mat3::IDENTITY).to_cols_array().iter().fold(0.0f32, |a, v| a.max(v.abs()));
    if err > 1e-3 || r.determinant() < 0.0 {
        return Err(PoseError::NotRigid(err));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn theta_zero_looks_along_minus_z() {
        let c = Camera::paper(0.0, 64);
        assert_abs_diff_eq!(c.position().z, 3.0, epsilon = 1e-6);
        let r = c.ray(32.0, 32.0); // the image centre
        assert_abs_diff_eq!(r.dir.z, -1.0, epsilon = 1e-6);
        // θ = 90° sits on +x and looks along −x.
        let c = Camera::paper(90.0, 64);
        assert_abs_diff_eq!(c.position().x, 3.0, epsilon = 1e-5);
        assert_abs_diff_eq!(c.ray(32.0, 32.0).dir.x, -1.0, epsilon = 1e-5);
    }

    #[test]
    fn right_handed_axes_and_pixel_centres() {
        let c = Camera::paper(0.0, 4);
        let m = c.c2w;
        // right × up = backward (right-handed).
        assert_abs_diff_eq!(
            m.x_axis.truncate().cross(m.y_axis.truncate()).dot(m.z_axis.truncate()),
            1.0,
            epsilon = 1e-6
        );
        // Pixel (0,0)'s centre is up and to the left: from θ = 0, left is −x, up is +y.
        let r = c.ray(0.5, 0.5);
        assert!(r.dir.x < 0.0 && r.dir.y > 0.0);
        // Pixel centres of a 4-wide image are symmetric about the axis.
        let a = c.ray(0.5, 2.0).dir.x;
        let b = c.ray(3.5, 2.0).dir.x;
        assert_abs_diff_eq!(a, -b, epsilon = 1e-6);
        // The edge of the image is at half the field of view.
        let edge = c.ray(4.0, 2.0).dir;
        assert_abs_diff_eq!(edge.x.atan2(-edge.z).to_degrees(), 11.0, epsilon = 1e-3);
    }

    #[test]
    fn intrinsics_agree_with_22_degrees() {
        let c = Camera::paper(0.0, 256);
        assert_abs_diff_eq!(c.focal(), 128.0 / (11f32.to_radians()).tan(), epsilon = 1e-3);
        let k = c.intrinsics();
        assert_abs_diff_eq!(k.z_axis.x, 128.0);
        // K·(camera dir scaled to z = 1, y flipped) lands on the pixel.
        let d = c.camera_dir(200.5, 17.5);
        let p = k * Vec3::new(d.x / -d.z, -d.y / -d.z, 1.0);
        assert_abs_diff_eq!(p.x, 200.5, epsilon = 1e-3);
        assert_abs_diff_eq!(p.y, 17.5, epsilon = 1e-3);
    }

    /// Eq. (4): a pixel of the cropped camera sees exactly what the
    /// corresponding pixel of the full image saw.
    #[test]
    fn cropped_rays_match_the_crop() {
        let full = Camera::paper(37.0, 256);
        let crop = full.cropped(30);
        assert_eq!((crop.width, crop.height), (196, 196));
        for (i, j) in [(0.5f32, 0.5f32), (97.5, 13.5), (195.5, 195.5)] {
            let a = crop.ray(i, j).dir;
            let b = full.ray(i + 30.0, j + 30.0).dir;
            assert!((a - b).length() < 1e-5, "{a} vs {b}");
        }
        // Resizing the crop to 32×32 keeps the field of view: pixel centres
        // of the small image hit the centres of 196/32-pixel blocks.
        let small = crop.resized(32, 32);
        let a = small.ray(0.5, 0.5).dir;
        let s = 196.0 / 32.0;
        let b = full.ray(30.0 + 0.5 * s, 30.0 + 0.5 * s).dir;
        assert!((a - b).length() < 1e-5);
    }

    #[test]
    fn bad_poses_are_rejected() {
        let mut c = Camera::paper(0.0, 8);
        assert!(c.validate().is_ok());
        c.c2w.x_axis.x = f32::NAN;
        assert_eq!(c.validate(), Err(PoseError::NonFinite));
        let mut c = Camera::paper(0.0, 8);
        c.c2w.x_axis *= 2.0;
        assert!(matches!(c.validate(), Err(PoseError::NotRigid(_))));
        let mut c = Camera::paper(0.0, 8);
        c.c2w = Mat4::ZERO;
        assert!(c.validate().is_err());
    }
}

//! Pose conventions and conversions.
//!
//! * **OpenGL/Blender camera** (ours, NeRF-synthetic): +x right, +y up,
//!   looking down −z.
//! * **OpenCV camera** (SRN, pixelNeRF, COLMAP): +x right, +y down, looking
//!   down +z.
//!
//! The two differ by flipping the camera's y and z axes, a right
//! multiplication by `diag(1, −1, −1, 1)`, which is its own inverse.
//! SRN cars also use a **z-up** world where ours is **y-up**; the world
//! change maps (x, y, z)_z-up to (x, z, −y)_y-up.

use geometry::camera::{validate_c2w, PoseError};
use glam::{Mat4, Vec4};

const FLIP_YZ: Mat4 = Mat4::from_cols(Vec4::X, Vec4::NEG_Y, Vec4::NEG_Z, Vec4::W);

/// The world change from a z-up world to our y-up world.
pub const Z_UP_TO_Y_UP: Mat4 = Mat4::from_cols(Vec4::X, Vec4::NEG_Z, Vec4::Y, Vec4::W);

/// OpenGL camera-to-world → OpenCV camera-to-world (same world).
pub fn opengl_to_opencv(c2w: Mat4) -> Mat4 {
    c2w * FLIP_YZ
}

/// OpenCV camera-to-world → OpenGL camera-to-world (same world).
pub fn opencv_to_opengl(c2w: Mat4) -> Mat4 {
    c2w * FLIP_YZ
}

/// An SRN pose (OpenCV camera, z-up world) as our camera-to-world matrix
/// (OpenGL camera, y-up world), validated.
pub fn srn_to_ours(c2w_srn: Mat4) -> Result<Mat4, PoseError> {
    validate_c2w(&c2w_srn)?;
    Ok(Z_UP_TO_Y_UP * opencv_to_opengl(c2w_srn))
}

/// A 4×4 from 16 row-major values (the text formats store rows).
pub fn from_rows(v: &[f32; 16]) -> Mat4 {
    Mat4::from_cols_array(v).transpose()
}

/// The 16 row-major values of a 4×4.
pub fn to_rows(m: &Mat4) -> [f32; 16] {
    m.transpose().to_cols_array()
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::camera::Camera;
    use glam::Vec3;

    #[test]
    fn round_trip_and_a_known_camera() {
        let ours = Camera::paper(33.0, 8).c2w;
        let cv = opengl_to_opencv(ours);
        assert!(opencv_to_opengl(cv).abs_diff_eq(ours, 1e-6));
        // The OpenCV camera's +z looks at the origin, its +y points down.
        let pos = cv.w_axis.truncate();
        let fwd = cv.z_axis.truncate();
        assert!((fwd + pos.normalize()).length() < 1e-5);
        assert!(cv.y_axis.truncate().dot(Vec3::Y) < -0.99);
        // Rows round trip.
        assert_eq!(from_rows(&to_rows(&ours)), ours);
    }

    #[test]
    fn srn_world_becomes_y_up() {
        // An SRN camera at +z (up) above the origin... take one on the z-up
        // equator at +x, OpenCV axes: forward −x, down −z, right = down × forward.
        let fwd = Vec3::NEG_X;
        let down = Vec3::NEG_Z;
        let right = down.cross(fwd);
        let m =
            Mat4::from_cols(right.extend(0.0), down.extend(0.0), fwd.extend(0.0), Vec3::new(1.3, 0.0, 0.0).extend(1.0));
        let ours = srn_to_ours(m).unwrap();
        // Our camera: looks down −z_cam at the origin, up = world +y.
        assert!((ours.z_axis.truncate() - Vec3::X).length() < 1e-6);
        assert!((ours.y_axis.truncate() - Vec3::Y).length() < 1e-6);
        assert!(srn_to_ours(Mat4::ZERO).is_err());
    }
}

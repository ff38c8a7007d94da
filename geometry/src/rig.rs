//! The paper's camera rig, in one value: the ring of cameras (Sec. 2.9.3:
//! radius 3, fov 22°), the crop of eq. (4) and the resize of Sec. 2.9.4
//! (256 → 196 → 32 px), and the inverse map from a camera to its ring angle.
//!
//! A dataset stores its rig in `split.json` (`dataset::cars::Split`); every
//! consumer reads it from there (or takes the default for a lone image) and
//! passes it down, so a 64-px dataset is trained and evaluated with 64-px
//! cameras.

use crate::camera::{Camera, PAPER_FOV_DEG, RING_RADIUS};
use serde::{Deserialize, Serialize};

/// The angles of the paper's Fig. 8 rows, degrees on the ring.
pub const EVAL_ANGLES: [f32; 6] = [0.0, 45.0, 90.0, 180.0, 225.0, 270.0];

/// The ring angles the width ratio is measured at: every 15° (ours).
pub const WIDTH_ANGLES: [f32; 24] = {
    let mut a = [0.0; 24];
    let mut k = 0;
    while k < 24 {
        a[k] = 15.0 * k as f32;
        k += 1;
    }
    a
};

/// The size in pixels of the cameras the width ratio is measured with
/// (ours): a car's side is ~24 px wide through them and its front ~11, so
/// one pixel moves the ratio by ~0.04; 64 px would halve that for four times
/// the renders, and the 24 views already cost four times the six
/// evaluation views.
pub const WIDTH_SIZE: u32 = 32;

/// How a view is rendered and shrunk: the ring camera at `render_size`,
/// `crop` pixels removed from each side (eq. 4), area-resized to `out_size`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    /// Render size (the paper: 256).
    pub render_size: u32,
    /// Pixels removed from each side (the paper: 30).
    pub crop: u32,
    /// Final size (the paper: 32).
    pub out_size: u32,
}

impl Default for Rig {
    /// The paper's: 256 px, 30 px crop, 32 px.
    fn default() -> Self {
        Rig { render_size: 256, crop: 30, out_size: 32 }
    }
}

impl Rig {
    /// The paper's rig at another final size.
    pub fn with_out_size(out_size: u32) -> Rig {
        Rig { out_size, ..Rig::default() }
    }

    /// The uncropped ring camera at `theta_deg` (what the renderer shoots).
    pub fn render_camera(&self, theta_deg: f32) -> Camera {
        self.render_camera_at(theta_deg, 0.0)
    }

    /// The camera of the final image at `theta_deg`: the ring camera,
    /// cropped (eq. 4), then resized (same field of view).
    pub fn camera(&self, theta_deg: f32) -> Camera {
        self.camera_at(theta_deg, 0.0)
    }

    /// [`Rig::render_camera`] raised `elevation_deg` above the ring (same
    /// radius, looking at the origin).
    pub fn render_camera_at(&self, theta_deg: f32, elevation_deg: f32) -> Camera {
        Camera::on_ring(theta_deg, elevation_deg, RING_RADIUS, PAPER_FOV_DEG, self.render_size, self.render_size)
    }

    /// [`Rig::camera`] raised `elevation_deg` above the ring.
    pub fn camera_at(&self, theta_deg: f32, elevation_deg: f32) -> Camera {
        self.render_camera_at(theta_deg, elevation_deg).cropped(self.crop).resized(self.out_size, self.out_size)
    }
}

/// The ring camera at `theta_deg` before the crop, at `size` pixels: it
/// frames the car with the crop's margin on every side (30 of 256 px in
/// the paper's rig), so no silhouette touches the border. The width ratio
/// is measured through these ([`crate::metrics::width_ratio`]).
pub fn framing_camera(theta_deg: f32, size: u32) -> Camera {
    Camera::on_ring(theta_deg, 0.0, RING_RADIUS, PAPER_FOV_DEG, size, size)
}

/// The ring angle whose view is the mirror image of the view at `pose_deg`
/// under the symmetry assumption (Sec. 2.8: cars are symmetric under
/// z → −z). Reflecting the camera at θ = atan2(x, z) through z = 0 puts it
/// at atan2(x, −z) = 180° − θ; the input at 0° mirrors to 180°.
pub fn mirror_pose(pose_deg: f32) -> f32 {
    (180.0 - pose_deg).rem_euclid(360.0)
}

/// Degrees of a camera on the ring, from its position (the inverse of
/// [`Rig::camera`]'s pose: θ = atan2(x, z), in [0°, 360°)).
pub fn ring_angle(camera: &Camera) -> f32 {
    let p = camera.position();
    p.x.atan2(p.z).to_degrees().rem_euclid(360.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_angle_inverts_the_rig_pose() {
        let rig = Rig::default();
        for a in [0.0, 45.0, 90.0, 180.0, 225.0, 270.0, 359.0] {
            assert!((ring_angle(&rig.camera(a)) - a).abs() < 1e-3, "{a}");
        }
        assert_eq!((rig.camera(0.0).width, Rig::with_out_size(64).camera(0.0).width), (32, 64));
    }
}

//! Training views: an image paired with its camera's rays, the paper's
//! per-pixel weights (eq. 6), the supervised views of a single-view fit
//! (the canonical view and, with the symmetry assumption, its mirror at
//! 180°, Sec. 2.8), and batches of rays drawn from them by index.

use crate::bound::SceneBound;
use crate::rays::{camera_rays, Rays};
use geometry::camera::Camera;
use geometry::image::Image;
use geometry::rig::Rig;
use ndarray::Array2;
use rand::seq::SliceRandom;
use rand::Rng;

/// A view that cannot be trained on.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ViewError {
    #[error("image is {image_w}×{image_h} px but its camera is {camera_w}×{camera_h} px: its pixels would be paired with the wrong rays")]
    SizeMismatch { image_w: u32, image_h: u32, camera_w: u32, camera_h: u32 },
}

/// One training image: its rays, target colours and eq. (6) weights.
#[derive(Clone)]
pub struct TrainView {
    pub rays: Rays,
    /// (R, 3) target RGB, composited over black.
    pub target: Array2<f32>,
    /// (R, 1) target alpha.
    pub alpha: Array2<f32>,
    /// (R, 1) per-pixel weights of eq. (6) (ones when unweighted).
    pub weights: Array2<f32>,
}

/// Eq. (6): `wᵢ = (1 + β·[xᵢ ≠ 0]) / Σⱼ (1 + β·[xⱼ ≠ 0])`, times N so that
/// β = 0 (or None) gives the plain L2 of eq. (5). A pixel counts as "≠ 0"
/// when any channel exceeds 1/255 (the object, on a black background).
pub fn pixel_weights(image: &Image, beta: Option<f32>) -> Array2<f32> {
    let n = image.data.len();
    let beta = beta.unwrap_or(0.0);
    let raw: Vec<f32> =
        image.data.iter().map(|p| 1.0 + beta * f32::from(u8::from(p[..3].iter().any(|&v| v > 1.0 / 255.0)))).collect();
    let sum: f32 = raw.iter().sum();
    Array2::from_shape_fn((n, 1), |(k, _)| raw[k] / sum * n as f32)
}

impl TrainView {
    /// The view of our normalised object ([`SceneBound::OBJECT`]) in
    /// `image`, seen by `camera`, weighted by eq. (6) with `beta`.
    /// An image whose size differs from the camera's is an error.
    pub fn new(camera: &Camera, image: &Image, beta: Option<f32>) -> Result<TrainView, ViewError> {
        TrainView::within(camera, image, beta, &SceneBound::OBJECT)
    }

    /// [`TrainView::new`] for a scene inside `bound`: its rays' near and far.
    pub fn within(
        camera: &Camera,
        image: &Image,
        beta: Option<f32>,
        bound: &SceneBound,
    ) -> Result<TrainView, ViewError> {
        if (image.width, image.height) != (camera.width, camera.height) {
            return Err(ViewError::SizeMismatch {
                image_w: image.width,
                image_h: image.height,
                camera_w: camera.width,
                camera_h: camera.height,
            });
        }
        let n = image.data.len();
        let target = Array2::from_shape_fn((n, 3), |(k, c)| image.data[k][c]);
        let alpha = Array2::from_shape_fn((n, 1), |(k, _)| image.data[k][3]);
        Ok(TrainView { rays: camera_rays(camera, bound), target, alpha, weights: pixel_weights(image, beta) })
    }
}

/// The pixel-supervised views of a single-view fit: `canonical` at
/// `pose_deg` and, with `symmetry` (Sec. 2.8), its mirror image as the view
/// from `pose_deg + 180°`.
pub fn supervised_views(
    rig: &Rig,
    canonical: &Image,
    pose_deg: f32,
    symmetry: bool,
    beta: Option<f32>,
) -> Result<Vec<TrainView>, ViewError> {
    let mut views = vec![TrainView::new(&rig.camera(pose_deg), canonical, beta)?];
    if symmetry {
        views.push(TrainView::new(&rig.camera(geometry::rig::mirror_pose(pose_deg)), &canonical.mirrored(), beta)?);
    }
    Ok(views)
}

/// The rays of one step with their targets.
pub struct RayBatch {
    pub rays: Rays,
    /// (R, 3) target colours over black, (R, 1) alphas, (R, 1) eq. (6) weights.
    pub target: Array2<f32>,
    pub alpha: Array2<f32>,
    pub weights: Array2<f32>,
}

/// `n` rays drawn uniformly without replacement from all pixels of all
/// `views` (all of them, in order, when `n` is 0 or too large). Only the
/// `n` indices are drawn (`rand::seq::index::sample`: O(n), whatever the
/// views' size), and rows are copied straight from each view by index, so a
/// step costs the same for 32×32 and 800×800 views.
pub fn sample_batch(views: &[TrainView], n: usize, rng: &mut impl Rng) -> RayBatch {
    let total: usize = views.iter().map(|v| v.rays.len()).sum();
    let idx: Vec<usize> =
        if n == 0 || n >= total { (0..total).collect() } else { rand::seq::index::sample(rng, total, n).into_vec() };
    gather(views, &idx)
}

/// [`sample_batch`] by a full shuffle of every pixel index, truncated to
/// `n`: O(all pixels) a step. The priors keep it, so that the shipped
/// priors' loss logs replay (`tests/tests/shipped_priors.rs`); their views
/// are 32 px, where the shuffle costs little.
pub fn shuffled_batch(views: &[TrainView], n: usize, rng: &mut impl Rng) -> RayBatch {
    let total: usize = views.iter().map(|v| v.rays.len()).sum();
    let mut idx: Vec<usize> = (0..total).collect();
    if n != 0 && n < total {
        idx.shuffle(rng);
        idx.truncate(n);
    }
    gather(views, &idx)
}

/// The rays at global pixel indices `idx` (views in order, pixels in row
/// order within each), each with its own view's near and far.
fn gather(views: &[TrainView], idx: &[usize]) -> RayBatch {
    let offsets: Vec<usize> =
        views.iter().scan(0, |acc, v| Some(std::mem::replace(acc, *acc + v.rays.len()))).collect();
    let m = idx.len();
    let mut b = RayBatch {
        rays: Rays {
            origins: Array2::zeros((m, 3)),
            dirs: Array2::zeros((m, 3)),
            near: ndarray::Array1::zeros(m),
            far: ndarray::Array1::zeros(m),
        },
        target: Array2::zeros((m, 3)),
        alpha: Array2::zeros((m, 1)),
        weights: Array2::zeros((m, 1)),
    };
    for (row, &g) in idx.iter().enumerate() {
        let v = offsets.partition_point(|&o| o <= g) - 1;
        let (view, k) = (&views[v], g - offsets[v]);
        b.rays.origins.row_mut(row).assign(&view.rays.origins.row(k));
        b.rays.dirs.row_mut(row).assign(&view.rays.dirs.row(k));
        (b.rays.near[row], b.rays.far[row]) = (view.rays.near[k], view.rays.far[k]);
        b.target.row_mut(row).assign(&view.target.row(k));
        b.alpha.row_mut(row).assign(&view.alpha.row(k));
        b.weights.row_mut(row).assign(&view.weights.row(k));
    }
    b
}

/// Every ray of `view`, as a batch.
pub fn whole_view(view: &TrainView) -> RayBatch {
    RayBatch {
        rays: view.rays.clone(),
        target: view.target.clone(),
        alpha: view.alpha.clone(),
        weights: view.weights.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn image(w: u32, lit: &[usize]) -> Image {
        let mut img = Image::new(w, w);
        for &k in lit {
            img.data[k] = [0.5, 0.5, 0.5, 1.0];
        }
        img
    }

    #[test]
    fn eq6_weights_sum_to_n_and_favour_the_object() {
        let img = image(4, &[0, 5]);
        let w = pixel_weights(&img, Some(9.0));
        approx::assert_abs_diff_eq!(w.sum(), 16.0, epsilon = 1e-4);
        // (1 + 9) / (14 + 2·10) · 16 against 1 / 34 · 16.
        approx::assert_abs_diff_eq!(w[[0, 0]], 160.0 / 34.0, epsilon = 1e-5);
        approx::assert_abs_diff_eq!(w[[1, 0]], 16.0 / 34.0, epsilon = 1e-5);
        assert!(pixel_weights(&img, None).iter().all(|&v| (v - 1.0).abs() < 1e-6));
    }

    #[test]
    fn a_wrong_sized_image_is_an_error() {
        let rig = Rig::default();
        let e = TrainView::new(&rig.camera(0.0), &Image::new(64, 64), None).err().unwrap();
        assert!(e.to_string().contains("64×64 px but its camera is 32×32"), "{e}");
        assert_eq!(supervised_views(&rig, &Image::new(32, 32), 0.0, true, None).unwrap().len(), 2);
    }

    #[test]
    fn batches_draw_distinct_rows_from_every_view() {
        let rig = Rig::with_out_size(4);
        let views = supervised_views(&rig, &image(4, &[3]), 0.0, true, None).unwrap();
        let b = sample_batch(&views, 20, &mut ChaCha8Rng::seed_from_u64(0));
        assert_eq!(b.rays.len(), 20);
        let all = sample_batch(&views, 0, &mut ChaCha8Rng::seed_from_u64(0));
        assert_eq!(all.rays.len(), 32);
        // The second half of "all" is the mirrored view, seen from the other side.
        assert!((all.rays.origins[[0, 2]] + all.rays.origins[[16, 2]]).abs() < 1e-5);
        assert_eq!(all.target[[3, 0]], 0.5);
    }

    #[test]
    fn each_ray_keeps_its_own_views_near_and_far() {
        let bound = SceneBound::new(glam::Vec3::ZERO, 1.0).unwrap();
        let cams = [3.0, 5.0].map(|r| Camera::on_ring(0.0, 0.0, r, 22.0, 4, 4));
        let views: Vec<TrainView> =
            cams.iter().map(|c| TrainView::within(c, &image(4, &[]), None, &bound).unwrap()).collect();
        let b = sample_batch(&views, 20, &mut ChaCha8Rng::seed_from_u64(3));
        for r in 0..b.rays.len() {
            // The camera at z = 5 sees the unit sphere between 4 and 6, the one at 3 between 2 and 4.
            let far_cam = b.rays.origins[[r, 2]] > 4.0;
            let (near, far) = if far_cam { (4.0, 6.0) } else { (2.0, 4.0) };
            assert!((b.rays.near[r] - near).abs() < 1e-5 && (b.rays.far[r] - far).abs() < 1e-5, "ray {r}");
        }
        assert!(b.rays.origins.column(2).iter().any(|&z| z > 4.0) && b.rays.origins.column(2).iter().any(|&z| z < 4.0));
    }
}

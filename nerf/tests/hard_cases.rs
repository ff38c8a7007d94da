//! Hard cases of the generator (docs/design/autodiff.md, "Hard cases"): each
//! against an exact reference.

use geometry::image::Image;
use ndarray::Array2;
use nerf::bound::SceneBound;
use nerf::config::{FitConfig, Preset};
use nerf::rays::Rays;
use nerf::sampling::sample_points;
use nerf::train::{FitError, Trainer};
use nerf::views::TrainView;

/// A zero direction (a degenerate ray) normalises to the zero vector, not
/// NaN: the view-direction input stays finite. f32 and f64 alike.
#[test]
fn normalising_a_zero_view_direction_gives_zero_not_nan() {
    let rays = Rays {
        origins: Array2::zeros((2, 3)),
        dirs: Array2::from_shape_vec((2, 3), vec![0.0, 0.0, 0.0, 0.0, 0.0, -2.0]).unwrap(),
        near: ndarray::arr1(&[1.0, 1.0]),
        far: ndarray::arr1(&[2.0, 2.0]),
    };
    let t = Array2::from_elem((2, 3), 1.5f32);
    let (p64, d64) = sample_points::<f64>(&rays, &t, &SceneBound::OBJECT);
    let (_, d32) = sample_points::<f32>(&rays, &t, &SceneBound::OBJECT);
    assert!(p64.iter().chain(d64.iter()).all(|v| v.is_finite()) && d32.iter().all(|v| v.is_finite()));
    assert!(d64.row(0).iter().all(|&v| v == 0.0), "zero stays zero");
    assert_eq!(d64.row(3).to_vec(), vec![0.0, 0.0, -1.0], "the other ray is unit length");
}

/// A NaN reaching the gradient: the trainer's guard refuses the step, and
/// no weight (nor Adam's state, nor the step counter) changes.
#[test]
fn a_nan_gradient_is_refused_and_no_weight_changes() {
    let mut fit = FitConfig::preset(Preset::Fast);
    fit.train.rays_per_step = 64;
    let mut tr = Trainer::new(fit);
    let mut img = Image::new(8, 8);
    img.data[27] = [0.5, 0.4, 0.3, 1.0];
    let cam = geometry::rig::Rig::with_out_size(8).camera(0.0);
    let views = vec![TrainView::new(&cam, &img, None).unwrap()];
    tr.step(&views).unwrap();
    let id = tr.model.params.ids().next().unwrap();
    tr.model.params.value_mut(id)[[0, 0]] = f32::NAN;
    let before: Vec<Vec<u32>> =
        tr.model.params.ids().map(|id| tr.model.params.value(id).iter().map(|v| v.to_bits()).collect()).collect();
    let e = tr.step(&views).unwrap_err();
    assert!(matches!(e, FitError::NonFinite { step: 1 }), "{e}");
    let after: Vec<Vec<u32>> =
        tr.model.params.ids().map(|id| tr.model.params.value(id).iter().map(|v| v.to_bits()).collect()).collect();
    assert_eq!(before, after, "a refused step changed a weight");
    assert_eq!(tr.step, 1);
}

/// PSNR of identical images is capped at 100 dB (not +∞, which would poison
/// a mean), and the all-black image against a lit one is finite.
#[test]
fn psnr_of_identical_images_is_capped_and_black_is_finite() {
    let mut a = Image::new(4, 4);
    a.data[5] = [1.0, 0.5, 0.25, 1.0];
    assert_eq!(geometry::metrics::psnr(&a, &a), 100.0);
    let p = geometry::metrics::psnr(&Image::new(4, 4), &a);
    assert!(p.is_finite() && p > 0.0 && p < 30.0, "{p}");
}

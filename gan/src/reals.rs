//! The discriminator's real views: every view of every train car of a
//! dataset (never a held-out car), each with its car's canonical view as
//! the condition, the car's index and the view's ring angle.

use geometry::error::FileError;
use geometry::image::Image;
use scene::dataset::cars::{canonical_view, Split};
use scene::dataset::{nerf_synthetic, DatasetError};
use std::path::Path;

/// A real view for the discriminator and the canonical view of its car.
#[derive(Clone, Debug)]
pub struct RealView {
    pub image: Image,
    pub canonical: Image,
    /// Which train car (index into the split's train list): matching-aware
    /// pairing draws mismatched conditions from other cars.
    pub car: usize,
    /// The view's ring angle in degrees (a pose-aware D's input).
    pub theta_deg: f32,
}

/// Every view of every train car of `dir/split.json`, with its car's canonical view.
pub fn real_views(dir: &Path) -> Result<Vec<RealView>, DatasetError> {
    let split = Split::load(dir)?;
    let mut out = Vec::new();
    for (k, car) in split.train.iter().enumerate() {
        let canonical = canonical_view(dir, car)?;
        for v in nerf_synthetic::read(&dir.join(car), true)? {
            let theta_deg = geometry::rig::ring_angle(&v.camera());
            let image = v.image.ok_or_else(|| missing(dir, car))?;
            out.push(RealView { image, canonical: canonical.clone(), car: k, theta_deg });
        }
    }
    if out.is_empty() {
        return Err(DatasetError::from(FileError::format(dir.join("split.json"), "no train cars")));
    }
    Ok(out)
}

fn missing(dir: &Path, car: &str) -> DatasetError {
    DatasetError::from(FileError::format(dir.join(car), "a view has no image"))
}

//! The training fleet as the baselines see it: every car a prior trained
//! on, rendered like the evaluation cars at any view, and the two
//! baselines built from those renders alone (no prior): the nearest
//! training car to an input, and the mean car.

use geometry::camera::Camera;
use geometry::image::Image;
use geometry::metrics::silhouette_iou;
use geometry::rig::{framing_camera, Rig};
use rayon::prelude::*;
use scene::config::SceneConfig;
use scene::dataset::cars::{dataset_scene, render_view_at};
use scene::render::{render, PreparedMesh};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// One view the evaluation looks from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ViewSpec {
    /// A dataset view: the rig's camera at azimuth and elevation (degrees),
    /// rendered at 256 px, cropped and area-resized (eq. 4).
    Rig { azimuth: f32, elevation: f32 },
    /// A width view: `rig::framing_camera` at `size` px, rendered directly.
    Framing { azimuth: f32, size: u32 },
}

impl ViewSpec {
    /// The camera of the image this view gives.
    pub fn camera(self, rig: &Rig) -> Camera {
        match self {
            ViewSpec::Rig { azimuth, elevation } => rig.camera_at(azimuth, elevation),
            ViewSpec::Framing { azimuth, size } => framing_camera(azimuth, size),
        }
    }

    fn key(self) -> SpecKey {
        let q = |v: f32| (v as f64 * 1000.0).round() as i64;
        match self {
            ViewSpec::Rig { azimuth, elevation } => (0, q(azimuth), q(elevation)),
            ViewSpec::Framing { azimuth, size } => (1, q(azimuth), size as i64),
        }
    }
}

/// A [`ViewSpec`] as a map key: its kind and its numbers in thousandths.
type SpecKey = (u8, i64, i64);

/// `scene` seen from `spec` under the dataset's look.
pub fn view_of(scene: &PreparedMesh, rig: &Rig, look: &SceneConfig, spec: ViewSpec) -> Image {
    match spec {
        ViewSpec::Rig { azimuth, elevation } => {
            render_view_at(rig, scene, azimuth, elevation, look, String::new()).0.image.expect("rendered")
        }
        ViewSpec::Framing { .. } => render(scene, &spec.camera(rig), look).image,
    }
}

/// The cars a prior trained on, with their renders as they are asked for.
pub struct Fleet {
    pub names: Vec<String>,
    seed: u64,
    scenes: Vec<PreparedMesh>,
    rig: Rig,
    look: SceneConfig,
    cache: Mutex<HashMap<SpecKey, Arc<Vec<Image>>>>,
}

impl Fleet {
    /// The procedural cars named `names` (`car0123-kind`) of the fleet of `seed`.
    pub fn procedural(seed: u64, names: &[String], rig: &Rig) -> Result<Fleet, String> {
        let scenes = names
            .iter()
            .map(|n| {
                let index: usize = n
                    .strip_prefix("car")
                    .and_then(|r| r.split('-').next())
                    .and_then(|d| d.parse().ok())
                    .ok_or_else(|| format!("train car {n:?} is not a procedural car (carNNNN-kind)"))?;
                let (_, mesh) = scene::procedural::car(seed, index);
                if &mesh.name != n {
                    return Err(format!("train car {n:?}: the fleet of seed {seed} has {} there", mesh.name));
                }
                PreparedMesh::new(mesh).map_err(|e| e.to_string())
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Fleet {
            names: names.to_vec(),
            seed,
            scenes,
            rig: rig.clone(),
            look: dataset_scene(),
            cache: Mutex::new(HashMap::new()),
        })
    }

    /// Whether this is the fleet of cars `names` of seed `seed`, seen through `rig`.
    pub fn is_of(&self, seed: u64, names: &[String], rig: &Rig) -> bool {
        self.seed == seed && self.names == names && &self.rig == rig
    }

    /// Every car's image at `spec`, rendered once (cars in parallel).
    pub fn views(&self, spec: ViewSpec) -> Arc<Vec<Image>> {
        if let Some(v) = self.cache.lock().expect("not poisoned").get(&spec.key()) {
            return v.clone();
        }
        let views: Vec<Image> = self.scenes.par_iter().map(|s| view_of(s, &self.rig, &self.look, spec)).collect();
        let views = Arc::new(views);
        self.cache.lock().expect("not poisoned").insert(spec.key(), views.clone());
        views
    }

    /// The car whose view at `spec` is nearest to `input` (the least masked
    /// L2, [`masked_l2`]): the `nearest-train-car` baseline's pick.
    pub fn nearest(&self, input: &Image, spec: ViewSpec) -> usize {
        let views = self.views(spec);
        (0..views.len())
            .min_by(|&a, &b| masked_l2(&views[a], input).total_cmp(&masked_l2(&views[b], input)))
            .unwrap_or(0)
    }

    /// The per-pixel mean of every car's view at `spec`: colour over black
    /// and opacity averaged, so the silhouette (opacity ≥ ½) is where most
    /// cars are. The `mean-car` baseline.
    pub fn mean(&self, spec: ViewSpec) -> Image {
        let views = self.views(spec);
        let mut out = Image::new(views[0].width, views[0].height);
        let n = views.len() as f32;
        for v in views.iter() {
            for (o, p) in out.data.iter_mut().zip(&v.data) {
                for c in 0..4 {
                    o[c] += p[c] / n;
                }
            }
        }
        out
    }

    /// The highest mean silhouette IoU over `specs` of `views` (a car's
    /// views at `specs`) against any fleet car's: how close the car is to
    /// the training set (1: a copy of a training car).
    pub fn nearest_iou(&self, views: &[Image], specs: &[ViewSpec]) -> (usize, f64) {
        let fleet: Vec<_> = specs.iter().map(|&s| self.views(s)).collect();
        (0..self.names.len())
            .map(|k| {
                let iou = views.iter().zip(&fleet).map(|(v, f)| silhouette_iou(v, &f[k])).sum::<f64>();
                (k, iou / views.len().max(1) as f64)
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::NAN))
    }
}

/// The mean squared RGBA difference over the pixels either image covers
/// (opacity > 0.01), colours over black: how far apart two views of cars
/// are, without the empty background diluting it.
pub fn masked_l2(a: &Image, b: &Image) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (p, q) in a.data.iter().zip(&b.data) {
        if p[3] > 0.01 || q[3] > 0.01 {
            sum += (0..4).map(|c| ((p[c] - q[c]) as f64).powi(2)).sum::<f64>();
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

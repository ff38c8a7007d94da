//! The prior's data: every view of a set of cars (canonical first, then the
//! random ones), kept once as training views, and each step's batch — a few
//! cars, each with one input view and rays drawn by index from all its
//! views (`views::shuffled_batch`), so no step copies a whole view.

use super::model::InputView;
use super::sketch::{grey, mean_frame, training_inputs, InputStyle};
use super::{PriorError, PriorTrainConfig};
use crate::prior::drawing::{Drawing, Frame};
use crate::views::{shuffled_batch, RayBatch, TrainView};
use geometry::error::FileError;
use geometry::rig::Rig;
use rand::seq::SliceRandom;
use rand::Rng;
use scene::dataset::cars::Split;
use scene::dataset::{nerf_synthetic, DatasetError};
use std::path::Path;

/// One car's views.
pub struct CarViews {
    pub name: String,
    /// The input candidates: the canonical view first, then the random ones.
    pub inputs: Vec<InputView>,
    /// The same views as training views (rays and targets).
    pub views: Vec<TrainView>,
}

/// The cars a prior trains on (or is evaluated on).
pub struct PriorData {
    pub cars: Vec<CarViews>,
    pub rig: Rig,
    /// The dataset's seed (procedural cars are deterministic per (seed, index)).
    pub dataset_seed: u64,
    /// The random views used per car, when limited (the canonical view comes on top).
    pub views_per_car: Option<usize>,
    /// What the inputs are (renders, or the cars' sketches).
    pub input: InputStyle,
    /// With sketches: where the training cars' silhouettes sit in the frame
    /// (`sketch::mean_frame`), for placing a user's drawing.
    pub drawing_frame: Option<Frame>,
}

/// Which part of a dataset's train split to use: the first `cars` cars and
/// each car's first `views` random views (default: all), for measuring what
/// more data buys at equal compute.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Subset {
    pub cars: Option<usize>,
    pub views: Option<usize>,
}

/// One step's batch: per car, the input view and the rays to render.
pub struct PriorBatch {
    /// The cars drawn (indices into `PriorData::cars`).
    pub cars: Vec<usize>,
    pub inputs: Vec<InputView>,
    pub rays: Vec<RayBatch>,
}

/// The views of `car` in the dataset `dir`: canonical first, then its first
/// `limit` random views (all by default).
fn car_views(dir: &Path, car: &str, limit: Option<usize>) -> Result<CarViews, PriorError> {
    let mut views = nerf_synthetic::read(&dir.join(car).join("canonical"), true)?;
    let random = nerf_synthetic::read(&dir.join(car), true)?;
    views.extend(random.into_iter().take(limit.unwrap_or(usize::MAX)));
    let (mut inputs, mut train) = (Vec::new(), Vec::new());
    for v in views {
        let camera = v.camera();
        let Some(image) = v.image else { continue };
        let tv = TrainView::new(&camera, &image, None).map_err(|e| {
            DatasetError::from(FileError::format(
                dir.join(car).join("transforms.json"),
                format!("view {}: {e}", v.name),
            ))
        })?;
        train.push(tv);
        inputs.push(InputView { camera, image });
    }
    // A car's views all lie on the ring, so their near/far agree but for the
    // rounding of each camera's distance; the shipped priors were trained
    // with the canonical view's for every ray, kept so their losses replay.
    if let Some((near, far)) = train.first().map(|v| (v.rays.near[0], v.rays.far[0])) {
        for v in &mut train {
            v.rays.near.fill(near);
            v.rays.far.fill(far);
        }
    }
    Ok(CarViews { name: car.into(), inputs, views: train })
}

/// [`car_views`] with the car's canonical sketch as its inputs (with fills,
/// then neutral: `sketch::training_inputs`), and its drawing.
fn car_sketch_views(dir: &Path, car: &str, limit: Option<usize>) -> Result<(CarViews, Drawing), PriorError> {
    let mut views = car_views(dir, car, limit)?;
    let path = dir.join(car).join("canonical-sketch");
    let page = scene::dataset::cars::canonical_sketch(dir, car).map_err(|e| PriorError::File {
        path: path.clone(),
        msg: format!("{e} (a sketch prior needs `svrf dataset --sketch`)"),
    })?;
    let drawing = Drawing::of(&page, &path.join("canonical.png")).map_err(|e| PriorError::Config(e.to_string()))?;
    let size = views.inputs[0].image.width;
    views.inputs = training_inputs(&drawing, views.inputs[0].camera, size).to_vec();
    Ok((views, drawing))
}

impl PriorData {
    /// The train cars of the dataset in `dir`, or the `subset` of them.
    pub fn train_cars(dir: &Path, subset: Subset) -> Result<PriorData, PriorError> {
        PriorData::train_cars_as(dir, subset, InputStyle::Photo)
    }

    /// [`PriorData::train_cars`] with inputs of the given style.
    pub fn train_cars_as(dir: &Path, subset: Subset, input: InputStyle) -> Result<PriorData, PriorError> {
        let split = Split::load(dir)?;
        if split.train.is_empty() {
            return Err(PriorError::Config(format!(
                "{}: the dataset has no train cars (all {} are held out)",
                dir.join("split.json").display(),
                split.held_out.len()
            )));
        }
        if subset.views == Some(0) || subset.cars == Some(0) {
            return Err(PriorError::Config("a subset of 0 cars or 0 views leaves nothing to train on".into()));
        }
        let names: Vec<&String> = split.train.iter().take(subset.cars.unwrap_or(usize::MAX)).collect();
        let (cars, drawing_frame) = match input {
            InputStyle::Photo => {
                (names.iter().map(|c| car_views(dir, c, subset.views)).collect::<Result<_, _>>()?, None)
            }
            InputStyle::Sketch => {
                let both: Vec<(CarViews, Drawing)> =
                    names.iter().map(|c| car_sketch_views(dir, c, subset.views)).collect::<Result<_, _>>()?;
                let (cars, drawings): (Vec<_>, Vec<_>) = both.into_iter().unzip();
                (cars, mean_frame(&drawings))
            }
        };
        Ok(PriorData {
            cars,
            rig: split.rig,
            dataset_seed: split.seed,
            views_per_car: subset.views,
            input,
            drawing_frame,
        })
    }

    /// The names of the cars.
    pub fn names(&self) -> Vec<String> {
        self.cars.iter().map(|c| c.name.clone()).collect()
    }

    /// Draws a batch: `cars_per_step` distinct cars (all of them if fewer);
    /// each car's input is its canonical view with probability
    /// `canonical_input`, else one of its other views; `rays_per_car` rays
    /// from all its views. With sketches, the "other view" is the neutral
    /// sketch, and the car's targets are then grey.
    pub fn batch(&self, cfg: &PriorTrainConfig, rng: &mut impl Rng) -> PriorBatch {
        let indices: Vec<usize> = (0..self.cars.len()).collect();
        let chosen: Vec<usize> = indices.choose_multiple(rng, cfg.cars_per_step).copied().collect();
        let (mut inputs, mut rays) = (Vec::new(), Vec::new());
        for &i in &chosen {
            let car = &self.cars[i];
            let k = if car.inputs.len() == 1 || rng.gen_bool(cfg.canonical_input.clamp(0.0, 1.0)) {
                0
            } else {
                rng.gen_range(1..car.inputs.len())
            };
            inputs.push(car.inputs[k].clone());
            let mut batch = shuffled_batch(&car.views, cfg.rays_per_car, rng);
            if self.input == InputStyle::Sketch && k == 1 {
                batch.target = grey(&batch.target);
            }
            rays.push(batch);
        }
        PriorBatch { cars: chosen, inputs, rays }
    }

    /// The same cars with only their canonical views (input and rays): the
    /// CS236 variant's pixel loss.
    pub fn canonical_only(&self) -> PriorData {
        let cars = self
            .cars
            .iter()
            .map(|c| CarViews { name: c.name.clone(), inputs: c.inputs[..1].to_vec(), views: c.views[..1].to_vec() })
            .collect();
        PriorData {
            cars,
            rig: self.rig.clone(),
            dataset_seed: self.dataset_seed,
            views_per_car: self.views_per_car,
            input: self.input,
            drawing_frame: self.drawing_frame,
        }
    }
}

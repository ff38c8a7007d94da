//! The precisions a field trains and renders in, f32 and f64, with the
//! training step and the renders compiled once, here.
//!
//! Why: an optimised build does not share a generic function's instances
//! between crates. Every crate that called the generic `Trainer::<f32>::step`
//! or `Model::<f32>::render` (gan, the CLI, each test binary and example)
//! compiled the whole stack below them again: the field, the composite, the
//! loss and every autodiff op they use, ~300,000 lines of LLVM IR in the
//! occupancy example alone. Through this trait those calls resolve to the
//! concrete functions of the `f32` and `f64` impls below, which are compiled
//! in this crate only, and callers link them. The arithmetic is the same
//! generic code; only where it is compiled changes.

use crate::model::{Model, Rendered};
use crate::train::{FitError, StepStats, Trainer};
use crate::views::TrainView;
use autodiff::Float;
use geometry::camera::Camera;
use ndarray::Array2;

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// f32 or f64: the precisions whose training step and renders this crate
/// compiles (see the module doc).
pub trait Precision: Float + sealed::Sealed {
    /// [`Trainer::step`].
    fn train_step(trainer: &mut Trainer<Self>, views: &[TrainView]) -> Result<StepStats, FitError>;
    /// [`Model::render`].
    fn render(model: &Model<Self>, camera: &Camera) -> Rendered;
    /// [`Model::query`].
    fn query(model: &Model<Self>, points: &Array2<f32>, dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>);
}

impl Precision for f32 {
    fn train_step(trainer: &mut Trainer<f32>, views: &[TrainView]) -> Result<StepStats, FitError> {
        trainer.step_body(views)
    }
    fn render(model: &Model<f32>, camera: &Camera) -> Rendered {
        model.render_body(camera)
    }
    fn query(model: &Model<f32>, points: &Array2<f32>, dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>) {
        model.query_body(points, dirs)
    }
}

impl Precision for f64 {
    fn train_step(trainer: &mut Trainer<f64>, views: &[TrainView]) -> Result<StepStats, FitError> {
        trainer.step_body(views)
    }
    fn render(model: &Model<f64>, camera: &Camera) -> Rendered {
        model.render_body(camera)
    }
    fn query(model: &Model<f64>, points: &Array2<f32>, dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>) {
        model.query_body(points, dirs)
    }
}

impl<F: Precision> Model<F> {
    /// Renders a whole image without recording gradients, in chunks of rays.
    pub fn render(&self, camera: &Camera) -> Rendered {
        F::render(self, camera)
    }

    /// Density σ and colour of the field the renders end with (the fine
    /// network when there is one) at world points `(P, 3)` seen along unit
    /// directions `(P, 3)`, without noise or gradients, in chunks.
    pub fn query(&self, points: &Array2<f32>, dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>) {
        F::query(self, points, dirs)
    }
}

impl<F: Precision> Trainer<F> {
    /// One Adam step on `rays_per_step` rays drawn from `views`.
    pub fn step(&mut self, views: &[TrainView]) -> Result<StepStats, FitError> {
        F::train_step(self, views)
    }
}

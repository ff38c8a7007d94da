//! What export, evaluation and the reports need of a field: its renders of
//! any camera, and its density and colour at any point. A fitted field
//! ([`Model`]) and a conditioned prior (`prior::fitted::PriorFit`) are both one.

use crate::bound::SceneBound;
use crate::model::{Model, Rendered};
use geometry::camera::Camera;
use ndarray::Array2;

/// Anything that renders a camera's image: a fitted field or a conditioned prior.
pub trait Render {
    fn render(&self, camera: &Camera) -> Rendered;
    /// Density σ and colour at world points `(P, 3)`, seen along unit
    /// directions `(P, 3)` (ignored by fields without a view branch): the
    /// field the renders integrate (the fine network, when there is one).
    fn query(&self, points: &Array2<f32>, dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>);
    /// The sphere the scene lies in (ours, [`SceneBound::OBJECT`], unless the
    /// field was fitted to another scene).
    fn bound(&self) -> SceneBound {
        SceneBound::OBJECT
    }
}

impl Render for Model<f32> {
    fn render(&self, camera: &Camera) -> Rendered {
        Model::render(self, camera)
    }
    fn query(&self, points: &Array2<f32>, dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>) {
        Model::query(self, points, dirs)
    }
    fn bound(&self) -> SceneBound {
        self.cfg.bound
    }
}

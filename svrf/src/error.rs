//! What can stop any of svrf's jobs (a fit, an experiment, a report),
//! naming the file or the run.

use std::path::PathBuf;

/// What can stop an experiment, naming the file or the run.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("{0}")]
    Config(String),
    /// What was being done, in front of what went wrong.
    #[error("{what}")]
    Context {
        what: String,
        #[source]
        source: Box<ExperimentError>,
    },
    #[error("{path}: {msg}")]
    File { path: PathBuf, msg: String },
    #[error("plot: {0}")]
    Plot(String),
    #[error("formatting a report: {0}")]
    Fmt(#[from] std::fmt::Error),
    #[error(transparent)]
    Train(#[from] gan::error::TrainError),
    #[error(transparent)]
    Fit(#[from] nerf::train::FitError),
    #[error(transparent)]
    Run(#[from] nerf::run::RunError),
    #[error(transparent)]
    Dataset(#[from] scene::dataset::DatasetError),
    #[error(transparent)]
    Image(#[from] geometry::image::ImageError),
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    #[error(transparent)]
    View(#[from] nerf::views::ViewError),
    #[error(transparent)]
    Autodiff(#[from] autodiff::Error),
    #[error(transparent)]
    Prior(#[from] nerf::prior::PriorError),
    #[error(transparent)]
    Drawing(#[from] nerf::prior::drawing::DrawingError),
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
}

impl ExperimentError {
    /// This error with `what` in front, as its cause.
    pub fn context(self, what: impl Into<String>) -> Self {
        ExperimentError::Context { what: what.into(), source: Box::new(self) }
    }
}

/// An experiment's result.
pub type Result<T> = std::result::Result<T, ExperimentError>;

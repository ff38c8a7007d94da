//! What can stop adversarial training.

use nerf::train::FitError;
use nerf::views::ViewError;
use std::path::PathBuf;

/// What can stop adversarial training, naming the step or the file.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("invalid adversarial settings: {0}")]
    Config(String),
    #[error(
        "non-finite {who} loss or gradient at step {step}: the run stopped before applying it; the last checkpoint is kept"
    )]
    NonFinite { step: u64, who: &'static str },
    #[error("{path}: {msg}")]
    Checkpoint { path: PathBuf, msg: String },
    #[error(transparent)]
    Fit(#[from] FitError),
    #[error(transparent)]
    View(#[from] ViewError),
    #[error(transparent)]
    Autodiff(#[from] autodiff::Error),
}

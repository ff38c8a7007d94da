//! The pixel-loss trainer: a model, its Adam with JaxNeRF's log-linear
//! decay, the step counter and the seeded random stream; one step draws a
//! batch of rays by index, takes the pixel loss, stops on a non-finite loss
//! or gradient, and updates. Checkpoints: `checkpoint`.

use crate::config::{FitConfig, Preset, TrainConfig};
use crate::loss::pixel_loss;
use crate::model::{to_f32, Model};
use crate::views::{sample_batch, TrainView, ViewError};
use autodiff::optim::Adam;
use autodiff::{Float, Tape};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// A fitting problem, naming the file where there is one.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("{path}: {msg}")]
    Checkpoint { path: PathBuf, msg: String },
    #[error("{0}")]
    Config(String),
    #[error("non-finite loss or gradient at step {step}: the run stopped; the last checkpoint is kept")]
    NonFinite { step: u64 },
    #[error(transparent)]
    View(#[from] ViewError),
    #[error(transparent)]
    Image(#[from] geometry::image::ImageError),
    #[error(transparent)]
    Autodiff(#[from] autodiff::Error),
}

/// Loss and PSNR of one step.
#[derive(Clone, Copy, Debug)]
pub struct StepStats {
    pub loss: f32,
    pub psnr: f32,
    pub lr: f64,
}

/// The training stream's seed, derived from the fit's seed (the weights use the seed itself).
pub(crate) fn stream_seed(seed: u64) -> u64 {
    seed ^ 0x7261_7973
}

/// A model with its optimizer, step counter and random stream.
pub struct Trainer<F: Float = f32> {
    pub model: Model<F>,
    pub cfg: TrainConfig,
    pub preset: Preset,
    pub seed: u64,
    pub(crate) adam: Adam<F>,
    pub step: u64,
    pub(crate) rng: ChaCha8Rng,
    tape: Tape<F>,
}

impl Trainer<f32> {
    /// A fresh f32 trainer.
    pub fn new(cfg: FitConfig) -> Trainer {
        Trainer::with_precision(cfg)
    }
}

impl<F: Float> Trainer<F> {
    /// A fresh trainer in precision `F`.
    pub fn with_precision(cfg: FitConfig) -> Trainer<F> {
        Trainer {
            model: Model::with_precision(cfg.model, cfg.seed),
            cfg: cfg.train,
            preset: cfg.preset,
            seed: cfg.seed,
            adam: Adam::new(0.0),
            step: 0,
            rng: ChaCha8Rng::seed_from_u64(stream_seed(cfg.seed)),
            tape: Tape::new(),
        }
    }

    /// The whole configuration, as a checkpoint stores it.
    pub fn fit_config(&self) -> FitConfig {
        FitConfig { preset: self.preset, model: self.model.cfg.clone(), train: self.cfg.clone(), seed: self.seed }
    }

    /// Times each op of every later step (`autodiff::profile`; off by default).
    pub fn set_op_profiling(&mut self, on: bool) {
        self.tape.set_profiling(on);
    }

    /// The per-op times of the steps since profiling was switched on.
    pub fn op_profile(&self) -> Option<&autodiff::profile::OpProfile> {
        self.tape.profile()
    }

    /// [`Trainer::step`]'s body, compiled once a precision (`crate::precision`).
    pub(crate) fn step_body(&mut self, views: &[TrainView]) -> Result<StepStats, FitError> {
        if views.is_empty() {
            return Err(FitError::Config("no training views".into()));
        }
        self.model.update_occupancy(self.step, &mut self.rng);
        let batch = sample_batch(views, self.cfg.rays_per_step, &mut self.rng);
        let lr = self.cfg.schedule().at(self.step);
        self.tape.clear();
        let (loss, last) = pixel_loss(&self.model, &self.cfg, &mut self.tape, &batch, &mut self.rng);
        let loss_value = to_f32(self.tape.value(loss)[[]]);
        let last_value = to_f32(self.tape.value(last)[[]]);
        let grads = self.tape.backward(loss);
        if !loss_value.is_finite() || !grads.all_finite() {
            return Err(FitError::NonFinite { step: self.step });
        }
        self.adam.lr = lr;
        self.adam.step(&mut self.model.params, &grads);
        self.step += 1;
        Ok(StepStats { loss: loss_value, psnr: -10.0 * last_value.max(1e-10).log10(), lr })
    }
}

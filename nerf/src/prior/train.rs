//! Training a prior with the multi-view pixel loss: each step encodes a few
//! cars' input views, renders rays of all their views and takes the L2 to
//! the truth (over a random background per ray, so opacity is learned).
//! The trainer steps through the one run loop (`run::Steps`), so it shows
//! progress, writes its loss CSV and checkpoints, and resumes bit for bit.
//!
//! Files: the run folder keeps `checkpoint.safetensors` (weights, Adam's
//! moments, the random stream's position); the shipped prior is a
//! weights-only safetensors file with the same metadata ([`PriorFile`]).

use super::data::{PriorBatch, PriorData};
use super::model::{Condition, PriorModel};
use super::{PriorConfig, PriorError, PriorTrainConfig};
use crate::run::{BoxError, Steps};
use autodiff::io::TensorFile;
use autodiff::optim::Adam;
use autodiff::{Tape, Var};
use ndarray::{concatenate, Array2, Axis};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

const FORMAT: &str = "svrf-prior-1";
/// The checkpoint inside a prior's run folder.
pub const CHECKPOINT: &str = "checkpoint.safetensors";

/// What a prior file says about itself (its safetensors metadata).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PriorMeta {
    pub config: PriorConfig,
    pub train: PriorTrainConfig,
    /// Input size (square).
    pub image_size: usize,
    /// The dataset's seed and the exact cars trained on.
    pub dataset_seed: u64,
    pub cars: Vec<String>,
    /// The random views used per car when limited (`svrf prior train --views`).
    #[serde(default)]
    pub views_per_car: Option<usize>,
    pub step: u64,
    /// A sketch prior's mean silhouette placement (`prior::sketch::mean_frame`),
    /// where a user's drawing is put.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drawing_frame: Option<crate::prior::drawing::Frame>,
}

/// A term added to the pixel loss each step, on the step's tape (the CS236
/// variant's adversarial loss, `gan::prior::across_cars`). It sees the model, the
/// batch's encoded conditions and the batch, and returns its weighted term;
/// gradients reach the model's parameters through it.
pub trait ExtraLoss {
    fn term(
        &mut self,
        tape: &mut Tape<f32>,
        model: &PriorModel,
        conds: &[Condition],
        batch: &PriorBatch,
        step: u64,
    ) -> Result<Var, PriorError>;
}

/// Loss and PSNR of one step.
#[derive(Clone, Copy, Debug)]
pub struct PriorStats {
    pub loss: f32,
    pub psnr: f32,
    pub lr: f64,
}

/// A prior with its optimiser, step counter and random stream.
pub struct PriorTrainer {
    pub model: PriorModel,
    pub meta: PriorMeta,
    adam: Adam<f32>,
    rng: ChaCha8Rng,
    tape: Tape<f32>,
}

impl PriorTrainer {
    /// A fresh trainer for `data`'s cars.
    pub fn new(config: PriorConfig, train: PriorTrainConfig, data: &PriorData) -> Result<PriorTrainer, PriorError> {
        let first = data.cars.first().ok_or_else(|| PriorError::Config("no cars to train on".into()))?;
        let image_size = first.inputs[0].image.width as usize;
        let meta = PriorMeta {
            config: config.clone(),
            train: train.clone(),
            image_size,
            dataset_seed: data.dataset_seed,
            cars: data.names(),
            views_per_car: data.views_per_car,
            step: 0,
            drawing_frame: data.drawing_frame,
        };
        if config.input != data.input {
            return Err(PriorError::Config(format!(
                "the prior takes {} inputs but the data has {}",
                config.input.name(),
                data.input.name()
            )));
        }
        Ok(PriorTrainer {
            model: PriorModel::new(config, image_size, train.seed),
            rng: ChaCha8Rng::seed_from_u64(train.seed ^ 0x7072_696f),
            adam: Adam::new(0.0),
            tape: Tape::new(),
            meta,
        })
    }

    /// One Adam step on a batch of `data`.
    pub fn step(&mut self, data: &PriorData) -> Result<PriorStats, PriorError> {
        self.step_with(data, None)
    }

    /// [`PriorTrainer::step`] with `extra`'s term added to the pixel loss.
    pub fn step_with(&mut self, data: &PriorData, extra: Option<&mut dyn ExtraLoss>) -> Result<PriorStats, PriorError> {
        let cfg = &self.meta.train;
        let batch = data.batch(cfg, &mut self.rng);
        let lr = cfg.schedule().at(self.meta.step);
        self.tape.clear();
        let conds = self.model.encode(&mut self.tape, &batch.inputs);
        let (mut colours, mut targets) = (Vec::new(), Vec::new());
        for (cond, rb) in conds.iter().zip(&batch.rays) {
            let n = rb.rays.len();
            let (bg, target) = if cfg.random_background {
                let bg = Array2::from_shape_simple_fn((n, 3), || self.rng.gen_range(0.0f32..1.0));
                let target = &rb.target + &(&bg * &rb.alpha.mapv(|a| 1.0 - a));
                (bg, target)
            } else {
                (Array2::zeros((1, 3)), rb.target.clone())
            };
            let c = self.model.render_rays(&mut self.tape, cond, &rb.rays, &bg, true, &mut self.rng);
            colours.push(c.color);
            targets.push(target);
        }
        let pred = self.tape.concat(&colours, 0);
        let views: Vec<_> = targets.iter().map(|t| t.view()).collect();
        let target = self.tape.constant(concatenate(Axis(0), &views).expect("(R, 3) targets").into_dyn());
        let pixel = self.tape.mse(pred, target);
        let value = self.tape.value(pixel)[[]];
        let loss = match extra {
            Some(e) => {
                let term = e.term(&mut self.tape, &self.model, &conds, &batch, self.meta.step)?;
                self.tape.add(pixel, term)
            }
            None => pixel,
        };
        let grads = self.tape.backward(loss);
        if !value.is_finite() || !grads.all_finite() {
            return Err(PriorError::NonFinite { step: self.meta.step });
        }
        self.adam.lr = lr;
        self.adam.step(&mut self.model.params, &grads);
        self.meta.step += 1;
        Ok(PriorStats { loss: value, psnr: -10.0 * value.max(1e-10).log10(), lr })
    }

    /// [`PriorTrainer::save_checkpoint`] with more tensors and metadata (a
    /// discriminator's), in the same file so that both land together.
    pub fn save_checkpoint_with(&self, dir: &Path, extra: TensorFile<f32>) -> Result<PathBuf, PriorError> {
        let path = dir.join(CHECKPOINT);
        let mut file = self.file(true);
        file.tensors.extend(extra.tensors);
        file.metadata.extend(extra.metadata);
        file.save(&path)?;
        Ok(path)
    }

    fn file(&self, with_state: bool) -> TensorFile<f32> {
        let mut tensors = self.model.params.to_tensors("param/");
        let mut metadata = HashMap::new();
        if with_state {
            tensors.extend(self.adam.to_tensors(&self.model.params, "adam/"));
            metadata.insert("adam_t".into(), self.adam.t.to_string());
            metadata.insert("rng_word_pos".into(), self.rng.get_word_pos().to_string());
        }
        metadata.insert("format".into(), FORMAT.into());
        metadata.insert("prior".into(), serde_json::to_string(&self.meta).expect("serialisable"));
        TensorFile { tensors, metadata }
    }

    /// Writes the run's checkpoint `dir/checkpoint.safetensors` (with Adam and the stream).
    pub fn save_checkpoint(&self, dir: &Path) -> Result<PathBuf, PriorError> {
        let path = dir.join(CHECKPOINT);
        self.file(true).save(&path)?;
        Ok(path)
    }

    /// Writes the weights-only prior file (what ships).
    pub fn save_prior(&self, path: &Path) -> Result<(), PriorError> {
        Ok(self.file(false).save(path)?)
    }

    /// Resumes from `dir/checkpoint.safetensors`.
    pub fn resume(dir: &Path) -> Result<PriorTrainer, PriorError> {
        Ok(Self::resume_with(dir)?.0)
    }

    /// [`PriorTrainer::resume`], also returning the checkpoint file (for the
    /// tensors [`PriorTrainer::save_checkpoint_with`] added).
    pub fn resume_with(dir: &Path) -> Result<(PriorTrainer, TensorFile<f32>), PriorError> {
        let path = dir.join(CHECKPOINT);
        let (file, meta) = open(&path)?;
        let num = |k: &str| -> Result<u128, PriorError> {
            file.metadata.get(k).and_then(|v| v.parse().ok()).ok_or_else(|| PriorError::File {
                path: path.clone(),
                msg: format!("metadata {k} missing: not a resumable prior checkpoint"),
            })
        };
        let (adam_t, word_pos) = (num("adam_t")? as u64, num("rng_word_pos")?);
        let mut model = PriorModel::new(meta.config.clone(), meta.image_size, meta.train.seed);
        model.params.load_tensors(&file, "param/", &path)?;
        let mut adam = Adam::new(0.0);
        adam.load_tensors(&model.params, &file, "adam/", adam_t, &path)?;
        let mut rng = ChaCha8Rng::seed_from_u64(meta.train.seed ^ 0x7072_696f);
        rng.set_word_pos(word_pos);
        Ok((PriorTrainer { model, meta, adam, rng, tape: Tape::new() }, file))
    }
}

/// Opens a prior file (or checkpoint) and reads its metadata, with errors
/// that name the file: missing, not safetensors, or not a prior.
fn open(path: &Path) -> Result<(TensorFile<f32>, PriorMeta), PriorError> {
    if !path.is_file() {
        return Err(PriorError::File { path: path.into(), msg: "no such prior file".into() });
    }
    let file = TensorFile::<f32>::load(path)
        .map_err(|e| PriorError::File { path: path.into(), msg: format!("not a readable prior: {e}") })?;
    if file.metadata.get("format").map(String::as_str) != Some(FORMAT) {
        return Err(PriorError::File { path: path.into(), msg: format!("not an svrf prior (format is not {FORMAT})") });
    }
    let meta = file.metadata.get("prior").and_then(|m| serde_json::from_str::<PriorMeta>(m).ok()).ok_or_else(|| {
        PriorError::File { path: path.into(), msg: "its prior metadata is missing or malformed".into() }
    })?;
    Ok((file, meta))
}

/// Loads a shipped prior: its model and what it says about itself. A file
/// built for another configuration fails on the first tensor that differs.
pub fn load_prior(path: &Path) -> Result<(PriorModel, PriorMeta), PriorError> {
    let (file, meta) = open(path)?;
    let mut model = PriorModel::new(meta.config.clone(), meta.image_size, meta.train.seed);
    model.params.load_tensors(&file, "param/", path)?;
    Ok((model, meta))
}

/// The prior trainer as a run of the one run loop.
pub struct PriorRun<'a> {
    pub trainer: &'a mut PriorTrainer,
    pub data: &'a PriorData,
}

impl Steps for PriorRun<'_> {
    type Stats = PriorStats;
    fn done(&self) -> u64 {
        self.trainer.meta.step
    }
    fn step(&mut self) -> Result<PriorStats, BoxError> {
        Ok(self.trainer.step(self.data)?)
    }
    fn save(&self, dir: &Path) -> Result<(), BoxError> {
        self.trainer.save_checkpoint(dir)?;
        Ok(())
    }
    fn csv_header(&self) -> &'static str {
        "step,pixel_loss,lr"
    }
    fn csv_cells(&self, s: &PriorStats) -> String {
        format!("{},{}", s.loss, s.lr)
    }
    fn message(&self, s: &PriorStats) -> String {
        format!("loss {:.5} PSNR {:.2} dB", s.loss, s.psnr)
    }
}

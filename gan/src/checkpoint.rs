//! Errors and checkpoints of the adversarial trainer.
//!
//! A checkpoint is one `checkpoint.safetensors`, written atomically, that is
//! also an ordinary generator checkpoint (`svrf render` and `svrf eval` read
//! it): the generator and discriminator weights and buffers (`param/`), the
//! generator's Adam (`adam/`), the discriminator's Adam (`adam_d/`), the
//! views the next D step will see (`fakes/`), and in the metadata the step,
//! both configurations and the random stream's position. Resuming from it
//! continues the run bit for bit (same seed, same threads).

use crate::train::{AdvConfig, AdversarialTrainer};
use autodiff::io::TensorFile;
use nerf::fit::{checkpoint_contents, FitConfig, FitError};
use std::path::{Path, PathBuf};

/// What can stop adversarial training.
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
    Autodiff(#[from] autodiff::Error),
}

const FORMAT: &str = "svrf-adv-1";

impl AdversarialTrainer {
    /// Writes `dir/checkpoint.safetensors` atomically (see the module docs).
    pub fn save(&self, dir: &Path) -> Result<PathBuf, TrainError> {
        let path = dir.join("checkpoint.safetensors");
        let mut file = checkpoint_contents(&self.model, Some(&self.g_adam), self.step, self.rng.get_word_pos());
        file.tensors.extend(self.d_adam.to_tensors(&self.model.params, "adam_d/"));
        if let Some((fake, cond)) = &self.fakes {
            file.tensors.push(("fakes/views".into(), fake.clone()));
            file.tensors.push(("fakes/conditions".into(), cond.clone()));
        }
        file.metadata.insert("adversarial".into(), FORMAT.into());
        file.metadata.insert("adv_config".into(), serde_json::to_string(&self.cfg).expect("serialisable"));
        file.metadata.insert("adam_d_t".into(), self.d_adam.t.to_string());
        file.save(&path)?;
        Ok(path)
    }

    /// Restores a trainer written by [`AdversarialTrainer::save`].
    pub fn load(dir: &Path) -> Result<AdversarialTrainer, TrainError> {
        let path = dir.join("checkpoint.safetensors");
        if !path.is_file() {
            return Err(TrainError::Checkpoint { path, msg: "no checkpoint here (nothing to resume)".into() });
        }
        let file = TensorFile::<f32>::load(&path)?;
        let fail = |msg: String| TrainError::Checkpoint { path: path.clone(), msg };
        let meta = |k: &str| file.metadata.get(k).cloned().ok_or_else(|| fail(format!("metadata {k} missing")));
        if file.metadata.get("adversarial").map(String::as_str) != Some(FORMAT) {
            return Err(fail(
                "not an adversarial checkpoint (a pixel-loss fit? resume it with `svrf fit --resume`)".into(),
            ));
        }
        let fit: FitConfig = serde_json::from_str(&meta("config")?).map_err(|e| fail(format!("bad config: {e}")))?;
        let adv: AdvConfig =
            serde_json::from_str(&meta("adv_config")?).map_err(|e| fail(format!("bad adversarial config: {e}")))?;
        let num = |k: &str| -> Result<u64, TrainError> {
            meta(k)?.parse::<u64>().map_err(|_| fail(format!("metadata {k} is not a number")))
        };
        let (step, g_t, d_t) = (num("step")?, num("adam_t")?, num("adam_d_t")?);
        let word_pos: u128 = meta("rng_word_pos")?.parse().map_err(|_| fail("bad rng position".into()))?;
        let mut tr = AdversarialTrainer::new(fit, adv)?;
        tr.model.params.load_tensors(&file, "param/", &path)?;
        tr.g_adam.load_tensors(&tr.model.params, &file, "adam/", g_t, &path)?;
        tr.d_adam.load_tensors(&tr.model.params, &file, "adam_d/", d_t, &path)?;
        tr.fakes = match (file.get("fakes/views"), file.get("fakes/conditions")) {
            (Some(v), Some(c)) => Some((v.clone(), c.clone())),
            (None, None) => None,
            _ => return Err(fail("fakes/views and fakes/conditions must come together".into())),
        };
        tr.step = step;
        tr.rng.set_word_pos(word_pos);
        Ok(tr)
    }
}

//! Checkpoints of the adversarial trainer.
//!
//! A checkpoint is one `checkpoint.safetensors`, written atomically, that is
//! also an ordinary generator checkpoint (`svrf render` and `svrf eval` read
//! it): the generator and discriminator weights and buffers (`param/`), the
//! generator's Adam (`adam/`), the discriminator's Adam (`adam_d/`), the
//! views the next D step will see (`fakes/`), and in the metadata the step,
//! both configurations and the random stream's position. Resuming from it
//! continues the run bit for bit (same seed, same threads).

use crate::config::AdvConfig;
use crate::error::TrainError;
use crate::train::AdversarialTrainer;
use nerf::checkpoint::{config, contents, meta, meta_num, open};
use std::path::{Path, PathBuf};

const FORMAT: &str = "svrf-adv-1";

impl AdversarialTrainer {
    /// Writes `dir/checkpoint.safetensors` atomically (see the module docs).
    pub fn save(&self, dir: &Path) -> Result<PathBuf, TrainError> {
        let path = dir.join(nerf::checkpoint::FILE);
        let mut file =
            contents(&self.fit_config(), &self.model, Some(&self.g_adam), self.step, self.rng.get_word_pos());
        file.tensors.extend(self.d_params.to_tensors("param/"));
        file.tensors.extend(self.d_adam.to_tensors(&self.d_params, "adam_d/"));
        if let Some(f) = &self.fakes {
            file.tensors.push(("fakes/views".into(), f.views.clone()));
            file.tensors.push(("fakes/conditions".into(), f.conditions.clone()));
            file.tensors.push(("fakes/thetas".into(), ndarray::Array1::from(f.thetas.clone()).into_dyn()));
        }
        file.metadata.insert("adversarial".into(), FORMAT.into());
        file.metadata.insert("adv_config".into(), serde_json::to_string(&self.cfg).expect("serialisable"));
        file.metadata.insert("adam_d_t".into(), self.d_adam.t.to_string());
        file.save(&path)?;
        Ok(path)
    }

    /// Restores a trainer written by [`AdversarialTrainer::save`].
    pub fn load(dir: &Path) -> Result<AdversarialTrainer, TrainError> {
        let (path, file) = open(dir)?;
        let fail = |msg: String| TrainError::Checkpoint { path: path.clone(), msg };
        if file.metadata.get("adversarial").map(String::as_str) != Some(FORMAT) {
            return Err(fail(
                "not an adversarial checkpoint (a pixel-loss fit? resume it with `svrf fit --resume`)".into(),
            ));
        }
        let fit = config(&file, &path)?;
        let adv: AdvConfig = serde_json::from_str(meta(&file, &path, "adv_config")?)
            .map_err(|e| fail(format!("bad adversarial config: {e}")))?;
        let (step, g_t, d_t): (u64, u64, u64) =
            (meta_num(&file, &path, "step")?, meta_num(&file, &path, "adam_t")?, meta_num(&file, &path, "adam_d_t")?);
        let word_pos: u128 = meta_num(&file, &path, "rng_word_pos")?;
        let mut tr = AdversarialTrainer::new(fit, adv)?;
        tr.model.params.load_tensors(&file, "param/", &path)?;
        tr.d_params.load_tensors(&file, "param/", &path)?;
        tr.g_adam.load_tensors(&tr.model.params, &file, "adam/", g_t, &path)?;
        tr.d_adam.load_tensors(&tr.d_params, &file, "adam_d/", d_t, &path)?;
        tr.fakes = match (file.get("fakes/views"), file.get("fakes/conditions")) {
            (Some(v), Some(c)) => {
                // Checkpoints before the pose-aware D have no poses (nothing read them).
                let thetas =
                    file.get("fakes/thetas").map_or_else(|| vec![0.0; v.shape()[0]], |t| t.iter().copied().collect());
                Some(crate::pairing::Triples { views: v.clone(), conditions: c.clone(), thetas })
            }
            (None, None) => None,
            _ => return Err(fail("fakes/views and fakes/conditions must come together".into())),
        };
        tr.step = step;
        tr.rng.set_word_pos(word_pos);
        Ok(tr)
    }
}

/// The adversarial fit as a run of the one run loop: a trainer, the
/// target's canonical view and the reals.
pub struct AdversarialRun<'a> {
    pub trainer: &'a mut AdversarialTrainer,
    pub canonical: &'a geometry::image::Image,
    pub reals: &'a [crate::reals::RealView],
}

impl nerf::run::Steps for AdversarialRun<'_> {
    type Stats = crate::train::AdvStats;
    fn done(&self) -> u64 {
        self.trainer.step
    }
    fn step(&mut self) -> Result<Self::Stats, nerf::run::BoxError> {
        Ok(self.trainer.step(self.canonical, self.reals)?)
    }
    fn save(&self, dir: &Path) -> Result<(), nerf::run::BoxError> {
        self.trainer.save(dir)?;
        Ok(())
    }
    fn csv_header(&self) -> &'static str {
        "step,pixel_loss,generator_loss,discriminator_loss,r1,d_real,d_fake"
    }
    fn csv_cells(&self, s: &Self::Stats) -> String {
        let f = |v: f32| if v.is_finite() { v.to_string() } else { String::new() };
        format!("{},{},{},{},{},{}", s.pixel, s.generator, f(s.discriminator), f(s.r1), f(s.d_real), f(s.d_fake))
    }
    fn message(&self, s: &Self::Stats) -> String {
        format!("pixel {:.5} G {:.3} D {:.3}", s.pixel, s.generator, s.discriminator)
    }
}

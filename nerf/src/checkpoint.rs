//! The fit checkpoint: one `checkpoint.safetensors`, written atomically,
//! with the weights (`param/`), Adam's moments (`adam/`) and, in the
//! metadata, the format tag, the step, Adam's t, the random stream's
//! position and the [`FitConfig`] as JSON (the flat form of older
//! checkpoints reads too). Resuming continues a run bit for bit.

use crate::config::{FitConfig, Preset};
use crate::model::Model;
use crate::train::{FitError, Trainer};
use autodiff::io::TensorFile;
use autodiff::optim::Adam;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The file inside a checkpoint folder.
pub const FILE: &str = "checkpoint.safetensors";
const FORMAT: &str = "svrf-fit-1";

/// The checkpoint file in `dir`, or an error saying there is nothing to resume.
pub fn open(dir: &Path) -> Result<(PathBuf, TensorFile<f32>), FitError> {
    let path = dir.join(FILE);
    if !path.is_file() {
        return Err(FitError::Checkpoint { path, msg: "no checkpoint here (nothing to resume)".into() });
    }
    let file = TensorFile::<f32>::load(&path)?;
    Ok((path, file))
}

/// Metadata entry `key`, or an error naming the file.
pub fn meta<'a>(file: &'a TensorFile<f32>, path: &Path, key: &str) -> Result<&'a str, FitError> {
    file.metadata.get(key).map(String::as_str).ok_or_else(|| FitError::Checkpoint {
        path: path.into(),
        msg: format!("metadata {key} missing (not an svrf checkpoint?)"),
    })
}

/// Metadata entry `key` as a number.
pub fn meta_num<T: std::str::FromStr>(file: &TensorFile<f32>, path: &Path, key: &str) -> Result<T, FitError> {
    meta(file, path, key)?
        .parse()
        .map_err(|_| FitError::Checkpoint { path: path.into(), msg: format!("metadata {key} is not a number") })
}

/// The fit configuration stored in a checkpoint.
pub fn config(file: &TensorFile<f32>, path: &Path) -> Result<FitConfig, FitError> {
    if meta(file, path, "format")? != FORMAT {
        return Err(FitError::Checkpoint { path: path.into(), msg: "unknown checkpoint format".into() });
    }
    let cfg = FitConfig::from_json(meta(file, path, "config")?)
        .map_err(|e| FitError::Checkpoint { path: path.into(), msg: format!("bad config: {e}") })?;
    cfg.model.validate().map_err(|e| FitError::Checkpoint { path: path.into(), msg: format!("bad config: {e}") })?;
    Ok(cfg)
}

/// How to evaluate the checkpoint's networks (`field::layout` of each), and
/// how the renders integrate them: the metadata key `layout`.
pub fn layout(m: &crate::config::ModelConfig) -> serde_json::Value {
    let mut networks = serde_json::Map::new();
    networks.insert("coarse".into(), crate::field::layout(&m.field, "coarse"));
    if m.fine_samples > 0 {
        networks.insert("fine".into(), crate::field::layout(&m.field, "fine"));
    }
    serde_json::json!({
        "format": FORMAT,
        "networks": networks,
        "renders_with": if m.fine_samples > 0 { "fine" } else { "coarse" },
        "coarse_samples": m.coarse_samples,
        "fine_samples": m.fine_samples,
        "frame": "y up, the car's front +x, ring cameras at radius 3 looking at the origin; rays sampled within ±0.6 of the camera's distance",
    })
}

/// What a checkpoint of `model` holds, for callers that add their own
/// state (the adversarial trainer adds the discriminator).
pub fn contents(
    cfg: &FitConfig,
    model: &Model,
    adam: Option<&Adam<f32>>,
    step: u64,
    rng_word_pos: u128,
) -> TensorFile<f32> {
    let mut tensors = model.params.to_tensors("param/");
    if let Some(a) = adam {
        tensors.extend(a.to_tensors(&model.params, "adam/"));
    }
    let mut metadata = HashMap::new();
    metadata.insert("format".into(), FORMAT.into());
    metadata.insert("step".into(), step.to_string());
    metadata.insert("adam_t".into(), adam.map(|a| a.t).unwrap_or(0).to_string());
    metadata.insert("rng_word_pos".into(), rng_word_pos.to_string());
    metadata.insert("config".into(), serde_json::to_string(cfg).expect("serialisable"));
    metadata.insert("layout".into(), layout(&cfg.model).to_string());
    TensorFile { tensors, metadata }
}

impl Trainer<f32> {
    /// Writes `dir/checkpoint.safetensors` atomically.
    pub fn save(&self, dir: &Path) -> Result<PathBuf, FitError> {
        let path = dir.join(FILE);
        contents(&self.fit_config(), &self.model, Some(&self.adam), self.step, self.rng.get_word_pos()).save(&path)?;
        Ok(path)
    }

    /// Restores a trainer from `dir/checkpoint.safetensors`.
    pub fn load(dir: &Path) -> Result<Trainer, FitError> {
        let (path, file) = open(dir)?;
        let cfg = config(&file, &path)?;
        let (step, adam_t): (u64, u64) = (meta_num(&file, &path, "step")?, meta_num(&file, &path, "adam_t")?);
        let word_pos: u128 = meta_num(&file, &path, "rng_word_pos")?;
        let mut tr = Trainer::new(cfg);
        tr.model.params.load_tensors(&file, "param/", &path)?;
        tr.adam.load_tensors(&tr.model.params, &file, "adam/", adam_t, &path)?;
        tr.step = step;
        tr.rng.set_word_pos(word_pos);
        Ok(tr)
    }
}

/// Loads only the model of a checkpoint (a fit's or an adversarial run's),
/// checking it is of `preset` when given.
pub fn load_model(dir: &Path, preset: Option<Preset>) -> Result<Model, FitError> {
    let (path, file) = open(dir)?;
    let cfg = config(&file, &path)?;
    if let Some(p) = preset.filter(|p| *p != cfg.preset) {
        return Err(FitError::Checkpoint { path, msg: format!("checkpoint is of preset {}, not {p}", cfg.preset) });
    }
    let mut model = Model::new(cfg.model, cfg.seed);
    model.params.load_tensors(&file, "param/", &path)?;
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint whose hash grid or occupancy grid was edited into an
    /// unusable shape is refused with the file and the problem, not a panic.
    #[test]
    fn a_checkpoint_with_an_unusable_grid_is_a_clear_error() {
        let dir = std::env::temp_dir().join(format!("svrf-bad-grid-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = Trainer::new(FitConfig::preset(Preset::Instant)).save(&dir).unwrap();
        for (from, to, says) in [
            ("\"features\":2", "\"features\":3", "hash grid"),
            ("\"resolution\":32", "\"resolution\":0", "occupancy grid"),
        ] {
            let mut file = TensorFile::<f32>::load(&path).unwrap();
            let cfg = file.metadata["config"].clone();
            assert!(cfg.contains(from), "{cfg}");
            file.metadata.insert("config".into(), cfg.replace(from, to));
            let bad = dir.join(format!("bad-{}", says.replace(' ', "-")));
            std::fs::create_dir_all(&bad).unwrap();
            file.save(&bad.join(FILE)).unwrap();
            let err = Trainer::load(&bad).err().expect("refused").to_string();
            assert!(err.contains(FILE) && err.contains(says), "{err}");
            assert!(load_model(&bad, None).is_err());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Every "w"/"b" string in a JSON value.
    fn names(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(m) => m.iter().for_each(|(k, x)| {
                if let (true, Some(s)) = (k == "w" || k == "b", x.as_str()) {
                    out.push(s.to_string());
                }
                names(x, out);
            }),
            serde_json::Value::Array(a) => a.iter().for_each(|x| names(x, out)),
            _ => {}
        }
    }

    /// The `layout` metadata names exactly the weights the file holds, so
    /// that docs/design/checkpoint.md and `scripts/load_field.py` stay true.
    #[test]
    fn the_layout_names_every_weight_of_the_file_and_no_other() {
        for preset in [Preset::Fast, Preset::Paper] {
            let cfg = FitConfig::preset(preset);
            let model = Model::new(cfg.model.clone(), 0);
            let file = contents(&cfg, &model, None, 0, 0);
            let layout: serde_json::Value = serde_json::from_str(&file.metadata["layout"]).unwrap();
            let mut named = Vec::new();
            names(&layout, &mut named);
            named.sort();
            let mut held: Vec<String> =
                file.tensors.iter().map(|(k, _)| k.clone()).filter(|k| k.starts_with("param/")).collect();
            held.sort();
            assert_eq!(named, held, "{preset:?}");
            assert_eq!(layout["renders_with"], if cfg.model.fine_samples > 0 { "fine" } else { "coarse" });
        }
    }
}

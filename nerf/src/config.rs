//! Every default of a fit, written once: the presets, the model's
//! configuration (field and renderer) and the training configuration
//! (optimiser, rays, loss), split so that a trained model carries only what
//! it needs to render.
//!
//! On disk (a checkpoint's `config` metadata) a [`FitConfig`] is JSON; the
//! flat form written before the split still reads ([`FitConfig::from_json`]).

use crate::bound::SceneBound;
use crate::field::FieldConfig;
use crate::occupancy::OccupancyConfig;
use autodiff::optim::LrSchedule;
use serde::{Deserialize, Serialize};

/// The named starting points of a fit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// `fast` with 16 samples and 250 steps (from `svrf sweep`'s Pareto fronts).
    Quick,
    /// 4×64, L = 8, 64 coarse samples, no fine net, lr 3e-3 → 3e-5, 1000 steps of 1024 rays.
    #[default]
    Fast,
    /// 4×128, L = 10, 32 samples, 1000 steps (from the sweep's fronts).
    Balanced,
    /// JaxNeRF: 8×256 coarse and fine, 64 + 128 samples, lr 5e-4 → 5e-6, 2000 steps.
    Paper,
    /// Instant-NGP's hash grid into a 1×64 MLP, an occupancy grid, 32 samples,
    /// 512 rays a step, lr 1e-2 → 1e-4, 1000 steps.
    Instant,
}

impl Preset {
    /// The preset's name as the command line and checkpoints spell it.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Quick => "quick",
            Preset::Fast => "fast",
            Preset::Balanced => "balanced",
            Preset::Paper => "paper",
            Preset::Instant => "instant",
        }
    }
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Preset, String> {
        [Preset::Quick, Preset::Fast, Preset::Balanced, Preset::Paper, Preset::Instant]
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown preset {s:?}: use quick, fast, balanced, paper or instant"))
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What a model needs to render: its field and how rays are sampled and composited.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelConfig {
    pub field: FieldConfig,
    pub coarse_samples: usize,
    /// Fine samples (0: no fine network).
    pub fine_samples: usize,
    /// The background the images are composited on (black for our scenes).
    pub background: [f32; 3],
    /// End rays at the far bound instead of JaxNeRF's δ = 1e10 behind the
    /// last sample (see `composite::composite_over`): with one view, nothing
    /// else teaches the field that the space behind the object is empty.
    pub open_far: bool,
    /// The sphere the scene lies in: rays' near/far and the field's frame
    /// (`bound`). Our scenes' [`SceneBound::OBJECT`] when a checkpoint has none.
    #[serde(default)]
    pub bound: SceneBound,
    /// Skip samples in empty space and behind opaque surfaces
    /// (`occupancy`); none in checkpoints written before it.
    #[serde(default)]
    pub occupancy: Option<OccupancyConfig>,
}

impl ModelConfig {
    /// The parts a hand-edited checkpoint could make unusable: the hash
    /// grid's shape and the occupancy grid's resolution and schedule.
    pub fn validate(&self) -> Result<(), String> {
        if let crate::field::Encoding::HashGrid(g) = self.field.encoding {
            g.validate()?;
        }
        if let Some(o) = self.occupancy {
            if o.resolution == 0 || o.resolution > 512 || o.update_every == 0 || !(0.0..1.0).contains(&o.threshold) {
                return Err(format!(
                    "unusable occupancy grid {o:?}: need 1 ≤ resolution ≤ 512, update_every ≥ 1, 0 ≤ threshold < 1"
                ));
            }
        }
        Ok(())
    }
}

/// How a model is trained with the pixel loss.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    pub steps: u64,
    pub lr_init: f64,
    pub lr_final: f64,
    /// Rays per step drawn from all training pixels (0: every pixel).
    pub rays_per_step: usize,
    /// β of the weighted L2 of eqs. (5)–(6) (None: the plain L2).
    pub weighted_beta: Option<f32>,
    /// Train over a random background colour per ray (targets re-composited
    /// from their alpha), so opacity is learned: over a black background
    /// alone, black fog and empty space give the same pixels and the
    /// silhouette is not determined. Off reproduces the paper's setting.
    pub random_background: bool,
}

impl TrainConfig {
    /// JaxNeRF's log-linear learning-rate decay from `lr_init` to `lr_final`.
    pub fn schedule(&self) -> LrSchedule {
        LrSchedule::LogLinear {
            lr_init: self.lr_init,
            lr_final: self.lr_final,
            max_steps: self.steps,
            delay_steps: 0,
            delay_mult: 1.0,
        }
    }
}

/// Everything that defines a fit (saved in every checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitConfig {
    pub preset: Preset,
    pub model: ModelConfig,
    pub train: TrainConfig,
    /// Seeds the weights and the training's random stream.
    pub seed: u64,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig::preset(Preset::default())
    }
}

/// How many times a preset's steps a fit of posed views takes (ours). Its
/// views hold far more pixels than a single-view fit's two: on the
/// hemisphere scene (`dataset::hemisphere`, 20 views at 100×100) the `fast`
/// preset's 1000 steps reach 24.0 dB on the held-out view, 2000 steps 26.2 dB
/// (docs/guide/posed-datasets.md).
pub const VIEWS_STEPS_FACTOR: u64 = 2;

impl FitConfig {
    /// The configuration of `preset` for a fit of posed views (`svrf fit
    /// --views`): the preset with [`VIEWS_STEPS_FACTOR`] times its steps.
    pub fn preset_for_views(preset: Preset) -> FitConfig {
        let mut c = FitConfig::preset(preset);
        c.train.steps *= VIEWS_STEPS_FACTOR;
        c
    }

    /// The configuration of `preset` (documented on [`Preset`]).
    pub fn preset(preset: Preset) -> FitConfig {
        let fast = FitConfig {
            preset: Preset::Fast,
            model: ModelConfig {
                field: FieldConfig::fast(),
                coarse_samples: 64,
                fine_samples: 0,
                background: [0.0; 3],
                open_far: true,
                bound: SceneBound::OBJECT,
                occupancy: None,
            },
            train: TrainConfig {
                steps: 1000,
                lr_init: 3e-3,
                lr_final: 3e-5,
                rays_per_step: 1024,
                weighted_beta: None,
                random_background: true,
            },
            seed: 0,
        };
        let mut c = FitConfig { preset, ..fast };
        match preset {
            Preset::Fast => {}
            // 16 samples cost half the time of 64 for the same quality at 32×32.
            Preset::Quick => {
                c.model.coarse_samples = 16;
                c.train.steps = 250;
            }
            // Width 128 and L = 10 buy most of the quality the sweep found.
            Preset::Balanced => {
                c.model.field = FieldConfig { width: 128, l_xyz: 10, ..FieldConfig::fast() };
                c.model.coarse_samples = 32;
            }
            Preset::Paper => {
                c.model.field = FieldConfig::paper();
                c.model.fine_samples = 128;
                c.train = TrainConfig { steps: 2000, lr_init: 5e-4, lr_final: 5e-6, ..c.train };
            }
            // Instant-NGP's learning rate (each table entry sees few rays).
            // From probes on the sweep car (docs/perf/journal.md, "instant"): 32 samples,
            // 512 rays and one hidden layer cost a third of the time of 64,
            // 1024 and two, for the same quality. Early stopping is off: our
            // fields are rarely opaque enough (T < 10⁻⁴) for it to drop
            // samples, and its extra pass cost 10 % of a step.
            Preset::Instant => {
                c.model.field = FieldConfig::instant();
                c.model.coarse_samples = 32;
                c.model.occupancy = Some(OccupancyConfig { early_stop: 0.0, ..OccupancyConfig::default() });
                c.train = TrainConfig { lr_init: 1e-2, lr_final: 1e-4, rays_per_step: 512, ..c.train };
            }
        }
        c
    }

    /// Reads the JSON of a checkpoint: this form, or the flat one written
    /// before the model and training configurations were split.
    pub fn from_json(text: &str) -> Result<FitConfig, serde_json::Error> {
        serde_json::from_str::<FitConfig>(text).or_else(|e| match serde_json::from_str::<FlatFitConfig>(text) {
            Ok(flat) => Ok(flat.into()),
            Err(_) => Err(e),
        })
    }
}

/// The checkpoint config as written up to the redesign (one flat struct).
#[derive(Deserialize)]
struct FlatFitConfig {
    preset: Preset,
    field: FieldConfig,
    coarse_samples: usize,
    fine_samples: usize,
    steps: u64,
    lr_init: f64,
    lr_final: f64,
    rays_per_step: usize,
    weighted_beta: Option<f32>,
    background: [f32; 3],
    random_background: bool,
    open_far: bool,
    seed: u64,
}

impl From<FlatFitConfig> for FitConfig {
    fn from(f: FlatFitConfig) -> Self {
        FitConfig {
            preset: f.preset,
            model: ModelConfig {
                field: f.field,
                coarse_samples: f.coarse_samples,
                fine_samples: f.fine_samples,
                background: f.background,
                open_far: f.open_far,
                bound: SceneBound::OBJECT,
                occupancy: None,
            },
            train: TrainConfig {
                steps: f.steps,
                lr_init: f.lr_init,
                lr_final: f.lr_final,
                rays_per_step: f.rays_per_step,
                weighted_beta: f.weighted_beta,
                random_background: f.random_background,
            },
            seed: f.seed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flat_form_and_the_split_form_read_alike() {
        let flat = r#"{"preset":"fast","field":{"depth":4,"width":64,"skip":null,"l_xyz":8,"l_dir":4,"use_viewdirs":false,"view_width":32,"density":"Relu","density_noise":0.0},"coarse_samples":64,"fine_samples":0,"steps":20,"lr_init":0.003,"lr_final":3e-5,"rays_per_step":1024,"weighted_beta":null,"background":[0.0,0.0,0.0],"random_background":true,"open_far":true,"seed":0}"#;
        let mut want = FitConfig::preset(Preset::Fast);
        want.train.steps = 20;
        assert_eq!(FitConfig::from_json(flat).unwrap(), want);
        assert_eq!(FitConfig::from_json(&serde_json::to_string(&want).unwrap()).unwrap(), want);
        assert!(FitConfig::from_json("{}").is_err());
    }
}

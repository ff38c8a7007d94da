//! A learned prior over cars: a radiance field conditioned on one input
//! view and trained across many cars, so that one view gives a car from
//! every angle.
//!
//! Two conditionings, both ours in detail:
//! * **global** — the paper's CS236 baseline (Sec. 2.2, 2.10: "the view was
//!   encoded into a vector and passed to NeRF along with a position along a
//!   ray"): the encoder's last map, flattened, becomes one latent vector per
//!   input view.
//! * **pixel** — pixelNeRF (Yu et al. 2021): each sample point is projected
//!   into the input camera and every encoder map is sampled bilinearly there
//!   (`Tape::bilinear_sample`).
//!
//! Either way the condition enters the field the same way: a learned linear
//! map of it is added to every trunk layer's pre-activation. For the global
//! latent that is exactly concatenating it to each layer's input; for the
//! pixel features it is pixelNeRF's per-block projection. Because bilinear
//! sampling is linear, the per-layer projections are applied to the maps
//! (a 1×1 convolution) before sampling, which gives the same numbers for a
//! fraction of the cost (sampled channels = trunk width × layers, not the
//! encoder's channel count × layers × width).
//!
//! Points enter γ(x) in the input view's frame (pixelNeRF): `x_in = Rᵀx`
//! with R the input camera's rotation, so the prior never needs to know the
//! input's angle — it sees the car as the input camera does.
//!
//! Files: [`encoder`] (the conv net), [`field`] (the conditioned MLP),
//! [`model`] (encoder + field + rendering), [`data`] (train cars and their
//! ray batches), [`train`] (the multi-view pixel loss, resumable),
//! [`sketch`] and [`drawing`] (drawings as inputs: the page read as
//! strokes, fills and silhouette, the same for the renderer's sketches in
//! training and a user's drawing when applied), [`finetune`] and
//! [`fitted`] (one input's fit, feed-forward or fine-tuned).

pub mod data;
pub mod drawing;
pub mod encoder;
pub mod field;
pub mod finetune;
pub mod fitted;
pub mod model;
pub mod sketch;
pub mod train;

use serde::{Deserialize, Serialize};

/// How the input view conditions the field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Conditioning {
    /// One latent vector per input view (the paper's CS236 baseline).
    Global,
    /// Pixel-aligned features at each point's projection (pixelNeRF).
    Pixel,
}

impl Conditioning {
    /// The name as the command line and model files spell it.
    pub fn name(self) -> &'static str {
        match self {
            Conditioning::Global => "global",
            Conditioning::Pixel => "pixel",
        }
    }
}

/// A normalisation of the encoder (after every convolution).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum EncoderNorm {
    None,
    Instance,
}

/// The image encoder's shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EncoderConfig {
    /// Output channels of each 3×3 convolution; the first has stride 1, the rest stride 2.
    pub widths: Vec<usize>,
    pub norm: EncoderNorm,
    /// Length of the global latent vector.
    pub latent: usize,
}

/// The conditioned field's shape (no view directions: our cars' shading
/// shows little view dependence at 32×32, as in the `fast` preset).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CondFieldConfig {
    pub depth: usize,
    pub width: usize,
    pub l_xyz: usize,
}

/// What a prior needs to render: encoder, field and sampling.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PriorConfig {
    pub conditioning: Conditioning,
    pub encoder: EncoderConfig,
    pub field: CondFieldConfig,
    pub samples: usize,
    /// Background of the renders (black, as the dataset's images).
    pub background: [f32; 3],
    /// Start the head's last layer at zero, so the field starts unconditioned
    /// and no random offset kills a trunk ReLU (ours; priors written before
    /// this option read as `false`, their original initialisation).
    #[serde(default)]
    pub zero_init_head: bool,
    /// What the input view is: a render or photo, or a drawing (`sketch`).
    #[serde(default)]
    pub input: sketch::InputStyle,
}

impl PriorConfig {
    /// Our CPU default at 32×32 (ours): encoder 32-64-128-128, latent 128,
    /// field 4×64 with L = 8, 32 samples per ray.
    pub fn fast(conditioning: Conditioning) -> PriorConfig {
        PriorConfig {
            conditioning,
            encoder: EncoderConfig { widths: vec![32, 64, 128, 128], norm: EncoderNorm::None, latent: 128 },
            field: CondFieldConfig { depth: 4, width: 64, l_xyz: 8 },
            samples: 32,
            background: [0.0; 3],
            zero_init_head: true,
            input: sketch::InputStyle::Photo,
        }
    }
}

/// How a prior is trained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PriorTrainConfig {
    pub steps: u64,
    pub lr_init: f64,
    pub lr_final: f64,
    /// Cars per step, each with its own input view.
    pub cars_per_step: usize,
    /// Rays per car per step, drawn from all its views by index.
    pub rays_per_car: usize,
    /// Probability that a car's input is its canonical view (else one of its random views).
    pub canonical_input: f64,
    /// Random background per ray (see `config::TrainConfig::random_background`).
    pub random_background: bool,
    /// Seeds the weights and the training stream.
    pub seed: u64,
    /// JaxNeRF's learning-rate delay: the rate starts at 1 % and eases up to
    /// the schedule over these steps (ours: without it the global prior's
    /// density died in its first 8 steps; priors written before read 0).
    #[serde(default)]
    pub warmup_steps: u64,
    /// The CS236 variant (Sec. 2.10): when set, the pixel loss sees only the
    /// canonical views and a conditional adversarial loss judges generated
    /// views at other poses (trained by `gan::prior::across_cars`).
    #[serde(default)]
    pub adversarial: Option<AdversarialPrior>,
}

/// The CS236 variant's adversarial term (all values ours; the paper gives none).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdversarialPrior {
    /// λ: the weight of eq. (1)'s generator loss beside the pixel loss.
    pub adv_weight: f64,
    /// Samples per ray of the generated views (the pixel loss keeps `PriorConfig::samples`).
    pub fake_samples: usize,
    /// The discriminator's Adam rate (β₁ 0.5).
    pub d_lr: f64,
    /// Exact R1 weight γ on the real pairs.
    pub r1_gamma: f64,
    /// Generated poses keep at least this many degrees from 0° and 180°.
    pub pose_margin_deg: f32,
}

impl Default for AdversarialPrior {
    /// 4 generated views a step (one per car) at 16 samples per ray, λ 0.05.
    fn default() -> Self {
        AdversarialPrior { adv_weight: 0.05, fake_samples: 16, d_lr: 2e-4, r1_gamma: 1.0, pose_margin_deg: 20.0 }
    }
}

impl Default for PriorTrainConfig {
    /// Ours: 4 cars × 256 rays a step, lr 1e-3 → 1e-5, half the inputs canonical.
    fn default() -> Self {
        PriorTrainConfig {
            steps: 4000,
            lr_init: 1e-3,
            lr_final: 1e-5,
            cars_per_step: 4,
            rays_per_car: 256,
            canonical_input: 0.5,
            random_background: true,
            seed: 0,
            warmup_steps: 200,
            adversarial: None,
        }
    }
}

impl PriorTrainConfig {
    /// JaxNeRF's log-linear decay.
    pub fn schedule(&self) -> autodiff::optim::LrSchedule {
        autodiff::optim::LrSchedule::LogLinear {
            lr_init: self.lr_init,
            lr_final: self.lr_final,
            max_steps: self.steps,
            delay_steps: self.warmup_steps,
            delay_mult: if self.warmup_steps > 0 { 0.01 } else { 1.0 },
        }
    }
}

/// A prior problem, naming the file where there is one.
#[derive(Debug, thiserror::Error)]
pub enum PriorError {
    #[error("{path}: {msg}")]
    File { path: std::path::PathBuf, msg: String },
    #[error("{0}")]
    Config(String),
    #[error("non-finite loss or gradient at step {step}: the run stopped; the last checkpoint is kept")]
    NonFinite { step: u64 },
    #[error(transparent)]
    Dataset(#[from] scene::dataset::DatasetError),
    #[error(transparent)]
    View(#[from] crate::views::ViewError),
    #[error(transparent)]
    Autodiff(#[from] autodiff::Error),
}

#[cfg(test)]
mod tests;

//! The adversarial settings: every default of the adversarial half,
//! written once (the command line overrides only what the user gives).

use crate::discriminator::DiscConfig;
use crate::error::TrainError;
use geometry::rig::Rig;
use serde::{Deserialize, Serialize};

/// The adversarial settings. Defaults (documented per field) are the
/// paper's where it gives one (batch 16, symmetry, the discriminator's
/// kind of layers), DCGAN's for D's optimizer, and ours where the paper is
/// silent (λ, warm-up, the D:G ratio, R1, pose margin, D's widths, the
/// pairing).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdvConfig {
    /// Generated views per G step, all 32×32 (the paper: 16).
    pub batch: usize,
    /// λ, the weight of eq. (1) against the pixel loss (default 0.01; the
    /// paper gives none, and at 0.05 with batch 16 the generator collapsed to
    /// an empty render in our runs — docs/design/paper.md).
    pub adv_weight: f64,
    /// Steps over which λ ramps linearly from 0 to `adv_weight` (default 50,
    /// so the pixel loss shapes the field before the discriminator pushes).
    pub adv_warmup: u64,
    /// Discriminator learning rate (default 2e-4, DCGAN's), constant.
    pub d_lr: f64,
    /// Discriminator Adam β₁ (default 0.5, DCGAN's).
    pub d_beta1: f64,
    /// D steps per G step, the D:G ratio (default 1, ours: the paper gives none).
    pub d_steps: usize,
    /// R1 weight γ on the real views (default 1, as GRAF; 0: off, as in the
    /// paper). It keeps the discriminator from winning outright (docs/experiments/discriminator.md).
    pub r1_gamma: f64,
    /// Noise scale σ of the finite-difference R1 estimate (images in [−1, 1]).
    pub r1_sigma: f64,
    /// How R1 is computed (default exact, by differentiating D's input
    /// gradient; checkpoints written before the option resume with the
    /// finite-difference estimate they were trained with).
    #[serde(default = "old_r1")]
    pub r1: R1,
    /// Which (view, condition) pairs D sees as real and as fake (default
    /// matching-aware; older checkpoints resume with their own-car pairing).
    #[serde(default = "old_pairing")]
    pub pairing: Pairing,
    /// Reals, fakes and mismatched pairs go through D in one batch (default
    /// on), so batch norm's statistics cannot tell them apart; off: one
    /// forward each, as before (older checkpoints resume that way).
    #[serde(default)]
    pub joint_d_batch: bool,
    /// The G step's pixel loss on every ray of the supervised views (2048
    /// at 32 px with symmetry) instead of the pixel-only fit's sampler
    /// (`rays_per_step` rays drawn by index): off by default, so (a), (a′)
    /// and (b) see the same supervised rays per step; on in checkpoints
    /// written before the option.
    #[serde(default = "yes")]
    pub whole_supervised_views: bool,
    /// Rays per generated pixel, n×n averaged (default 1, as before; 2 costs
    /// 4× the render). The reals are area-averaged from 256 px; docs/experiments/discriminator.md,
    /// "real and generated views", measures what each n leaves different.
    #[serde(default = "one")]
    pub fake_supersample: u32,
    /// Adversarial poses are drawn uniformly on the ring, at least this many
    /// degrees from the pixel-supervised poses (0°, and 180° with symmetry).
    /// Default 20°: views next to the supervised ones are already pinned by
    /// the pixel loss (0: every pose but the supervised ones, the paper).
    pub pose_margin_deg: f32,
    /// Use the mirrored canonical view as the truth at 180° (default on, Sec. 2.8).
    pub symmetry: bool,
    /// Backpropagate the generated views one image at a time (render all
    /// without a tape, take D's gradient w.r.t. each image, re-render each
    /// with the same samples and push that gradient through): memory of one
    /// image instead of the batch, for one extra forward render. None: on
    /// when the whole batch's activations would exceed ~8 GB (the `paper`
    /// generator at batch 16 would need ~80 GB).
    pub per_image_backprop: Option<bool>,
    pub disc: DiscConfig,
    /// The rig the generated views are rendered with (the dataset's, from
    /// its `split.json`; the paper's 32-px rig by default).
    #[serde(default)]
    pub rig: Rig,
}

impl Default for AdvConfig {
    fn default() -> Self {
        AdvConfig {
            batch: 16,
            adv_weight: 0.01,
            adv_warmup: 50,
            d_lr: 2e-4,
            d_beta1: 0.5,
            d_steps: 1,
            r1_gamma: 1.0,
            r1_sigma: 0.01,
            r1: R1::Exact,
            pairing: Pairing::Matching,
            joint_d_batch: true,
            whole_supervised_views: false,
            fake_supersample: 1,
            pose_margin_deg: 20.0,
            symmetry: true,
            per_image_backprop: None,
            disc: DiscConfig::default(),
            rig: Rig::default(),
        }
    }
}

impl AdvConfig {
    /// Rejects settings that cannot train (non-finite or negative weights…).
    pub fn validate(&self) -> Result<(), TrainError> {
        let bad = |m: String| Err(TrainError::Config(m));
        if self.batch == 0 {
            return bad("batch must be at least 1".into());
        }
        if self.d_steps == 0 {
            return bad("d_steps (the D:G ratio) must be at least 1".into());
        }
        for (name, v) in [("adv_weight", self.adv_weight), ("d_lr", self.d_lr), ("r1_gamma", self.r1_gamma)] {
            if !v.is_finite() || v < 0.0 {
                return bad(format!("{name} must be finite and ≥ 0, not {v}"));
            }
        }
        if !(self.r1_sigma.is_finite() && self.r1_sigma > 0.0) {
            return bad(format!("r1_sigma must be > 0, not {}", self.r1_sigma));
        }
        if !(1..=4).contains(&self.fake_supersample) {
            return bad(format!("fake_supersample must be 1 to 4 rays a side, not {}", self.fake_supersample));
        }
        if !(0.0..1.0).contains(&self.d_beta1) {
            return bad(format!("d_beta1 must be in [0, 1), not {}", self.d_beta1));
        }
        let arcs = if self.symmetry { 2.0 } else { 1.0 };
        if !(0.0..180.0 / arcs).contains(&self.pose_margin_deg) {
            return bad(format!("pose_margin_deg leaves no pose to draw: {}", self.pose_margin_deg));
        }
        Ok(())
    }

    /// λ at `step` (linear warm-up).
    pub fn weight_at(&self, step: u64) -> f64 {
        if self.adv_warmup == 0 {
            self.adv_weight
        } else {
            self.adv_weight * ((step + 1) as f64 / self.adv_warmup as f64).min(1.0)
        }
    }
}

/// How the R1 penalty γ/2 · E‖∇ₓD(x | c)‖² is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum R1 {
    /// ∇ₓD recorded on the tape and differentiated again (higher-order autodiff).
    Exact,
    /// E[(D(x + σn) − D(x))²]/σ², one noise draw per real view (the old estimate).
    FiniteDifference,
}

/// The (view, condition) pairs of a D step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Pairing {
    /// Matching-aware (GAN-CLS, Reed et al. 2016): real = a train car's view
    /// with its own canonical view, every canonical view with itself (the
    /// target's too); fake = a generated view with the target's canonical
    /// view, and a train car's view with another car's canonical view. No
    /// condition image appears on one side only.
    Matching,
    /// Real = a train car's view with its own canonical view; fake = a
    /// generated view with the target's (the pairing before the fix: D can
    /// tell fakes by their condition alone).
    OwnCar,
    /// Eq. (3) read literally: real views of other cars conditioned on the
    /// target's canonical view v_x, against generated views.
    LiteralEq3,
}

fn one() -> u32 {
    1
}

fn yes() -> bool {
    true
}

fn old_r1() -> R1 {
    R1::FiniteDifference
}

fn old_pairing() -> Pairing {
    Pairing::OwnCar
}

/// Where an adversarial run's generator starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum AdvInit {
    /// From scratch, as in the paper.
    #[default]
    Scratch,
    /// From the pixel-loss run's weights (fine-tuning, the paper's future work 4).
    Pixel,
}

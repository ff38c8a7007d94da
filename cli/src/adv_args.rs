//! The adversarial settings on the command line. Each flag overrides
//! `gan::config::AdvConfig::default()` only when given.

use gan::config::{AdvConfig, Pairing, R1};
use gan::discriminator::Norm;

#[derive(clap::Args, Clone, Default)]
pub struct AdvArgs {
    /// Generated views per step for the discriminator [default: 16, the paper's; compare: 8].
    #[arg(long)]
    pub batch: Option<usize>,
    /// Weight λ of the adversarial generator loss, eq. (1) [default: 0.01].
    #[arg(long)]
    pub adv_weight: Option<f64>,
    /// Steps over which λ ramps up linearly from 0 [default: 50].
    #[arg(long)]
    pub adv_warmup: Option<u64>,
    /// D steps per G step (the D:G update ratio) [default: 1].
    #[arg(long)]
    pub d_steps: Option<usize>,
    /// Discriminator learning rate [default: 2e-4].
    #[arg(long)]
    pub d_lr: Option<f64>,
    /// R1 penalty weight γ on real views (0: off) [default: 1].
    #[arg(long)]
    pub r1: Option<f64>,
    /// Draw adversarial poses at least this many degrees from the supervised ones [default: 20].
    #[arg(long)]
    pub pose_margin: Option<f32>,
    /// Discriminator normalisation [default: batch, the paper's].
    #[arg(long, value_enum)]
    pub disc_norm: Option<Norm>,
    /// Spectral normalisation in the discriminator.
    #[arg(long)]
    pub spectral: bool,
    /// The symmetry assumption (Sec. 2.8): the mirrored canonical view is the truth at pose + 180°
    /// [default: on with the adversarial loss (AdvConfig), off for a plain pixel fit].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    pub symmetry: Option<bool>,
    /// How R1 is computed [default: exact, by higher-order autodiff].
    #[arg(long, value_enum)]
    pub r1_estimator: Option<R1>,
    /// Which (view, condition) pairs D sees as real and as fake [default: matching].
    #[arg(long, value_enum)]
    pub pairing: Option<Pairing>,
    /// Reals, fakes and mismatched pairs in one D batch [default: true].
    #[arg(long)]
    pub joint_d_batch: Option<bool>,
    /// Rays per generated pixel, n×n averaged, 1–4 [default: 1].
    #[arg(long)]
    pub fake_supersample: Option<u32>,
    /// A pose-aware D: sin θ and cos θ of each view's angle as two more input channels.
    #[arg(long)]
    pub pose_aware: bool,
}

impl AdvArgs {
    /// The library's defaults with the given flags applied, validated.
    pub fn config(&self) -> anyhow::Result<AdvConfig> {
        self.config_over(AdvConfig::default())
    }

    /// `base` with the given flags applied, validated.
    pub fn config_over(&self, base: AdvConfig) -> anyhow::Result<AdvConfig> {
        let mut c = base;
        macro_rules! set {
            ($($arg:ident => $field:ident),*) => { $(if let Some(v) = self.$arg { c.$field = v; })* };
        }
        set!(batch => batch, adv_weight => adv_weight, adv_warmup => adv_warmup, d_steps => d_steps,
             d_lr => d_lr, r1 => r1_gamma, pose_margin => pose_margin_deg, symmetry => symmetry,
             r1_estimator => r1, pairing => pairing, joint_d_batch => joint_d_batch,
             fake_supersample => fake_supersample);
        if let Some(n) = self.disc_norm {
            c.disc.norm = n;
        }
        c.disc.spectral |= self.spectral;
        c.disc.pose_channels |= self.pose_aware;
        c.validate()?;
        Ok(c)
    }
}

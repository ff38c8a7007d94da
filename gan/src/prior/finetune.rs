//! `prior-finetune-adversarial`: fine-tuning a prior on its one input
//! (`nerf::prior::finetune`, the paper's future work 4) with the paper's
//! conditional adversarial loss beside the pixel loss and the render pull
//!. A discriminator trains alongside on the dataset's train-car
//! views, with the discriminator fixes: matching-aware pairing (the input with
//! itself among the reals, mismatched pairs as negatives), GAN-CLS, exact
//! R1, a pose-aware D and one joint batch. Each fine-tuning step renders
//! `batch` views of the fitted car at random ring poses away from the input
//! and its mirror, takes one D step on them, and adds λ·eq. (1).
//!
//! Ours: a fresh D (the paper's (b) trains one per car too), 4 generated
//! views a step at 16 samples per ray, λ 0.05.

use crate::config::Pairing;
use crate::discriminator::{DiscConfig, Discriminator};
use crate::loss::generator_loss;
use crate::pairing::{draw, stack, to_nchw};
use crate::prior::across_cars::{generate_view, AdversarialStats, JointD};
use crate::reals::RealView;
use autodiff::nn::ParamStore;
use autodiff::optim::Adam;
use autodiff::{Tape, Var};
use geometry::image::Image;
use geometry::rig::{mirror_pose, Rig};
use ndarray::ArrayD;
use nerf::prior::finetune::FineTuneTerm;
use nerf::prior::model::{Condition, PriorModel};
use nerf::prior::{AdversarialPrior, PriorError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The adversarial term of one fine-tuning run.
pub struct AdversarialFineTune<'a> {
    cfg: AdversarialPrior,
    /// Generated views per step.
    batch: usize,
    disc: Discriminator,
    d_params: ParamStore<f32>,
    d_adam: Adam<f32>,
    rng: ChaCha8Rng,
    reals: &'a [RealView],
    /// The input as D's condition, `(1, 3, H, W)` in [−1, 1].
    target: ArrayD<f32>,
    pose_deg: f32,
    rig: Rig,
    /// The last step's D loss, R1, generator loss, D(real), D(fake).
    pub last: AdversarialStats,
}

fn gap(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

impl<'a> AdversarialFineTune<'a> {
    /// A fresh D for fitting `input`, seen at `pose_deg` on `rig`, against `reals`.
    pub fn new(
        cfg: AdversarialPrior,
        batch: usize,
        reals: &'a [RealView],
        input: &Image,
        pose_deg: f32,
        rig: &Rig,
        seed: u64,
    ) -> Result<AdversarialFineTune<'a>, PriorError> {
        if reals.is_empty() || batch < 2 {
            return Err(PriorError::Config(
                "adversarial fine-tuning needs real views of train cars and at least 2 generated views a step".into(),
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0066_7461_6476);
        let mut d_params = ParamStore::new();
        let disc_cfg = DiscConfig { image_size: rig.out_size as usize, pose_channels: true, ..DiscConfig::default() };
        let disc = Discriminator::new(disc_cfg, &mut d_params, "disc", &mut rng)
            .map_err(|e| PriorError::Config(format!("discriminator: {e}")))?;
        let mut d_adam = Adam::new(cfg.d_lr);
        d_adam.beta1 = 0.5;
        let target = to_nchw(&input.over([0.0; 3]));
        Ok(AdversarialFineTune {
            cfg,
            batch,
            disc,
            d_params,
            d_adam,
            rng,
            reals,
            target,
            pose_deg,
            rig: rig.clone(),
            last: AdversarialStats::default(),
        })
    }

    /// A ring angle at least `pose_margin_deg` from the input and its mirror.
    fn pose(&mut self) -> f32 {
        let (m, a, b) = (self.cfg.pose_margin_deg, self.pose_deg, mirror_pose(self.pose_deg));
        loop {
            let t = self.rng.gen_range(0.0f32..360.0);
            if gap(t, a) >= m && gap(t, b) >= m {
                return t;
            }
        }
    }

    /// One D step on a matching-aware batch against the generated views' values.
    fn d_step(&mut self, fakes: &ArrayD<f32>, thetas: &[f32]) -> Result<(), PriorError> {
        let b = thetas.len();
        let batch = draw(Pairing::Matching, b, self.reals, &self.target, &mut self.rng);
        let mismatched = batch.mismatched.expect("matching-aware pairing draws mismatched pairs");
        let real = &batch.real;
        let mut t = Tape::new();
        let rv = t.leaf(real.views.clone());
        let views = [rv, t.constant(fakes.clone()), t.constant(mismatched.views.clone())];
        let fake_conds = stack(&vec![self.target.clone(); b]);
        let conds =
            [t.constant(real.conditions.clone()), t.constant(fake_conds), t.constant(mismatched.conditions.clone())];
        let thetas_all: Vec<f32> = [&real.thetas[..], thetas, &mismatched.thetas[..]].concat();
        let d = JointD { disc: &self.disc, params: &mut self.d_params, adam: &mut self.d_adam };
        d.step(t, rv, views, conds, &thetas_all, [real.len(), b, mismatched.len()], self.cfg.r1_gamma, &mut self.last)
    }
}

impl FineTuneTerm for AdversarialFineTune<'_> {
    /// Renders the generated views, steps D on them, and returns λ·eq. (1).
    fn term(
        &mut self,
        tape: &mut Tape<f32>,
        model: &PriorModel,
        cond: &Condition,
        _step: u64,
    ) -> Result<Var, PriorError> {
        let thetas: Vec<f32> = (0..self.batch).map(|_| self.pose()).collect();
        let (rig, samples) = (self.rig.clone(), self.cfg.fake_samples);
        let fakes: Vec<Var> =
            thetas.iter().map(|&th| generate_view(tape, model, cond, &rig, th, samples, &mut self.rng)).collect();
        let fake = tape.concat(&fakes, 0);
        self.d_step(&tape.value(fake).clone(), &thetas)?;
        let fc = tape.constant(stack(&vec![self.target.clone(); self.batch]));
        let zf = self.disc.forward_posed(tape, &mut self.d_params, fake, fc, Some(&thetas), true)?;
        let g = generator_loss(tape, zf);
        self.last.g_loss = tape.value(g)[[]];
        Ok(tape.mul_scalar(g, self.cfg.adv_weight as f32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reals::real_views;
    use nerf::prior::data::{PriorData, Subset};
    use nerf::prior::finetune::{fine_tune_with, FineTuneConfig};
    use nerf::prior::fitted::PriorFit;
    use nerf::prior::train::PriorTrainer;
    use nerf::prior::PriorTrainConfig;
    use scene::dataset::cars::{canonical_view, generate, DatasetConfig, Split};

    /// On a tiny dataset (3 cars at 16×16): the adversarial term changes
    /// what fine-tuning learns (the same seed without it ends elsewhere),
    /// every number stays finite, and D sees matched pairs as real.
    #[test]
    fn adversarial_fine_tuning_moves_the_fit_and_stays_finite() {
        let dir = std::env::temp_dir().join(format!("svrf-ftadv-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let rig = Rig { render_size: 64, crop: 8, out_size: 16 };
        let cfg = DatasetConfig { cars: 3, views: 2, held_out: 1, rig: rig.clone(), ..DatasetConfig::default() };
        generate(&dir, &cfg, |_, _| {}).unwrap();
        let data = PriorData::train_cars(&dir, Subset::default()).unwrap();
        let config = crate::prior::across_cars::tests::tiny_config();
        let held = &Split::load(&dir).unwrap().held_out[0];
        let input = canonical_view(&dir, held).unwrap();
        let reals = real_views(&dir).unwrap();
        let ft = FineTuneConfig {
            latent_steps: 2,
            weight_steps: 3,
            rays_per_view: 32,
            render_pull: 0.0,
            ..FineTuneConfig::default()
        };
        let fit = |adversarial: bool| {
            let t = PriorTrainer::new(config.clone(), PriorTrainConfig::default(), &data).unwrap();
            let mut fit = PriorFit::new(t.model, t.meta, input.clone(), 0.0, &rig).unwrap();
            let a = AdversarialPrior { fake_samples: 4, adv_weight: 1.0, ..AdversarialPrior::default() };
            let mut adv = AdversarialFineTune::new(a, 2, &reals, &input, 0.0, &rig, 0).unwrap();
            let stats = {
                let extra = adversarial.then_some(&mut adv as &mut dyn FineTuneTerm);
                fine_tune_with(&mut fit, &rig, &ft, extra).unwrap()
            };
            assert!(stats.last_loss.is_finite());
            (fit.condition.unwrap(), adv.last)
        };
        let ((with, last), (without, _)) = (fit(true), fit(false));
        let gap = with.iter().zip(without.iter()).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(gap > 1e-7, "the adversarial term changed nothing (max gap {gap})");
        assert!([last.d_loss, last.r1, last.g_loss].iter().all(|x| x.is_finite()), "{last:?}");
        assert!(last.d_real > 0.0 && last.d_real < 1.0, "{last:?}");
        assert!(AdversarialFineTune::new(AdversarialPrior::default(), 2, &[], &input, 0.0, &rig, 0).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}

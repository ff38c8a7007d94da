//! The paper's multi-scene baseline as it describes it (Sec. 2.10, its
//! CS236 project: "a GAN with a NeRF generator conditioned on the input
//! sketch"): a prior trained with the **canonical-view pixel loss** plus a
//! **conditional adversarial loss** on generated views at other poses,
//! across cars. The pixel loss never sees a non-canonical view; only the
//! discriminator does.
//!
//! Each step (ours in every detail the paper leaves out):
//! 1. the prior's step draws `cars_per_step` train cars and encodes each
//!    one's canonical view; its pixel loss takes `rays_per_car` rays of that
//!    view ([`PriorData::canonical_only`]);
//! 2. [`AcrossCars::term`] renders one whole view per car at a random ring pose
//!    (at least `pose_margin_deg` from 0° and 180°), at `fake_samples`
//!    samples per ray, over black;
//! 3. one D step with the discriminator fixes:
//!    matching-aware pairing (each car's real view with its own canonical
//!    view; a mismatched pair with the next car's; the generated views with
//!    their car's), GAN-CLS loss, exact R1 on the reals, a pose-aware D,
//!    one joint batch;
//! 4. the generator term λ·eq. (1) on the generated views, through D, joins
//!    the pixel loss; both reach the encoder and the field.

use crate::discriminator::{DiscConfig, Discriminator};
use crate::loss::mean_sigmoid;
use crate::loss::{gan_cls_loss, generator_loss, r1_exact};
use crate::pairing::{stack, to_nchw};
use autodiff::io::TensorFile;
use autodiff::nn::ParamStore;
use autodiff::optim::Adam;
use autodiff::{Tape, Var};
use geometry::rig::{ring_angle, Rig};
use ndarray::{Array2, ArrayD};
use nerf::prior::data::{PriorBatch, PriorData};
use nerf::prior::model::{Condition, PriorModel};
use nerf::prior::train::{ExtraLoss, PriorStats, PriorTrainer};
use nerf::prior::{AdversarialPrior, PriorError};
use nerf::rays::camera_rays;
use nerf::run::{BoxError, Steps};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

/// One train car as D sees it: its canonical view (the condition) and its
/// other views with their ring angles, all `(1, 3, H, W)` in [−1, 1].
struct CarReals {
    canonical: ArrayD<f32>,
    views: Vec<(ArrayD<f32>, f32)>,
}

/// The adversarial half of the CS236 variant: D, its optimiser and stream.
pub struct AcrossCars {
    pub cfg: AdversarialPrior,
    disc: Discriminator,
    d_params: ParamStore<f32>,
    d_adam: Adam<f32>,
    rng: ChaCha8Rng,
    cars: Vec<CarReals>,
    rig: Rig,
    /// The last step's D loss, R1, generator loss, D(real) and D(fake).
    pub last: AdversarialStats,
}

/// What one adversarial step measured.
#[derive(Clone, Copy, Debug, Default)]
pub struct AdversarialStats {
    pub d_loss: f32,
    pub r1: f32,
    pub g_loss: f32,
    pub d_real: f32,
    pub d_fake: f32,
    /// How many real pairs D judged real (logit > 0), and generated views it judged fake (logit < 0).
    pub reals_judged_real: usize,
    pub fakes_judged_fake: usize,
}

/// The prior's view of `cond` at ring angle `theta` on `rig`, rendered on
/// `tape` at `samples` per ray over black: `(1, 3, H, W)` in [−1, 1], as D
/// sees images.
pub fn generate_view(
    tape: &mut Tape<f32>,
    model: &PriorModel,
    cond: &Condition,
    rig: &Rig,
    theta: f32,
    samples: usize,
    rng: &mut ChaCha8Rng,
) -> Var {
    let s = rig.out_size as usize;
    let rays = camera_rays(&rig.camera(theta), &nerf::bound::SceneBound::OBJECT);
    let black = Array2::zeros((1, 3));
    let c = model.render_rays_with(tape, cond, &rays, &black, true, rng, samples).color;
    let img = tape.reshape(c, &[1, s, s, 3]);
    let img = tape.permute(img, &[0, 3, 1, 2]);
    let img = tape.mul_scalar(img, 2.0);
    tape.add_scalar(img, -1.0)
}

/// A discriminator with its weights and optimiser, for one joint D step.
pub(crate) struct JointD<'a> {
    pub disc: &'a Discriminator,
    pub params: &'a mut ParamStore<f32>,
    pub adam: &'a mut Adam<f32>,
}

impl JointD<'_> {
    /// One D step on one joint batch: `views`/`conds` are the real, generated
    /// and mismatched groups (`sizes` of each, in that order) on `t`, `real`
    /// the real views' leaf. GAN-CLS plus exact R1 on the reals; records the
    /// step's D loss, R1, D(real) and D(fake) in `stats`.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        self,
        mut t: Tape<f32>,
        real: Var,
        views: [Var; 3],
        conds: [Var; 3],
        thetas: &[f32],
        sizes: [usize; 3],
        r1_gamma: f64,
        stats: &mut AdversarialStats,
    ) -> Result<(), PriorError> {
        let [nr, nf, nm] = sizes;
        let (v, c) = (t.concat(&views, 0), t.concat(&conds, 0));
        let z = self.disc.forward_posed(&mut t, self.params, v, c, Some(thetas), true)?;
        let (zr, zf, zm) = (t.slice(z, 0, 0, nr), t.slice(z, 0, nr, nr + nf), t.slice(z, 0, nr + nf, nr + nf + nm));
        let loss = gan_cls_loss(&mut t, zr, zf, zm);
        let r1 = r1_exact(&mut t, zr, real, r1_gamma)?;
        let total = t.add(loss, r1);
        stats.d_loss = t.value(loss)[[]];
        stats.r1 = t.value(r1)[[]];
        stats.d_real = mean_sigmoid(t.value(zr));
        stats.d_fake = mean_sigmoid(t.value(zf));
        stats.reals_judged_real = t.value(zr).iter().filter(|&&z| z > 0.0).count();
        stats.fakes_judged_fake = t.value(zf).iter().filter(|&&z| z < 0.0).count();
        let value = t.value(total)[[]];
        let g = t.backward(total);
        if !value.is_finite() || !g.all_finite() {
            return Err(PriorError::Config(format!("non-finite discriminator loss {value}")));
        }
        self.adam.step(self.params, &g);
        Ok(())
    }
}

impl AcrossCars {
    /// A fresh D for the cars of `data` (every view of every car; the first
    /// is the canonical one), seeded by `seed`.
    pub fn new(cfg: AdversarialPrior, data: &PriorData, seed: u64) -> Result<AcrossCars, PriorError> {
        if data.cars.iter().any(|c| c.inputs.len() < 2) {
            return Err(PriorError::Config("the CS236 variant needs views other than the canonical one".into()));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0063_7332_3336);
        let mut d_params = ParamStore::new();
        let size = data.rig.out_size as usize;
        let disc_cfg = DiscConfig { image_size: size, pose_channels: true, ..DiscConfig::default() };
        let disc = Discriminator::new(disc_cfg, &mut d_params, "disc", &mut rng)
            .map_err(|e| PriorError::Config(format!("discriminator: {e}")))?;
        let mut d_adam = Adam::new(cfg.d_lr);
        d_adam.beta1 = 0.5;
        let cars = data
            .cars
            .iter()
            .map(|c| CarReals {
                canonical: to_nchw(&c.inputs[0].image.over([0.0; 3])),
                views: c.inputs[1..]
                    .iter()
                    .map(|v| (to_nchw(&v.image.over([0.0; 3])), ring_angle(&v.camera)))
                    .collect(),
            })
            .collect();
        Ok(AcrossCars {
            cfg,
            disc,
            d_params,
            d_adam,
            rng,
            cars,
            rig: data.rig.clone(),
            last: AdversarialStats::default(),
        })
    }

    /// A ring angle at least `pose_margin_deg` from 0° and 180°.
    fn pose(&mut self) -> f32 {
        let m = self.cfg.pose_margin_deg;
        let t = self.rng.gen_range(0.0f32..2.0 * (180.0 - 2.0 * m));
        if t < 180.0 - 2.0 * m {
            m + t
        } else {
            180.0 + m + t - (180.0 - 2.0 * m)
        }
    }

    /// The view of `cond` at `theta`, `(1, 3, H, W)` in [−1, 1], on `tape`.
    fn generate(&mut self, tape: &mut Tape<f32>, model: &PriorModel, cond: &Condition, theta: f32) -> Var {
        generate_view(tape, model, cond, &self.rig, theta, self.cfg.fake_samples, &mut self.rng)
    }

    /// One D step (GAN-CLS + exact R1, one joint batch) on the batch's cars
    /// against the generated views' values.
    fn d_step(&mut self, cars: &[usize], fakes: &ArrayD<f32>, thetas: &[f32]) -> Result<(), PriorError> {
        let fake_conds: Vec<ArrayD<f32>> = cars.iter().map(|&i| self.cars[i].canonical.clone()).collect();
        self.d_step_with(cars, fakes, &fake_conds, thetas)
    }

    /// [`AcrossCars::d_step`] with the generated views conditioned on `fake_conds`:
    /// their own cars' canonical views in training; the shortcut test also
    /// pairs them the old way, with a canonical view no real pair carries.
    fn d_step_with(
        &mut self,
        cars: &[usize],
        fakes: &ArrayD<f32>,
        fake_conds: &[ArrayD<f32>],
        thetas: &[f32],
    ) -> Result<(), PriorError> {
        let n = cars.len();
        let (mut rv, mut rc, mut rt, mut mc) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (k, &i) in cars.iter().enumerate() {
            let j = self.rng.gen_range(0..self.cars[i].views.len());
            let (view, theta) = &self.cars[i].views[j];
            rv.push(view.clone());
            rc.push(self.cars[i].canonical.clone());
            rt.push(*theta);
            // A mismatched pair: this real view with the next drawn car's canonical view.
            mc.push(self.cars[cars[(k + 1) % n]].canonical.clone());
        }
        let mut t = Tape::new();
        let real = t.leaf(stack(&rv));
        let views = [real, t.constant(fakes.clone()), t.constant(stack(&rv))];
        let conds = [t.constant(stack(&rc)), t.constant(stack(fake_conds)), t.constant(stack(&mc))];
        let all_thetas: Vec<f32> = [&rt[..], thetas, &rt[..]].concat();
        let d = JointD { disc: &self.disc, params: &mut self.d_params, adam: &mut self.d_adam };
        d.step(t, real, views, conds, &all_thetas, [n, n, n], self.cfg.r1_gamma, &mut self.last)
    }

    /// D's weights, Adam's moments and the stream, for the run's checkpoint.
    pub fn to_file(&self) -> TensorFile<f32> {
        let mut tensors = self.d_params.to_tensors("disc/");
        tensors.extend(self.d_adam.to_tensors(&self.d_params, "disc_adam/"));
        let mut metadata = HashMap::new();
        metadata.insert("disc_adam_t".into(), self.d_adam.t.to_string());
        metadata.insert("disc_rng_word_pos".into(), self.rng.get_word_pos().to_string());
        TensorFile { tensors, metadata }
    }

    /// Restores what [`AcrossCars::to_file`] wrote into `file` (read from `path`).
    pub fn load(&mut self, file: &TensorFile<f32>, path: &std::path::Path) -> Result<(), PriorError> {
        let num = |k: &str| -> Result<u128, PriorError> {
            file.metadata.get(k).and_then(|v| v.parse().ok()).ok_or_else(|| PriorError::File {
                path: path.into(),
                msg: format!("metadata {k} missing: not a CS236 prior checkpoint"),
            })
        };
        let (t, pos) = (num("disc_adam_t")? as u64, num("disc_rng_word_pos")?);
        self.d_params.load_tensors(file, "disc/", path)?;
        self.d_adam.load_tensors(&self.d_params, file, "disc_adam/", t, path)?;
        self.rng.set_word_pos(pos);
        Ok(())
    }
}

impl ExtraLoss for AcrossCars {
    /// Renders the generated views, steps D on them, and returns λ·eq. (1).
    fn term(
        &mut self,
        tape: &mut Tape<f32>,
        model: &PriorModel,
        conds: &[Condition],
        batch: &PriorBatch,
        _step: u64,
    ) -> Result<Var, PriorError> {
        let thetas: Vec<f32> = conds.iter().map(|_| self.pose()).collect();
        let fakes: Vec<Var> = conds.iter().zip(&thetas).map(|(c, &th)| self.generate(tape, model, c, th)).collect();
        let fake = tape.concat(&fakes, 0);
        self.d_step(&batch.cars, &tape.value(fake).clone(), &thetas)?;
        let fake_conds: Vec<ArrayD<f32>> = batch.cars.iter().map(|&i| self.cars[i].canonical.clone()).collect();
        let fc = tape.constant(stack(&fake_conds));
        let zf = self.disc.forward_posed(tape, &mut self.d_params, fake, fc, Some(&thetas), true)?;
        let g = generator_loss(tape, zf);
        self.last.g_loss = tape.value(g)[[]];
        Ok(tape.mul_scalar(g, self.cfg.adv_weight as f32))
    }
}

/// The CS236 variant as a run of the one run loop: progress, the loss CSV
/// (pixel and adversarial columns) and checkpoints holding both networks.
pub struct AcrossCarsRun<'a> {
    pub trainer: &'a mut PriorTrainer,
    pub cs236: &'a mut AcrossCars,
    /// The canonical-only cars the pixel loss sees.
    pub pixel: &'a PriorData,
}

impl Steps for AcrossCarsRun<'_> {
    type Stats = (PriorStats, AdversarialStats);
    fn done(&self) -> u64 {
        self.trainer.meta.step
    }
    fn step(&mut self) -> Result<Self::Stats, BoxError> {
        let s = self.trainer.step_with(self.pixel, Some(&mut *self.cs236))?;
        Ok((s, self.cs236.last))
    }
    fn save(&self, dir: &std::path::Path) -> Result<(), BoxError> {
        self.trainer.save_checkpoint_with(dir, self.cs236.to_file())?;
        Ok(())
    }
    fn csv_header(&self) -> &'static str {
        "step,pixel_loss,lr,d_loss,r1,g_loss,d_real,d_fake"
    }
    fn csv_cells(&self, (p, a): &Self::Stats) -> String {
        format!("{},{},{},{},{},{},{}", p.loss, p.lr, a.d_loss, a.r1, a.g_loss, a.d_real, a.d_fake)
    }
    fn message(&self, (p, a): &Self::Stats) -> String {
        format!(
            "pixel {:.5} D {:.3} G {:.3} D(real) {:.2} D(fake) {:.2}",
            p.loss, a.d_loss, a.g_loss, a.d_real, a.d_fake
        )
    }
}

/// A fresh or resumed CS236 trainer pair for `data` (all views): the prior
/// trainer with `train.adversarial` set, and its D.
pub fn across_cars_trainers(
    trainer: PriorTrainer,
    data: &PriorData,
    checkpoint: Option<(&TensorFile<f32>, &std::path::Path)>,
) -> Result<(PriorTrainer, AcrossCars), PriorError> {
    let cfg = trainer
        .meta
        .train
        .adversarial
        .clone()
        .ok_or_else(|| PriorError::Config("the CS236 variant needs train.adversarial settings".into()))?;
    let mut cs236 = AcrossCars::new(cfg, data, trainer.meta.train.seed)?;
    if let Some((file, path)) = checkpoint {
        cs236.load(file, path)?;
    }
    Ok((trainer, cs236))
}

#[cfg(test)]
#[path = "across_cars_tests.rs"]
pub(crate) mod tests;

#[cfg(test)]
#[path = "across_cars_shortcut_tests.rs"]
mod shortcut_tests;

//! One iteration of the paper's training flow (Fig. 2):
//!
//! 1. **D steps** ([`AdversarialTrainer::d_step`], `d_steps` of them, the
//!    D:G ratio) — real pairs of the train cars against the generator's
//!    views of the previous G step (detached, conditioned on the target's
//!    canonical view) and, with matching-aware pairing, mismatched pairs
//!    ([`crate::pairing`]): eq. (3) (GAN-CLS's form with mismatched pairs),
//!    plus R1 on the reals, exact by default.
//! 2. **G step** ([`AdversarialTrainer::g_step`]) — the pixel L2 on the
//!    supervised views (the canonical view, and its mirror at 180° with the
//!    symmetry assumption), plus λ × eq. (1) on `batch` views rendered at
//!    poses drawn on the ring, backpropagated through the whole batch on one
//!    tape or image by image ([`Backprop`]).
//!
//! Reusing the previous G step's views for the D step saves one render of
//! the whole batch per iteration (the costliest part); they are one Adam
//! step old. The first iteration therefore has no D step.
//!
//! G and D each own their parameter store and their Adam; a tape holds
//! both, and each optimizer updates only its own store. Images enter the
//! discriminator in [−1, 1].

use crate::config::{AdvConfig, R1};
use crate::discriminator::Discriminator;
use crate::error::TrainError;
use crate::loss::{discriminator_loss, gan_cls_loss, generator_loss, mean_sigmoid, r1_exact, r1_penalty};
use crate::pairing::{stack, to_nchw, Triples};
use crate::reals::RealView;
use autodiff::nn::ParamStore;
use autodiff::optim::Adam;
use autodiff::{Gradients, Tape, Var};
use geometry::image::Image;
use ndarray::{Array2, ArrayD};
use nerf::config::{FitConfig, Preset, TrainConfig};
use nerf::loss::pixel_loss;
use nerf::model::Model;
use nerf::rays::camera_rays;
use nerf::views::{sample_batch, supervised_views, whole_view, RayBatch, TrainView};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Losses of one iteration (`discriminator` and `r1` are NaN on the first,
/// which has no D step).
#[derive(Clone, Copy, Debug)]
pub struct AdvStats {
    pub pixel: f32,
    pub generator: f32,
    pub discriminator: f32,
    pub r1: f32,
    /// Mean D(real) and D(fake) probabilities of the last D step.
    pub d_real: f32,
    pub d_fake: f32,
    /// How many of the last D step's fakes it judged fake (logit < 0).
    pub fakes_judged_fake: usize,
    /// Where the iteration's wall time went.
    pub times: PhaseTimes,
}

/// Wall time of an iteration's phases (seconds), to show where a step's
/// time goes (`examples/adv_step_time.rs`).
#[derive(Clone, Copy, Debug, Default)]
pub struct PhaseTimes {
    /// The D steps (forward, R1 and backward), all `d_steps` of them.
    pub d_steps: f64,
    /// The G step's forward: the supervised views' pixel loss, the batch of
    /// generated views, and D on them.
    pub g_forward: f64,
    /// The G step's backward (and, per image, the re-renders it takes).
    pub g_backward: f64,
}

/// What the last D step measured.
#[derive(Clone, Copy, Debug)]
struct DStats {
    loss: f32,
    r1: f32,
    d_real: f32,
    d_fake: f32,
    /// How many of the fakes D judged fake (logit < 0).
    fakes_judged_fake: usize,
}

/// How the G step's gradient reaches the generator through the batch of views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backprop {
    /// The whole batch on one tape.
    Batched,
    /// Render all views without a tape, take D's gradient w.r.t. each image,
    /// re-render each with the same samples and push that gradient through:
    /// memory of one image instead of the batch, for one extra render.
    PerImage,
}

/// The target's supervised views, built once per canonical image.
struct Supervised {
    canonical: Image,
    views: Vec<TrainView>,
    batches: Vec<RayBatch>,
    /// The canonical view as D's condition, `(1, 3, H, W)`.
    condition: ArrayD<f32>,
}

/// Generator, discriminator, their optimizers and the random stream.
pub struct AdversarialTrainer {
    pub model: Model,
    /// The generator's training settings (its pixel loss and learning rate).
    pub train: TrainConfig,
    pub preset: Preset,
    pub seed: u64,
    pub disc: Discriminator,
    pub d_params: ParamStore<f32>,
    pub cfg: AdvConfig,
    pub(crate) g_adam: Adam<f32>,
    pub(crate) d_adam: Adam<f32>,
    pub step: u64,
    pub(crate) rng: ChaCha8Rng,
    /// The previous G step's views, conditions and poses (D's next fakes).
    pub(crate) fakes: Option<Triples>,
    supervised: Option<Supervised>,
}

fn check(loss: f32, grads: &Gradients<f32>, step: u64, who: &'static str) -> Result<(), TrainError> {
    if loss.is_finite() && grads.all_finite() {
        Ok(())
    } else {
        Err(TrainError::NonFinite { step, who })
    }
}

impl AdversarialTrainer {
    /// A fresh generator (`fit`) and discriminator (`adv`).
    pub fn new(fit: FitConfig, adv: AdvConfig) -> Result<Self, TrainError> {
        adv.validate()?;
        let model = Model::new(fit.model, fit.seed);
        let mut rng = ChaCha8Rng::seed_from_u64(fit.seed ^ 0x6469_7363);
        let mut d_params = ParamStore::new();
        let disc = Discriminator::new(adv.disc.clone(), &mut d_params, "disc", &mut rng)?;
        let g_adam = Adam::new(fit.train.lr_init);
        let mut d_adam = Adam::new(adv.d_lr);
        d_adam.beta1 = adv.d_beta1;
        Ok(AdversarialTrainer {
            model,
            train: fit.train,
            preset: fit.preset,
            seed: fit.seed,
            disc,
            d_params,
            cfg: adv,
            g_adam,
            d_adam,
            step: 0,
            rng,
            fakes: None,
            supervised: None,
        })
    }

    /// The generator's whole configuration, as a checkpoint stores it.
    pub fn fit_config(&self) -> FitConfig {
        FitConfig { preset: self.preset, model: self.model.cfg.clone(), train: self.train.clone(), seed: self.seed }
    }

    /// Starts the generator from another model's weights (the same
    /// layout), e.g. a pixel-loss fit to fine-tune (the paper's future work 4).
    pub fn init_generator_from(&mut self, other: &Model) -> Result<(), TrainError> {
        self.model.copy_weights_from(other).map_err(TrainError::Config)
    }

    /// A pose on the ring for an adversarial view, away from the supervised ones.
    pub(crate) fn adversarial_pose(&mut self) -> f32 {
        let m = self.cfg.pose_margin_deg;
        if self.cfg.symmetry {
            // Two arcs (m, 180 − m) and (180 + m, 360 − m).
            let t = self.rng.gen_range(0.0f32..2.0 * (180.0 - 2.0 * m));
            if t < 180.0 - 2.0 * m {
                m + t
            } else {
                180.0 + m + t - (180.0 - 2.0 * m)
            }
        } else {
            m + self.rng.gen_range(0.0f32..360.0 - 2.0 * m)
        }
    }

    /// `d_steps` D steps then one G step. `canonical` is the target's single
    /// view at pose 0; `reals` come from the dataset's train cars.
    pub fn step(&mut self, canonical: &Image, reals: &[RealView]) -> Result<AdvStats, TrainError> {
        if reals.is_empty() {
            return Err(TrainError::Config("adversarial training needs real views of other cars".into()));
        }
        self.prepare_supervised(canonical)?;
        // The occupancy grid (if the preset has one) follows G's field, as in a pixel fit.
        self.model.update_occupancy(self.step, &mut self.rng);
        let mut d = DStats { loss: f32::NAN, r1: f32::NAN, d_real: f32::NAN, d_fake: f32::NAN, fakes_judged_fake: 0 };
        let clock = std::time::Instant::now();
        if let Some(fakes) = self.fakes.take() {
            for _ in 0..self.cfg.d_steps {
                d = self.d_step(&fakes, reals)?;
            }
        }
        let mut times = PhaseTimes { d_steps: clock.elapsed().as_secs_f64(), ..PhaseTimes::default() };
        let (pixel, generator) = self.g_step(&mut times)?;
        self.step += 1;
        Ok(AdvStats {
            pixel,
            generator,
            discriminator: d.loss,
            r1: d.r1,
            d_real: d.d_real,
            d_fake: d.d_fake,
            fakes_judged_fake: d.fakes_judged_fake,
            times,
        })
    }

    /// Builds the supervised views once for a given canonical image.
    fn prepare_supervised(&mut self, canonical: &Image) -> Result<(), TrainError> {
        if self.supervised.as_ref().is_some_and(|s| s.canonical == *canonical) {
            return Ok(());
        }
        let views = supervised_views(&self.cfg.rig, canonical, 0.0, self.cfg.symmetry, self.train.weighted_beta)?;
        self.supervised = Some(Supervised {
            canonical: canonical.clone(),
            batches: views.iter().map(whole_view).collect(),
            views,
            condition: to_nchw(canonical),
        });
        Ok(())
    }

    /// One D step, eq. (3) (+ R1 on the reals): `batch` real pairs drawn
    /// from `reals` under the configured pairing, against the pending fakes
    /// (and mismatched pairs).
    fn d_step(&mut self, fakes: &Triples, reals: &[RealView]) -> Result<DStats, TrainError> {
        let target = self.supervised.as_ref().expect("prepared by step").condition.clone();
        let batch = crate::pairing::draw(self.cfg.pairing, self.cfg.batch, reals, &target, &mut self.rng);
        let real = &batch.real;
        let exact_r1 = self.cfg.r1_gamma > 0.0 && self.cfg.r1 == R1::Exact;
        let mut t = Tape::new();
        // The reals are a leaf only when R1 differentiates D's input gradient.
        let rv = if exact_r1 { t.leaf(real.views.clone()) } else { t.constant(real.views.clone()) };
        let rc = t.constant(real.conditions.clone());
        let mut groups = vec![(rv, rc, real.thetas.clone())];
        for g in std::iter::once(fakes).chain(batch.mismatched.as_ref()) {
            groups.push((t.constant(g.views.clone()), t.constant(g.conditions.clone()), g.thetas.clone()));
        }
        let logits = self.judge(&mut t, &groups)?;
        let (zr, zf) = (logits[0], logits[1]);
        let mut l = match logits.get(2) {
            Some(&zm) => gan_cls_loss(&mut t, zr, zf, zm),
            None => discriminator_loss(&mut t, zr, zf),
        };
        let mut s = DStats {
            loss: t.value(l)[[]],
            r1: f32::NAN,
            d_real: mean_sigmoid(t.value(zr)),
            d_fake: mean_sigmoid(t.value(zf)),
            fakes_judged_fake: t.value(zf).iter().filter(|&&z| z < 0.0).count(),
        };
        if self.cfg.r1_gamma > 0.0 {
            let r1 = if exact_r1 {
                r1_exact(&mut t, zr, rv, self.cfg.r1_gamma)?
            } else {
                let sigma = self.cfg.r1_sigma;
                let noise = ArrayD::from_shape_simple_fn(real.views.raw_dim(), || {
                    let n: f32 = StandardNormal.sample(&mut self.rng);
                    sigma as f32 * n
                });
                let pv = t.constant(&real.views + &noise);
                let zp = self.disc.forward_posed(&mut t, &mut self.d_params, pv, rc, Some(&real.thetas), true)?;
                r1_penalty(&mut t, zr, zp, sigma, self.cfg.r1_gamma)
            };
            s.r1 = t.value(r1)[[]];
            l = t.add(l, r1);
        }
        let total = t.value(l)[[]];
        let g = t.backward(l);
        check(total, &g, self.step, "discriminator")?;
        self.d_adam.step(&mut self.d_params, &g);
        Ok(s)
    }

    /// D's logits for each group of (views, conditions, poses): one forward
    /// over all groups (`joint_d_batch`, so batch norm sees one batch) or
    /// one forward each.
    fn judge(&mut self, t: &mut Tape<f32>, groups: &[(Var, Var, Vec<f32>)]) -> Result<Vec<Var>, TrainError> {
        if !self.cfg.joint_d_batch {
            return groups
                .iter()
                .map(|(v, c, th)| Ok(self.disc.forward_posed(t, &mut self.d_params, *v, *c, Some(th), true)?))
                .collect();
        }
        let views: Vec<Var> = groups.iter().map(|g| g.0).collect();
        let conds: Vec<Var> = groups.iter().map(|g| g.1).collect();
        let thetas: Vec<f32> = groups.iter().flat_map(|g| g.2.iter().copied()).collect();
        let (v, c) = (t.concat(&views, 0), t.concat(&conds, 0));
        let z = self.disc.forward_posed(t, &mut self.d_params, v, c, Some(&thetas), true)?;
        let mut start = 0;
        Ok(groups
            .iter()
            .map(|g| {
                let n = g.2.len();
                start += n;
                t.slice(z, 0, start - n, start)
            })
            .collect())
    }

    /// One G step: the mean pixel loss over the supervised views plus
    /// λ(step) × eq. (1) on `batch` views at adversarial poses. Returns
    /// (pixel loss, generator loss), and the forward and backward times in `times`.
    fn g_step(&mut self, times: &mut PhaseTimes) -> Result<(f32, f32), TrainError> {
        let clock = std::time::Instant::now();
        let b = self.cfg.batch;
        let mut t = Tape::new();
        let sup = self.supervised.as_ref().expect("prepared by step");
        let pixel = if self.cfg.whole_supervised_views {
            let mut pixel: Option<Var> = None;
            for batch in &sup.batches {
                let (l, _) = pixel_loss(&self.model, &self.train, &mut t, batch, &mut self.rng);
                pixel = Some(pixel.map_or(l, |p| t.add(p, l)));
            }
            // The mean over the supervised views, like the pixel-only fit's mean over their rays.
            t.mul_scalar(pixel.expect("at least the canonical view"), 1.0 / sup.batches.len() as f32)
        } else {
            // The pixel-only fit's sampler: the same rays per step as (a) and (a′).
            let batch = sample_batch(&sup.views, self.train.rays_per_step, &mut self.rng);
            pixel_loss(&self.model, &self.train, &mut t, &batch, &mut self.rng).0
        };
        let fake_cond = stack(&vec![sup.condition.clone(); b]);
        let thetas: Vec<f32> = (0..b).map(|_| self.adversarial_pose()).collect();
        let backprop = self.backprop();
        // Per image: the random stream before its render, to replay it exactly.
        let (fake, replay) = match backprop {
            Backprop::Batched => (self.render_batch(&mut t, &thetas), Vec::new()),
            Backprop::PerImage => {
                let (values, replay) = self.render_detached(&thetas);
                (t.leaf(stack(&values)), replay)
            }
        };
        let fc = t.constant(fake_cond.clone());
        let zf = self.disc.forward_posed(&mut t, &mut self.d_params, fake, fc, Some(&thetas), true)?;
        let adv = generator_loss(&mut t, zf);
        let weighted = t.mul_scalar(adv, self.cfg.weight_at(self.step) as f32);
        let total = t.add(pixel, weighted);
        let (pv, gv, tv) = (t.value(pixel)[[]], t.value(adv)[[]], t.value(total)[[]]);
        let next_fakes = Triples { views: t.value(fake).clone(), conditions: fake_cond, thetas: thetas.clone() };
        times.g_forward = clock.elapsed().as_secs_f64();
        let mut g = t.backward(total);
        if backprop == Backprop::PerImage {
            let d_fake = g.get(fake).expect("the views reach the loss").clone();
            drop(t);
            self.backprop_per_image(&mut g, &thetas, replay, &d_fake);
        }
        times.g_backward = clock.elapsed().as_secs_f64() - times.g_forward;
        check(tv, &g, self.step, "generator")?;
        self.fakes = Some(next_fakes);
        self.g_adam.lr = self.train.schedule().at(self.step);
        self.g_adam.step(&mut self.model.params, &g);
        Ok((pv, gv))
    }

    /// The backprop strategy: the configured one, or per image when the
    /// whole batch's activations would exceed ~8 GB.
    fn backprop(&self) -> Backprop {
        match self.cfg.per_image_backprop.unwrap_or_else(|| self.batch_activation_bytes() > 8e9) {
            true => Backprop::PerImage,
            false => Backprop::Batched,
        }
    }

    /// The generated views at `thetas`, concatenated on `tape`.
    fn render_batch(&mut self, tape: &mut Tape<f32>, thetas: &[f32]) -> Var {
        let images: Vec<Var> = thetas
            .iter()
            .map(|&theta| {
                let mut r = std::mem::replace(&mut self.rng, ChaCha8Rng::seed_from_u64(0));
                let v = self.render_view(tape, theta, &mut r);
                self.rng = r;
                v
            })
            .collect();
        tape.concat(&images, 0)
    }

    /// The generated views at `thetas` without a tape, and the random stream
    /// before each render (to replay it).
    fn render_detached(&mut self, thetas: &[f32]) -> (Vec<ArrayD<f32>>, Vec<ChaCha8Rng>) {
        let (mut values, mut replay) = (Vec::with_capacity(thetas.len()), Vec::with_capacity(thetas.len()));
        for &theta in thetas {
            replay.push(self.rng.clone());
            let mut r = self.rng.clone();
            let mut scratch = Tape::new();
            let v = scratch.no_grad(|st| {
                let img = self.render_view(st, theta, &mut r);
                st.value(img).clone()
            });
            self.rng = r;
            values.push(v);
        }
        (values, replay)
    }

    /// Pushes ∂L/∂image through each image's own re-render, one tape at a time.
    fn backprop_per_image(
        &self,
        g: &mut Gradients<f32>,
        thetas: &[f32],
        replay: Vec<ChaCha8Rng>,
        d_fake: &ArrayD<f32>,
    ) {
        for (k, (&theta, mut r)) in thetas.iter().zip(replay).enumerate() {
            let mut ti = Tape::new();
            let img = self.render_view(&mut ti, theta, &mut r);
            let cot = d_fake.slice_axis(ndarray::Axis(0), ndarray::Slice::from(k..k + 1)).to_owned();
            g.accumulate_params(ti.backward_with(img, cot));
        }
    }

    /// One generated view at `theta` on `tape`, `(1, 3, H, W)` in [−1, 1]:
    /// `fake_supersample`² rays a pixel, averaged (the reals are area-averaged).
    fn render_view(&self, tape: &mut Tape<f32>, theta: f32, rng: &mut ChaCha8Rng) -> Var {
        let s = self.cfg.rig.out_size as usize;
        let n = self.cfg.fake_supersample.max(1) as usize;
        let camera = self.cfg.rig.camera(theta);
        let camera = if n > 1 { camera.resized((s * n) as u32, (s * n) as u32) } else { camera };
        let rays = camera_rays(&camera, &self.model.cfg.bound);
        let black = Array2::zeros((1, 3));
        let c = self.model.render_rays(tape, &rays, &black, true, rng).last;
        let img = if n > 1 {
            // Row-major pixels of the (s·n)² image are (Y, dy, X, dx): average each n×n block.
            let blocks = tape.reshape(c.color, &[1, s, n, s, n, 3]);
            tape.mean_axes(blocks, &[2, 4], false)
        } else {
            tape.reshape(c.color, &[1, s, s, 3])
        };
        let img = tape.permute(img, &[0, 3, 1, 2]);
        let img = tape.mul_scalar(img, 2.0);
        tape.add_scalar(img, -1.0)
    }

    /// A rough size of the tape's activations for the whole batch of views:
    /// points × width × (depth + 2) layers × 4 bytes × 2 (values and gradients).
    pub(crate) fn batch_activation_bytes(&self) -> f64 {
        let c = &self.model.cfg;
        let rays = (self.cfg.batch
            * (self.cfg.rig.out_size as usize * self.cfg.fake_supersample.max(1) as usize).pow(2))
            as f64;
        let samples = c.coarse_samples + if c.fine_samples > 0 { c.coarse_samples + c.fine_samples } else { 0 };
        rays * samples as f64 * c.field.width as f64 * (c.field.depth + 2) as f64 * 8.0
    }
}

#[cfg(test)]
#[path = "train_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "shortcut_tests.rs"]
mod shortcut_tests;

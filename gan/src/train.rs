//! One iteration of the paper's training flow (Fig. 2), alternating:
//!
//! 1. **D steps** (`d_steps` of them, the D:G ratio) — real views (of other
//!    cars, unposed, each with its own canonical view as the condition)
//!    against the generator's views of the previous G step (detached,
//!    conditioned on the target's canonical view): eq. (3), plus the
//!    optional R1 penalty on the reals.
//! 2. **G step** — the pixel L2 on the canonical view (and on the mirrored
//!    canonical at 180° with the symmetry assumption), plus λ × eq. (1) on
//!    `batch` views rendered at poses drawn on the ring.
//!
//! Reusing the previous G step's views for the D step saves one render of
//! the whole batch per iteration (the costliest part); they are one Adam
//! step old. The first iteration therefore has no D step.
//!
//! Generator and discriminator share one `ParamStore` (one tape per step)
//! under the prefixes `coarse.`/`fine.` and `disc.`, each with its own Adam.
//! Images enter the discriminator in [−1, 1].

use crate::discriminator::{DiscConfig, Discriminator};
use crate::loss::{discriminator_loss, generator_loss, r1_penalty};
use autodiff::optim::Adam;
use autodiff::{Tape, Var};
use ndarray::{Array2, ArrayD};
use nerf::dataset::cars::ImagePipeline;
use nerf::fit::{FitConfig, Model, TrainView};
use nerf::image::Image;
use nerf::volume::camera_rays;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

pub use crate::checkpoint::TrainError;

/// The adversarial settings. Defaults (documented per field) are the
/// paper's where it gives one (batch 16, alternation, symmetry, the
/// discriminator's layout), DCGAN's for D's optimizer, and ours, measured,
/// where the paper is silent (λ, warm-up, R1, pose margin).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdvConfig {
    /// Generated views per G step, all 32×32 (the paper: 16).
    pub batch: usize,
    /// λ, the weight of eq. (1) against the pixel loss (default 0.01; the
    /// paper gives none, and at 0.05 with batch 16 the generator collapsed to
    /// an empty render in our runs — README).
    pub adv_weight: f64,
    /// Steps over which λ ramps linearly from 0 to `adv_weight` (default 50,
    /// so the pixel loss shapes the field before the discriminator pushes).
    pub adv_warmup: u64,
    /// Discriminator learning rate (default 2e-4, DCGAN's), constant.
    pub d_lr: f64,
    /// Discriminator Adam β₁ (default 0.5, DCGAN's).
    pub d_beta1: f64,
    /// D steps per G step, the D:G ratio (default 1, the paper's alternation).
    pub d_steps: usize,
    /// R1 weight γ on the real views (default 1, as GRAF; 0: off, as in the
    /// paper). It keeps the discriminator from winning outright (README).
    pub r1_gamma: f64,
    /// Noise scale σ of the finite-difference R1 estimate (images in [−1, 1]).
    pub r1_sigma: f64,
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
            pose_margin_deg: 20.0,
            symmetry: true,
            per_image_backprop: None,
            disc: DiscConfig::default(),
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

/// A real view for the discriminator and the canonical view of its car.
#[derive(Clone, Debug)]
pub struct RealView {
    pub image: Image,
    pub canonical: Image,
}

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
}

/// Generator, discriminator, their optimizers and the random stream.
pub struct AdversarialTrainer {
    pub model: Model,
    pub disc: Discriminator,
    pub cfg: AdvConfig,
    pub(crate) g_adam: Adam<f32>,
    pub(crate) d_adam: Adam<f32>,
    pub step: u64,
    pub(crate) rng: ChaCha8Rng,
    pipe: ImagePipeline,
    /// The previous G step's views and their conditions (D's next fakes).
    pub(crate) fakes: Option<(ArrayD<f32>, ArrayD<f32>)>,
}

/// An image as `(1, 3, H, W)` in [−1, 1].
pub fn to_nchw(img: &Image) -> ArrayD<f32> {
    let (w, h) = (img.width as usize, img.height as usize);
    ArrayD::from_shape_fn(vec![1, 3, h, w], |ix| 2.0 * img.data[ix[2] * w + ix[3]][ix[1]] - 1.0)
}

fn stack(images: &[ArrayD<f32>]) -> ArrayD<f32> {
    let views: Vec<_> = images.iter().map(|a| a.view()).collect();
    ndarray::concatenate(ndarray::Axis(0), &views).expect("same shapes")
}

fn mean_sigmoid(z: &ArrayD<f32>) -> f32 {
    z.iter().map(|&v| 1.0 / (1.0 + (-v).exp())).sum::<f32>() / z.len().max(1) as f32
}

impl AdversarialTrainer {
    /// A fresh generator (`fit`) and discriminator (`adv`).
    pub fn new(fit: FitConfig, adv: AdvConfig) -> Result<Self, TrainError> {
        adv.validate()?;
        let seed = fit.seed;
        let mut model = Model::new(fit);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6469_7363);
        let disc = Discriminator::new(adv.disc.clone(), &mut model.params, "disc", &mut rng)?;
        let g_adam = Adam::new(model.cfg.lr_init);
        let mut d_adam = Adam::new(adv.d_lr);
        d_adam.beta1 = adv.d_beta1;
        Ok(AdversarialTrainer {
            model,
            disc,
            cfg: adv,
            g_adam,
            d_adam,
            step: 0,
            rng,
            pipe: ImagePipeline::default(),
            fakes: None,
        })
    }

    /// Starts the generator from another model's weights (the same
    /// layout), e.g. a pixel-loss fit to fine-tune (the paper's future work 4).
    pub fn init_generator_from(&mut self, other: &Model) -> Result<(), TrainError> {
        for id in other.params.ids() {
            let name = other.params.name(id);
            let dst = self
                .model
                .params
                .id(name)
                .ok_or_else(|| TrainError::Config(format!("the generators differ: {name} is not in this one")))?;
            if self.model.params.value(dst).shape() != other.params.value(id).shape() {
                return Err(TrainError::Config(format!("the generators differ in the shape of {name}")));
            }
            *self.model.params.value_mut(dst) = other.params.value(id).clone();
        }
        Ok(())
    }

    /// A pose on the ring for an adversarial view, away from the supervised ones.
    fn adversarial_pose(&mut self) -> f32 {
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
    /// view at pose 0; `reals` come from the dataset of other cars.
    pub fn step(&mut self, canonical: &Image, reals: &[RealView]) -> Result<AdvStats, TrainError> {
        if reals.is_empty() {
            return Err(TrainError::Config("adversarial training needs real views of other cars".into()));
        }
        let b = self.cfg.batch;
        let cond = to_nchw(canonical);
        let (mut d_loss, mut r1_value, mut d_real, mut d_fake) = (f32::NAN, f32::NAN, f32::NAN, f32::NAN);
        if let Some((fake, fake_cond)) = self.fakes.take() {
            for _ in 0..self.cfg.d_steps {
                let picks: Vec<usize> = (0..b).map(|_| self.rng.gen_range(0..reals.len())).collect();
                let real = stack(&picks.iter().map(|&k| to_nchw(&reals[k].image)).collect::<Vec<_>>());
                let real_cond = stack(&picks.iter().map(|&k| to_nchw(&reals[k].canonical)).collect::<Vec<_>>());
                let mut t = Tape::new();
                let (rv, rc) = (t.constant(real.clone()), t.constant(real_cond));
                let (fv, fc) = (t.constant(fake.clone()), t.constant(fake_cond.clone()));
                let zr = self.disc.forward(&mut t, &mut self.model.params, rv, rc, true)?;
                let zf = self.disc.forward(&mut t, &mut self.model.params, fv, fc, true)?;
                let mut l = discriminator_loss(&mut t, zr, zf);
                d_loss = t.value(l)[[]];
                (d_real, d_fake) = (mean_sigmoid(t.value(zr)), mean_sigmoid(t.value(zf)));
                if self.cfg.r1_gamma > 0.0 {
                    let sigma = self.cfg.r1_sigma;
                    let noise = ArrayD::from_shape_simple_fn(real.raw_dim(), || {
                        let n: f32 = StandardNormal.sample(&mut self.rng);
                        sigma as f32 * n
                    });
                    let pv = t.constant(real + noise);
                    let zp = self.disc.forward(&mut t, &mut self.model.params, pv, rc, true)?;
                    let r1 = r1_penalty(&mut t, zr, zp, sigma, self.cfg.r1_gamma);
                    r1_value = t.value(r1)[[]];
                    l = t.add(l, r1);
                }
                let total = t.value(l)[[]];
                let g = t.backward(l);
                check(total, g.all_finite(), self.step, "discriminator")?;
                self.d_adam.step_where(&mut self.model.params, &g, |n| n.starts_with("disc."));
            }
        }
        // --- G step: pixel loss on the canonical (and mirrored 180°) view + λ·eq. (1).
        let mut t = Tape::new();
        let beta = self.model.cfg.weighted_beta;
        let mut views = vec![TrainView::new(&self.pipe.final_camera(0.0), canonical, beta)];
        if self.cfg.symmetry {
            views.push(TrainView::new(&self.pipe.final_camera(180.0), &canonical.mirrored(), beta));
        }
        let mut pixel: Option<Var> = None;
        for v in &views {
            let (l, _) = self.model.pixel_loss(&mut t, &v.rays, v.target.clone(), &v.alpha, &v.weights, &mut self.rng);
            pixel = Some(pixel.map_or(l, |p| t.add(p, l)));
        }
        // The mean over the supervised views, like the pixel-only fit's mean over their rays.
        let pixel = t.mul_scalar(pixel.expect("at least the canonical view"), 1.0 / views.len() as f32);
        let thetas: Vec<f32> = (0..b).map(|_| self.adversarial_pose()).collect();
        let per_image = self.cfg.per_image_backprop.unwrap_or_else(|| self.batch_activation_bytes() > 8e9);
        // Per image: the random stream before its render, to replay it exactly.
        let mut replay = Vec::new();
        let fake = if per_image {
            let mut values = Vec::with_capacity(b);
            for &theta in &thetas {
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
            t.leaf(stack(&values))
        } else {
            let images: Vec<Var> = thetas
                .iter()
                .map(|&theta| {
                    let mut r = std::mem::replace(&mut self.rng, ChaCha8Rng::seed_from_u64(0));
                    let v = self.render_view(&mut t, theta, &mut r);
                    self.rng = r;
                    v
                })
                .collect();
            t.concat(&images, 0)
        };
        let fake_cond = stack(&vec![cond; b]);
        let fc = t.constant(fake_cond.clone());
        let zf = self.disc.forward(&mut t, &mut self.model.params, fake, fc, true)?;
        let adv = generator_loss(&mut t, zf);
        let weighted = t.mul_scalar(adv, self.cfg.weight_at(self.step) as f32);
        let total = t.add(pixel, weighted);
        let (pv, gv, tv) = (t.value(pixel)[[]], t.value(adv)[[]], t.value(total)[[]]);
        let next_fakes = (t.value(fake).clone(), fake_cond);
        let mut g = t.backward(total);
        if per_image {
            // Push ∂L/∂image through each image's own render, one tape at a time.
            let d_fake = g.get(fake).expect("the views reach the loss").clone();
            drop(t);
            for (k, (&theta, mut r)) in thetas.iter().zip(replay).enumerate() {
                let mut ti = Tape::new();
                let img = self.render_view(&mut ti, theta, &mut r);
                let cot = d_fake.slice_axis(ndarray::Axis(0), ndarray::Slice::from(k..k + 1)).to_owned();
                g.accumulate_params(ti.backward_with(img, cot));
            }
        }
        check(tv, g.all_finite(), self.step, "generator")?;
        self.fakes = Some(next_fakes);
        self.g_adam.lr = self.model.cfg.schedule().at(self.step);
        self.g_adam.step_where(&mut self.model.params, &g, |n| !n.starts_with("disc."));
        self.step += 1;
        Ok(AdvStats { pixel: pv, generator: gv, discriminator: d_loss, r1: r1_value, d_real, d_fake })
    }
}

impl AdversarialTrainer {
    /// One generated view at `theta` on `tape`, `(1, 3, H, W)` in [−1, 1].
    fn render_view(&self, tape: &mut Tape<f32>, theta: f32, rng: &mut ChaCha8Rng) -> Var {
        let s = self.pipe.out_size as usize;
        let rays = camera_rays(&self.pipe.final_camera(theta));
        let black = Array2::zeros((1, 3));
        let (_, _, c) = self.model.render_rays(tape, &rays, &black, true, rng);
        let img = tape.reshape(c.color, &[1, s, s, 3]);
        let img = tape.permute(img, &[0, 3, 1, 2]);
        let img = tape.mul_scalar(img, 2.0);
        tape.add_scalar(img, -1.0)
    }

    /// A rough size of the tape's activations for the whole batch of views:
    /// points × width × (depth + 2) layers × 4 bytes × 2 (values and gradients).
    fn batch_activation_bytes(&self) -> f64 {
        let c = &self.model.cfg;
        let rays = (self.cfg.batch * (self.pipe.out_size as usize).pow(2)) as f64;
        let samples = c.coarse_samples + if c.fine_samples > 0 { c.coarse_samples + c.fine_samples } else { 0 };
        rays * samples as f64 * c.field.width as f64 * (c.field.depth + 2) as f64 * 8.0
    }
}

fn check(loss: f32, grads_finite: bool, step: u64, who: &'static str) -> Result<(), TrainError> {
    if loss.is_finite() && grads_finite {
        Ok(())
    } else {
        Err(TrainError::NonFinite { step, who })
    }
}

#[cfg(test)]
#[path = "train_tests.rs"]
mod tests;

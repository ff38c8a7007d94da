//! Fine-tuning a prior on its one input (the paper's future work 4, in
//! CodeNeRF's order): first the latent code alone — the condition tensor
//! (the global latent, or the pixel conditioning's projected map) — then
//! the field's weights with it, by the pixel loss on the input view — or on
//! the fit's `target`, a drawing's silhouette and fills — (and its
//! mirror at 180° − pose with the symmetry assumption, `rig::mirror_pose`).
//! Two regularisers (ours) keep the unsupervised views near the prior's: a
//! pull to the prior's *renders* — before fine-tuning, the prior renders the
//! car at the ring angles pose + 30°, 60°, …, 330° (with symmetry, not
//! within 15° of the mirror: ten angles for an input at 0°), and those renders
//! join the loss as views of weight `render_pull` — and an L2 pull to its
//! weights and code, `λ·mean((θ − θ₀)²)`. Without them the field drifts
//! back toward the per-scene smear.

use super::fitted::PriorFit;
use super::model::{Condition, PriorModel};
use super::PriorError;
use crate::render::Render;
use crate::views::{sample_batch, supervised_views, RayBatch, TrainView};
use autodiff::nn::ParamStore;
use autodiff::optim::Adam;
use autodiff::{Tape, Var};
use geometry::rig::Rig;
use ndarray::{Array2, ArrayD};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How a fit is fine-tuned (ours; defaults sized to ≤ 60 s on 2 cores at 32×32).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FineTuneConfig {
    /// Steps on the latent code alone, then on the weights with it.
    pub latent_steps: u64,
    pub weight_steps: u64,
    pub lr_latent: f64,
    pub lr_weights: f64,
    /// Rays per supervised view per step.
    pub rays_per_view: usize,
    /// Supervise the mirrored input at +180° too (Sec. 2.8).
    pub symmetry: bool,
    /// λ of the pull to the prior's weights and code (0: none).
    pub pull: f64,
    /// Weight of the prior's own renders at the unsupervised angles (0: none).
    #[serde(default)]
    pub render_pull: f64,
    pub seed: u64,
}

impl Default for FineTuneConfig {
    fn default() -> Self {
        FineTuneConfig {
            latent_steps: 50,
            weight_steps: 150,
            lr_latent: 1e-2,
            lr_weights: 1e-4,
            rays_per_view: 256,
            symmetry: true,
            pull: 0.0,
            render_pull: 1.0,
            seed: 0,
        }
    }
}

/// What fine-tuning reports.
#[derive(Clone, Debug, Serialize)]
pub struct FineTuneStats {
    pub steps: u64,
    pub first_loss: f32,
    pub last_loss: f32,
}

/// `λ·Σ(θ − θ₀)² / n` over every trainable parameter of `store`.
fn pull_term(tape: &mut Tape<f32>, store: &ParamStore<f32>, start: &[ArrayD<f32>], lambda: f64) -> Option<Var> {
    if lambda <= 0.0 {
        return None;
    }
    let n: usize = start.iter().map(|a| a.len()).sum();
    let mut total: Option<Var> = None;
    for (id, t0) in store.ids().zip(start) {
        let p = tape.param(store, id);
        let c = tape.constant(t0.clone());
        let d = tape.sub(p, c);
        let sq = tape.mul(d, d);
        let s = tape.sum(sq);
        total = Some(match total {
            Some(acc) => tape.add(acc, s),
            None => s,
        });
    }
    total.map(|t| tape.mul_scalar(t, (lambda / n as f64) as f32))
}

/// Two batches as one (rays in order).
fn concat_batches(a: RayBatch, b: RayBatch) -> RayBatch {
    let cat = |x: &Array2<f32>, y: &Array2<f32>| {
        ndarray::concatenate(ndarray::Axis(0), &[x.view(), y.view()]).expect("same width")
    };
    RayBatch {
        rays: a.rays.concat(&b.rays),
        target: cat(&a.target, &b.target),
        alpha: cat(&a.alpha, &b.alpha),
        weights: cat(&a.weights, &b.weights),
    }
}

/// A term added to the fine-tuning loss each step (the adversarial loss of
/// `prior-finetune-adversarial`, in `gan::prior::finetune`), rendered
/// on the step's tape from the fit's condition `cond`.
pub trait FineTuneTerm {
    fn term(
        &mut self,
        tape: &mut Tape<f32>,
        model: &PriorModel,
        cond: &Condition,
        step: u64,
    ) -> Result<Var, PriorError>;
}

/// Fine-tunes `fit` in place (its weights and its condition) on its input.
pub fn fine_tune(fit: &mut PriorFit, rig: &Rig, cfg: &FineTuneConfig) -> Result<FineTuneStats, PriorError> {
    fine_tune_with(fit, rig, cfg, None)
}

/// [`fine_tune`] with `extra`'s term added to the loss.
pub fn fine_tune_with(
    fit: &mut PriorFit,
    rig: &Rig,
    cfg: &FineTuneConfig,
    mut extra: Option<&mut dyn FineTuneTerm>,
) -> Result<FineTuneStats, PriorError> {
    let target = fit.target.as_ref().unwrap_or(&fit.input.image);
    let mut views = supervised_views(rig, target, fit.pose_deg, cfg.symmetry, None)?;
    let supervised = views.len();
    if cfg.render_pull > 0.0 {
        // Every 30° from the input, but not within 15° of its supervised mirror.
        let mirror = geometry::rig::mirror_pose(fit.pose_deg);
        let far_from_mirror = |a: f32| !cfg.symmetry || ((a - mirror + 180.0).rem_euclid(360.0) - 180.0).abs() >= 15.0;
        let angles = (1..12).map(|k| fit.pose_deg + 30.0 * k as f32).filter(|&a| far_from_mirror(a));
        for angle in angles {
            let cam = rig.camera(angle);
            let img = Render::render(fit, &cam).image;
            let mut v = TrainView::new(&cam, &img, None)?;
            v.weights.fill(cfg.render_pull as f32);
            views.push(v);
        }
    }
    let mut code = ParamStore::<f32>::new();
    let code_id = code.add("condition", fit.condition.clone().unwrap_or_else(|| fit.model.condition_value(&fit.input)));
    let start_code = vec![code.value(code_id).clone()];
    let start_weights: Vec<ArrayD<f32>> = fit.model.params.ids().map(|id| fit.model.params.value(id).clone()).collect();
    let (mut adam_code, mut adam_weights) = (Adam::new(cfg.lr_latent), Adam::new(cfg.lr_weights));
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6674);
    let mut tape = Tape::new();
    let total = cfg.latent_steps + cfg.weight_steps;
    let (mut first, mut last) = (f32::NAN, f32::NAN);
    for step in 0..total {
        let weights_too = step >= cfg.latent_steps;
        let mut batch = sample_batch(&views[..supervised], cfg.rays_per_view * supervised, &mut rng);
        if views.len() > supervised {
            let extra = sample_batch(&views[supervised..], cfg.rays_per_view * 2, &mut rng);
            batch = concat_batches(batch, extra);
        }
        tape.clear();
        let v = tape.param(&code, code_id);
        let cond = Condition::of(fit.model.cfg.conditioning, v, fit.input.camera);
        let n = batch.rays.len();
        let bg = Array2::from_shape_simple_fn((n, 3), || rng.gen_range(0.0f32..1.0));
        let target = &batch.target + &(&bg * &batch.alpha.mapv(|a| 1.0 - a));
        let c = fit.model.render_rays(&mut tape, &cond, &batch.rays, &bg, true, &mut rng);
        let tv = tape.constant(target.into_dyn());
        let w = batch.weights.clone().into_dyn();
        let pixel = tape.weighted_mse(c.color, tv, &w);
        let mut loss = pixel;
        if let Some(p) = pull_term(&mut tape, &code, &start_code, cfg.pull) {
            loss = tape.add(loss, p);
        }
        if weights_too {
            if let Some(p) = pull_term(&mut tape, &fit.model.params, &start_weights, cfg.pull) {
                loss = tape.add(loss, p);
            }
        }
        if let Some(e) = extra.as_deref_mut() {
            let t = e.term(&mut tape, &fit.model, &cond, step)?;
            loss = tape.add(loss, t);
        }
        let value = tape.value(pixel)[[]];
        let grads = tape.backward(loss);
        if !value.is_finite() || !grads.all_finite() {
            return Err(PriorError::NonFinite { step });
        }
        adam_code.step(&mut code, &grads);
        if weights_too {
            adam_weights.step(&mut fit.model.params, &grads);
        }
        if step == 0 {
            first = value;
        }
        last = value;
    }
    fit.condition = Some(code.value(code_id).clone());
    Ok(FineTuneStats { steps: total, first_loss: first, last_loss: last })
}

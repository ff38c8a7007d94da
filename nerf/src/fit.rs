//! Per-scene fitting with the pixel loss (the generator half of Fig. 2):
//! presets, the model (coarse and optional fine field), training views,
//! one training step, image rendering, and checkpoints.
//!
//! Loss: the pixel L2 of the coarse and (if any) fine renders, summed as in
//! JaxNeRF, or the paper's weighted L2 (eqs. 5–6) with `weighted_beta`.
//! Adam with JaxNeRF's log-linear learning-rate decay.

use crate::camera::Camera;
use crate::field::{Field, FieldConfig};
use crate::image::Image;
use crate::volume::{camera_rays, composite_over, merge_sorted, sample_pdf, sample_points, stratified, Rays};
use autodiff::io::TensorFile;
use autodiff::nn::ParamStore;
use autodiff::optim::{Adam, LrSchedule};
use autodiff::{Float, Tape, Var};
use ndarray::{Array2, Axis};
use rand::seq::SliceRandom;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A fitting problem, naming the file where there is one.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("{path}: {msg}")]
    Checkpoint { path: PathBuf, msg: String },
    #[error("{0}")]
    Config(String),
    #[error("non-finite loss or gradient at step {step}: the run stopped; the last checkpoint is kept")]
    NonFinite { step: u64 },
    #[error(transparent)]
    Autodiff(#[from] autodiff::Error),
}

/// Everything that defines a fit (saved in every checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitConfig {
    pub preset: String,
    pub field: FieldConfig,
    pub coarse_samples: usize,
    /// Fine samples (0: no fine network).
    pub fine_samples: usize,
    pub steps: u64,
    pub lr_init: f64,
    pub lr_final: f64,
    /// Rays per step drawn from all training pixels (0: every pixel).
    pub rays_per_step: usize,
    pub weighted_beta: Option<f32>,
    /// The background the images are composited on (black for our scenes).
    pub background: [f32; 3],
    /// Train over a random background colour per ray (targets re-composited
    /// from their alpha), so opacity is learned: over a black background
    /// alone, black fog and empty space give the same pixels and the
    /// silhouette is not determined. Off reproduces the paper's setting.
    pub random_background: bool,
    /// End rays at the far bound instead of JaxNeRF's δ = 1e10 behind the
    /// last sample (see `volume::composite_over`): with one view, nothing
    /// else teaches the field that the space behind the object is empty.
    pub open_far: bool,
    pub seed: u64,
}

impl FitConfig {
    /// `fast`: 4×64, 64 coarse samples, no fine net, lr 3e-3 → 3e-5, 1000
    /// steps of 1024 random rays (one 32×32 image's worth).
    /// `quick`: `fast` with 16 samples and 250 steps. `balanced`: 4×128, L = 10,
    /// 32 samples, 1000 steps (both chosen from `svrf sweep`'s Pareto fronts).
    /// `paper`: JaxNeRF's 8×256 coarse and fine, 64 + 128 samples, lr 5e-4 → 5e-6.
    pub fn preset(name: &str) -> Result<FitConfig, FitError> {
        match name {
            "fast" => Ok(FitConfig {
                preset: "fast".into(),
                field: FieldConfig::fast(),
                coarse_samples: 64,
                fine_samples: 0,
                steps: 1000,
                lr_init: 3e-3,
                lr_final: 3e-5,
                rays_per_step: 1024,
                weighted_beta: None,
                background: [0.0; 3],
                random_background: true,
                open_far: true,
                seed: 0,
            }),
            // From `svrf sweep`'s Pareto fronts (README): 16 samples cost half
            // the time of 64 for the same quality at 32×32; 250 steps.
            "quick" => {
                Ok(FitConfig { preset: "quick".into(), coarse_samples: 16, steps: 250, ..FitConfig::preset("fast")? })
            }
            // Width 128 and L = 10 buy most of the quality the sweep found; 32 samples.
            "balanced" => Ok(FitConfig {
                preset: "balanced".into(),
                field: FieldConfig { width: 128, l_xyz: 10, ..FieldConfig::fast() },
                coarse_samples: 32,
                ..FitConfig::preset("fast")?
            }),
            "paper" => Ok(FitConfig {
                preset: "paper".into(),
                field: FieldConfig::paper(),
                coarse_samples: 64,
                fine_samples: 128,
                steps: 2000,
                lr_init: 5e-4,
                lr_final: 5e-6,
                rays_per_step: 1024,
                weighted_beta: None,
                background: [0.0; 3],
                random_background: true,
                open_far: true,
                seed: 0,
            }),
            other => Err(FitError::Config(format!("unknown preset {other:?}: use quick, fast, balanced or paper"))),
        }
    }

    /// The learning-rate schedule.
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

/// One training image: its rays, target colours and eq. (6) weights.
pub struct TrainView {
    pub rays: Rays,
    /// (R, 3) target RGB, composited over black.
    pub target: Array2<f32>,
    /// (R, 1) target alpha.
    pub alpha: Array2<f32>,
    /// (R, 1) per-pixel weights of eq. (6) (ones when unweighted).
    pub weights: Array2<f32>,
}

impl TrainView {
    /// The view of `image` seen by `camera`. With `beta`, eq. (6):
    /// `wᵢ = (1 + β·[xᵢ ≠ 0]) / Σⱼ (1 + β·[xⱼ ≠ 0])`, times N so that β = 0
    /// gives the plain L2.
    pub fn new(camera: &Camera, image: &Image, beta: Option<f32>) -> TrainView {
        let rays = camera_rays(camera);
        let n = image.data.len();
        let target = Array2::from_shape_fn((n, 3), |(k, c)| image.data[k][c]);
        let raw: Vec<f32> = image
            .data
            .iter()
            .map(|p| 1.0 + beta.unwrap_or(0.0) * f32::from(u8::from(p[..3].iter().any(|&v| v > 1.0 / 255.0))))
            .collect();
        let sum: f32 = raw.iter().sum();
        let weights = Array2::from_shape_fn((n, 1), |(k, _)| raw[k] / sum * n as f32);
        let alpha = Array2::from_shape_fn((n, 1), |(k, _)| image.data[k][3]);
        TrainView { rays, target, alpha, weights }
    }
}

/// The radiance fields and their parameters, in f32 (the default) or f64
/// (the sweep's precision knob).
pub struct Model<F: Float = f32> {
    pub cfg: FitConfig,
    pub params: ParamStore<F>,
    coarse: Field,
    fine: Option<Field>,
}

/// A rendered image with its opacity and depth.
pub struct Rendered {
    /// RGB with alpha = accumulated opacity.
    pub image: Image,
    /// Expected depth, per pixel (row-major).
    pub depth: Vec<f32>,
}

impl Model<f32> {
    /// A freshly initialised f32 model (seeded by `cfg.seed`).
    pub fn new(cfg: FitConfig) -> Model {
        Model::with_precision(cfg)
    }
}

impl<F: Float> Model<F> {
    /// A freshly initialised model in precision `F` (seeded by `cfg.seed`).
    pub fn with_precision(cfg: FitConfig) -> Model<F> {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let mut params = ParamStore::new();
        let coarse = Field::new(cfg.field.clone(), &mut params, "coarse", &mut rng);
        let fine = (cfg.fine_samples > 0).then(|| Field::new(cfg.field.clone(), &mut params, "fine", &mut rng));
        Model { cfg, params, coarse, fine }
    }

    /// The last δ: JaxNeRF's 1e10, or (with `open_far`) the distance from the
    /// last sample to the far bound (the sample's own bin).
    fn last_delta(&self, rays: &Rays, t: &Array2<f32>) -> f32 {
        if self.cfg.open_far {
            (rays.far - t[[0, t.ncols() - 1]]).max(0.0) + 0.5 * (rays.far - rays.near) / t.ncols() as f32
        } else {
            crate::volume::LAST_DELTA
        }
    }

    /// Renders `rays` on `tape` over per-ray (or one) background colours:
    /// (coarse colour, fine colour, final composite). With `train`, samples
    /// are jittered and density noise (if configured) is added.
    pub fn render_rays(
        &self,
        tape: &mut Tape<F>,
        rays: &Rays,
        bg: &Array2<f32>,
        train: bool,
        rng: &mut ChaCha8Rng,
    ) -> (Var, Option<Var>, crate::volume::Composite) {
        let t = stratified(rays.len(), self.cfg.coarse_samples, rays.near, rays.far, train, rng);
        let (pts, dirs) = sample_points::<F>(rays, &t);
        let out = self.coarse.forward(tape, &self.params, &pts, &dirs, train.then_some(rng as &mut dyn rand::RngCore));
        let c = composite_over(tape, out.sigma, out.rgb, &t, rays, bg, self.last_delta(rays, &t));
        let Some(fine) = &self.fine else { return (c.color, None, c) };
        // Hierarchical sampling from the coarse weights (positions carry no gradient).
        let w = tape.value(c.weights).view().into_dimensionality::<ndarray::Ix2>().expect("2-D").mapv(to_f32);
        let s = t.ncols();
        let mids = Array2::from_shape_fn((t.nrows(), s - 1), |(r, k)| 0.5 * (t[[r, k]] + t[[r, k + 1]]));
        let inner = w.slice(ndarray::s![.., 1..s - 1]).to_owned();
        let tf = merge_sorted(&t, &sample_pdf(&mids, &inner, self.cfg.fine_samples, train, rng));
        let (pts, dirs) = sample_points::<F>(rays, &tf);
        let out = fine.forward(tape, &self.params, &pts, &dirs, train.then_some(rng as &mut dyn rand::RngCore));
        let f = composite_over(tape, out.sigma, out.rgb, &tf, rays, bg, self.last_delta(rays, &tf));
        (c.color, Some(f.color), f)
    }

    /// The pixel loss of `rays` against `target` (composited over black)
    /// with its `alpha` and eq. (6) `weights`: L2 (or weighted L2) of the
    /// coarse render plus the fine one, over a random background per ray
    /// when configured. Returns (total loss, loss of the final render).
    pub fn pixel_loss(
        &self,
        tape: &mut Tape<F>,
        rays: &Rays,
        mut target: Array2<f32>,
        alpha: &Array2<f32>,
        weights: &Array2<f32>,
        rng: &mut ChaCha8Rng,
    ) -> (Var, Var) {
        let cfg = &self.cfg;
        let bg = if cfg.random_background {
            let bg = Array2::from_shape_simple_fn((rays.len(), 3), || rng.gen_range(0.0f32..1.0));
            // target over black + (1 − α)·bg: the same image over bg.
            target = &target + &(&bg * &alpha.mapv(|a| 1.0 - a));
            bg
        } else {
            Array2::from_shape_fn((1, 3), |(_, c)| cfg.background[c])
        };
        let (coarse, fine, _) = self.render_rays(tape, rays, &bg, true, rng);
        let tv = tape.constant(target.mapv(|v| F::c(v as f64)).into_dyn());
        let w = weights.mapv(|v| F::c(v as f64)).into_dyn();
        let weighted = cfg.weighted_beta.is_some();
        let loss_of = |t: &mut Tape<F>, c: Var| if weighted { t.weighted_mse(c, tv, &w) } else { t.mse(c, tv) };
        let lc = loss_of(tape, coarse);
        match fine {
            Some(f) => {
                let lf = loss_of(tape, f);
                (tape.add(lc, lf), lf)
            }
            None => (lc, lc),
        }
    }

    /// Renders a whole image without recording gradients, in chunks of rays.
    pub fn render(&self, camera: &Camera) -> Rendered {
        let rays = camera_rays(camera);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let bg = Array2::from_shape_fn((1, 3), |(_, c)| self.cfg.background[c]);
        let (mut rgb, mut acc, mut depth) = (Vec::new(), Vec::new(), Vec::new());
        for chunk in (0..rays.len()).collect::<Vec<_>>().chunks(2048) {
            let sub = rays.select(chunk);
            let mut tape = Tape::new();
            tape.no_grad(|t| {
                let (_, _, c) = self.render_rays(t, &sub, &bg, false, &mut rng);
                rgb.extend(t.value(c.color).iter().map(|&v| to_f32(v)));
                acc.extend(t.value(c.opacity).iter().map(|&v| to_f32(v)));
                depth.extend(t.value(c.depth).iter().map(|&v| to_f32(v)));
            });
        }
        let data = (0..rays.len())
            .map(|k| [rgb[3 * k], rgb[3 * k + 1], rgb[3 * k + 2], acc[k]].map(|v| v.clamp(0.0, 1.0)))
            .collect();
        Rendered { image: Image { width: camera.width, height: camera.height, data }, depth }
    }
}

/// Loss and PSNR of one step.
#[derive(Clone, Copy, Debug)]
pub struct StepStats {
    pub loss: f32,
    pub psnr: f32,
    pub lr: f64,
}

fn to_f32<F: Float>(v: F) -> f32 {
    v.to_f32().unwrap_or(f32::NAN)
}

/// A model with its optimizer, step counter and random stream.
pub struct Trainer<F: Float = f32> {
    pub model: Model<F>,
    adam: Adam<F>,
    pub step: u64,
    rng: ChaCha8Rng,
    tape: Tape<F>,
}

impl<F: Float> Trainer<F> {
    /// A fresh trainer in precision `F`.
    pub fn with_precision(cfg: FitConfig) -> Trainer<F> {
        let seed = cfg.seed;
        Trainer {
            model: Model::with_precision(cfg),
            adam: Adam::new(0.0),
            step: 0,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x7261_7973),
            tape: Tape::new(),
        }
    }

    /// One Adam step on rays drawn from `views`.
    pub fn step(&mut self, views: &[TrainView]) -> Result<StepStats, FitError> {
        let (rays, target, alpha, weights) = gather(views, self.model.cfg.rays_per_step, &mut self.rng);
        let lr = self.model.cfg.schedule().at(self.step);
        self.tape.clear();
        let (loss, last) = self.model.pixel_loss(&mut self.tape, &rays, target, &alpha, &weights, &mut self.rng);
        let loss_value = to_f32(self.tape.value(loss)[[]]);
        let last_value = to_f32(self.tape.value(last)[[]]);
        let grads = self.tape.backward(loss);
        if !loss_value.is_finite() || !grads.all_finite() {
            return Err(FitError::NonFinite { step: self.step });
        }
        self.adam.lr = lr;
        self.adam.step(&mut self.model.params, &grads);
        self.step += 1;
        Ok(StepStats { loss: loss_value, psnr: -10.0 * last_value.max(1e-10).log10(), lr })
    }
}

impl Trainer<f32> {
    /// A fresh f32 trainer.
    pub fn new(cfg: FitConfig) -> Trainer {
        Trainer::with_precision(cfg)
    }

    /// Writes `dir/checkpoint.safetensors` atomically: weights, Adam state,
    /// step, configuration and the random stream's position.
    pub fn save(&self, dir: &Path) -> Result<PathBuf, FitError> {
        write_checkpoint(dir, &self.model, Some(&self.adam), self.step, self.rng.get_word_pos())
    }

    /// Restores a trainer from `dir/checkpoint.safetensors`.
    pub fn load(dir: &Path) -> Result<Trainer, FitError> {
        let path = dir.join("checkpoint.safetensors");
        if !path.is_file() {
            return Err(FitError::Checkpoint { path, msg: "no checkpoint here (nothing to resume)".into() });
        }
        let file = TensorFile::<f32>::load(&path)?;
        let fail = |msg: String| FitError::Checkpoint { path: path.clone(), msg };
        let meta = |k: &str| {
            file.metadata.get(k).cloned().ok_or_else(|| fail(format!("metadata {k} missing (not an svrf checkpoint?)")))
        };
        if meta("format")? != "svrf-fit-1" {
            return Err(fail("unknown checkpoint format".into()));
        }
        let cfg: FitConfig = serde_json::from_str(&meta("config")?).map_err(|e| fail(format!("bad config: {e}")))?;
        let num = |k: &str| -> Result<u64, FitError> {
            meta(k)?.parse::<u64>().map_err(|_| fail(format!("metadata {k} is not a number")))
        };
        let (step, adam_t) = (num("step")?, num("adam_t")?);
        let word_pos: u128 = meta("rng_word_pos")?.parse().map_err(|_| fail("bad rng position".into()))?;
        let mut tr = Trainer::new(cfg);
        tr.model.params.load_tensors(&file, "param/", &path)?;
        tr.adam.load_tensors(&tr.model.params, &file, "adam/", adam_t, &path)?;
        tr.step = step;
        tr.rng.set_word_pos(word_pos);
        Ok(tr)
    }

    /// Loads only the model of a checkpoint, checking it is of `preset` when given.
    pub fn load_model(dir: &Path, preset: Option<&str>) -> Result<Model, FitError> {
        let tr = Trainer::load(dir)?;
        if let Some(p) = preset.filter(|p| *p != tr.model.cfg.preset) {
            return Err(FitError::Checkpoint {
                path: dir.join("checkpoint.safetensors"),
                msg: format!("checkpoint is of preset {}, not {p}", tr.model.cfg.preset),
            });
        }
        Ok(tr.model)
    }
}

/// Writes a checkpoint of `model` (and its optimizer, if any) atomically to
/// `dir/checkpoint.safetensors`; `svrf render`, `eval` and `--resume` read it.
pub fn write_checkpoint(
    dir: &Path,
    model: &Model,
    adam: Option<&Adam<f32>>,
    step: u64,
    rng_word_pos: u128,
) -> Result<PathBuf, FitError> {
    let path = dir.join("checkpoint.safetensors");
    checkpoint_contents(model, adam, step, rng_word_pos).save(&path)?;
    Ok(path)
}

/// What [`write_checkpoint`] writes, for callers that add their own state
/// (the adversarial trainer adds the discriminator's optimizer).
pub fn checkpoint_contents(model: &Model, adam: Option<&Adam<f32>>, step: u64, rng_word_pos: u128) -> TensorFile<f32> {
    let mut tensors = model.params.to_tensors("param/");
    if let Some(a) = adam {
        tensors.extend(a.to_tensors(&model.params, "adam/"));
    }
    let mut metadata = HashMap::new();
    metadata.insert("format".into(), "svrf-fit-1".into());
    metadata.insert("step".into(), step.to_string());
    metadata.insert("adam_t".into(), adam.map(|a| a.t).unwrap_or(0).to_string());
    metadata.insert("rng_word_pos".into(), rng_word_pos.to_string());
    metadata.insert("config".into(), serde_json::to_string(&model.cfg).expect("serialisable"));
    TensorFile { tensors, metadata }
}

/// All pixels of all views, or `n` of them drawn without replacement:
/// rays, target colours, target alphas, eq. (6) weights.
fn gather(views: &[TrainView], n: usize, rng: &mut ChaCha8Rng) -> (Rays, Array2<f32>, Array2<f32>, Array2<f32>) {
    let cat = |f: &dyn Fn(&TrainView) -> ndarray::ArrayView2<f32>| {
        let parts: Vec<_> = views.iter().map(f).collect();
        ndarray::concatenate(Axis(0), &parts).expect("same widths")
    };
    let rays = Rays {
        origins: cat(&|v| v.rays.origins.view()),
        dirs: cat(&|v| v.rays.dirs.view()),
        near: views[0].rays.near,
        far: views[0].rays.far,
    };
    let (target, alpha, weights) = (cat(&|v| v.target.view()), cat(&|v| v.alpha.view()), cat(&|v| v.weights.view()));
    if n == 0 || n >= rays.len() {
        return (rays, target, alpha, weights);
    }
    let mut idx: Vec<usize> = (0..rays.len()).collect();
    idx.shuffle(rng);
    idx.truncate(n);
    (rays.select(&idx), target.select(Axis(0), &idx), alpha.select(Axis(0), &idx), weights.select(Axis(0), &idx))
}

/// The depth channel as a grey image normalised to [near, far] (near is white).
pub fn depth_image(r: &Rendered, near: f32, far: f32) -> Image {
    let data = r
        .depth
        .iter()
        .zip(&r.image.data)
        .map(|(&d, p)| {
            let v =
                if p[3] > 0.05 { (1.0 - ((d / p[3].max(1e-6)) - near) / (far - near)).clamp(0.0, 1.0) } else { 0.0 };
            [v, v, v, 1.0]
        })
        .collect();
    Image { width: r.image.width, height: r.image.height, data }
}

/// The opacity channel as a grey image.
pub fn opacity_image(r: &Rendered) -> Image {
    let data = r.image.data.iter().map(|p| [p[3], p[3], p[3], 1.0]).collect();
    Image { width: r.image.width, height: r.image.height, data }
}

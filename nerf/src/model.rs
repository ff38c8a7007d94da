//! The model: the radiance field (coarse and optional fine network) and how
//! it renders rays — stratified samples → field → composite, then
//! hierarchical samples from the coarse weights → fine field → composite —
//! and whole images, with their depth and opacity.

use crate::composite::{composite_over, Composite, LastDelta};
use crate::config::ModelConfig;
use crate::field::Field;
use crate::occupancy::OccupancyGrid;
use crate::rays::{camera_rays, Rays};
use crate::sampling::{merge_sorted, sample_pdf, sample_points, stratified};
use autodiff::nn::ParamStore;
use autodiff::{Float, Tape, Var};
use geometry::camera::Camera;
use geometry::image::Image;
use ndarray::{Array2, ArrayD, Axis};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicU64, Ordering};

/// The radiance fields and their parameters, in f32 (the default) or f64
/// (the sweep's precision knob).
pub struct Model<F: Float = f32> {
    pub cfg: ModelConfig,
    pub params: ParamStore<F>,
    coarse: Field,
    fine: Option<Field>,
    /// The grid that skips empty space (`cfg.occupancy`).
    pub occupancy: Option<OccupancyGrid>,
    /// Samples the field was evaluated at, and rays rendered, since the
    /// last [`Model::take_sample_counts`].
    counts: [AtomicU64; 2],
}

/// A rendered image with its opacity and depth.
pub struct Rendered {
    /// RGB with alpha = accumulated opacity.
    pub image: Image,
    /// Expected depth, per pixel (row-major).
    pub depth: Vec<f32>,
}

/// What [`Model::render_rays`] puts on the tape.
pub struct RayColours {
    /// (R, 3) colour of the coarse network.
    pub coarse: Var,
    /// (R, 3) colour of the fine network, if there is one.
    pub fine: Option<Var>,
    /// The final composite (the fine one if any), with opacity, depth, weights.
    pub last: Composite,
}

impl Model<f32> {
    /// A freshly initialised f32 model, its weights drawn from `seed`.
    pub fn new(cfg: ModelConfig, seed: u64) -> Model {
        Model::with_precision(cfg, seed)
    }
}

pub(crate) fn to_f32<F: Float>(v: F) -> f32 {
    v.to_f32().unwrap_or(f32::NAN)
}

impl<F: Float> Model<F> {
    /// A freshly initialised model in precision `F`, its weights drawn from `seed`.
    pub fn with_precision(cfg: ModelConfig, seed: u64) -> Model<F> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = ParamStore::new();
        let coarse = Field::new(cfg.field.clone(), &mut params, "coarse", &mut rng);
        let fine = (cfg.fine_samples > 0).then(|| Field::new(cfg.field.clone(), &mut params, "fine", &mut rng));
        let occupancy = cfg.occupancy.map(|o| OccupancyGrid::new(o, &mut params));
        Model { cfg, params, coarse, fine, occupancy, counts: Default::default() }
    }

    /// (samples evaluated, rays rendered) since the last call: the samples
    /// per ray that the occupancy grid and early stopping leave.
    pub fn take_sample_counts(&self) -> (u64, u64) {
        (self.counts[0].swap(0, Ordering::Relaxed), self.counts[1].swap(0, Ordering::Relaxed))
    }

    /// The field at samples `t` of `rays`: σ `(R·S, 1)` and rgb `(R·S, 3)`.
    /// With an active occupancy grid only the samples in occupied cells are
    /// evaluated (and, while recording gradients with early stopping, only
    /// those their ray still sees); the others get σ = 0 and rgb = 0.
    fn field_at_samples(
        &self,
        tape: &mut Tape<F>,
        field: &Field,
        rays: &Rays,
        t: &Array2<f32>,
        train: bool,
        rng: &mut ChaCha8Rng,
    ) -> (Var, Var) {
        let (pts, dirs) = sample_points::<F>(rays, t, &self.cfg.bound);
        let n = pts.nrows();
        let live = self.live_samples(tape.grad_enabled(), field, rays, t, &pts, &dirs);
        self.counts[0].fetch_add(live.as_ref().map_or(n, Vec::len) as u64, Ordering::Relaxed);
        self.counts[1].fetch_add(rays.len() as u64, Ordering::Relaxed);
        let noise = train.then_some(rng as &mut dyn rand::RngCore);
        let Some(idx) = live else {
            let out = field.forward(tape, &self.params, &pts, &dirs, noise);
            return (out.sigma, out.rgb);
        };
        if idx.is_empty() {
            return (tape.constant(ArrayD::zeros(vec![n, 1])), tape.constant(ArrayD::zeros(vec![n, 3])));
        }
        let (p, d) = (pts.select(Axis(0), &idx), dirs.select(Axis(0), &idx));
        let out = field.forward(tape, &self.params, &p, &d, noise);
        (tape.scatter_rows(out.sigma, &idx, n), tape.scatter_rows(out.rgb, &idx, n))
    }

    /// The samples worth evaluating, or `None` for all of them (no grid, or
    /// before its first update). Early stopping (with `recording`) takes σ
    /// from a pass without gradients and drops every sample behind which
    /// the transmittance `exp(−Σ_{j<i} σⱼδⱼ)` is below `early_stop`: its
    /// weight, and so its gradient, is below that too.
    fn live_samples(
        &self,
        recording: bool,
        field: &Field,
        rays: &Rays,
        t: &Array2<f32>,
        pts: &Array2<F>,
        dirs: &Array2<F>,
    ) -> Option<Vec<usize>> {
        let grid = self.occupancy.as_ref().filter(|g| g.is_active(&self.params))?;
        let mask = grid.mask(&self.params, pts);
        let idx: Vec<usize> = (0..pts.nrows()).filter(|&i| mask[i]).collect();
        if !(recording && grid.cfg.early_stop > 0.0) || idx.is_empty() {
            return Some(idx);
        }
        let sigma_live = self.sigma_at(field, &pts.select(Axis(0), &idx), &dirs.select(Axis(0), &idx));
        let mut sigma = vec![0.0f64; pts.nrows()];
        for (&i, s) in idx.iter().zip(sigma_live) {
            sigma[i] = s.f64().max(0.0);
        }
        let (s, log_eps) = (t.ncols(), (grid.cfg.early_stop as f64).ln());
        let mut keep = mask;
        for ray in 0..t.nrows() {
            let d = rays.dirs.row(ray);
            let norm = d.dot(&d).sqrt() as f64;
            let mut optical = 0.0;
            for k in 0..s {
                keep[ray * s + k] &= -optical >= log_eps;
                if k + 1 < s {
                    optical += sigma[ray * s + k] * (t[[ray, k + 1]] - t[[ray, k]]) as f64 * norm;
                }
            }
        }
        Some(idx.into_iter().filter(|&i| keep[i]).collect())
    }

    /// σ of `field` at field-frame points, without noise or gradients.
    fn sigma_at(&self, field: &Field, pts: &Array2<F>, dirs: &Array2<F>) -> Vec<F> {
        let mut tape = Tape::new();
        tape.no_grad(|t| {
            let out = field.forward(t, &self.params, pts, dirs, None);
            t.value(out.sigma).iter().copied().collect()
        })
    }

    /// Before training step `step`: updates the occupancy grid (if any)
    /// when its schedule says so, from the rendering field's σ at one
    /// jittered point per cell. Every trainer calls this once a step.
    pub fn update_occupancy(&mut self, step: u64, rng: &mut ChaCha8Rng) {
        let Some(grid) = self.occupancy.clone().filter(|g| g.due(step)) else { return };
        let pts = grid.probe_points::<F>(rng);
        let dirs = Array2::from_shape_fn(pts.dim(), |(_, c)| if c == 2 { F::one() } else { F::zero() });
        let field = self.fine.as_ref().unwrap_or(&self.coarse);
        let mut sigma = Vec::with_capacity(pts.nrows());
        for start in (0..pts.nrows()).step_by(16384) {
            let end = (start + 16384).min(pts.nrows());
            let s = ndarray::s![start..end, ..];
            sigma.extend(self.sigma_at(field, &pts.slice(s).to_owned(), &dirs.slice(s).to_owned()));
        }
        grid.update(&mut self.params, &sigma);
    }

    /// The last δ: JaxNeRF's 1e10, or (with `open_far`) the distance from
    /// each ray's last sample to its far bound (plus half the sample's bin).
    fn last_delta(&self) -> LastDelta {
        if self.cfg.open_far {
            LastDelta::ToFar
        } else {
            LastDelta::Infinite
        }
    }

    /// Renders `rays` on `tape` over per-ray (or one) background colours.
    /// With `train`, samples are jittered and density noise (if configured)
    /// is added.
    pub fn render_rays(
        &self,
        tape: &mut Tape<F>,
        rays: &Rays,
        bg: &Array2<f32>,
        train: bool,
        rng: &mut ChaCha8Rng,
    ) -> RayColours {
        let t = stratified(rays, self.cfg.coarse_samples, train, rng);
        let (sigma, rgb) = self.field_at_samples(tape, &self.coarse, rays, &t, train, rng);
        let c = composite_over(tape, sigma, rgb, &t, rays, bg, self.last_delta());
        let Some(fine) = &self.fine else { return RayColours { coarse: c.color, fine: None, last: c } };
        // Hierarchical sampling from the coarse weights (positions carry no gradient).
        let w = tape.value(c.weights).view().into_dimensionality::<ndarray::Ix2>().expect("2-D").mapv(to_f32);
        let s = t.ncols();
        let mids = Array2::from_shape_fn((t.nrows(), s - 1), |(r, k)| 0.5 * (t[[r, k]] + t[[r, k + 1]]));
        let inner = w.slice(ndarray::s![.., 1..s - 1]).to_owned();
        let tf = merge_sorted(&t, &sample_pdf(&mids, &inner, self.cfg.fine_samples, train, rng));
        let (sigma, rgb) = self.field_at_samples(tape, fine, rays, &tf, train, rng);
        let f = composite_over(tape, sigma, rgb, &tf, rays, bg, self.last_delta());
        RayColours { coarse: c.color, fine: Some(f.color), last: f }
    }

    /// [`Model::render`]'s body, compiled once a precision (`crate::precision`).
    pub(crate) fn render_body(&self, camera: &Camera) -> Rendered {
        let rays = camera_rays(camera, &self.cfg.bound);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let bg = Array2::from_shape_fn((1, 3), |(_, c)| self.cfg.background[c]);
        let (mut rgb, mut acc, mut depth) = (Vec::new(), Vec::new(), Vec::new());
        for chunk in (0..rays.len()).collect::<Vec<_>>().chunks(2048) {
            let sub = rays.select(chunk);
            let mut tape = Tape::new();
            tape.no_grad(|t| {
                let c = self.render_rays(t, &sub, &bg, false, &mut rng).last;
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

    /// [`Model::query`]'s body, compiled once a precision (`crate::precision`).
    pub(crate) fn query_body(&self, points: &Array2<f32>, dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>) {
        let field = self.fine.as_ref().unwrap_or(&self.coarse);
        let (centre, scale) = (self.cfg.bound.centre, self.cfg.bound.scale());
        let points = Array2::from_shape_fn(points.dim(), |(p, c)| (points[[p, c]] - centre[c]) * scale);
        let (mut sigma, mut rgb) = (Vec::with_capacity(points.nrows()), Vec::with_capacity(points.nrows()));
        for start in (0..points.nrows()).step_by(8192) {
            let end = (start + 8192).min(points.nrows());
            let p = points.slice(ndarray::s![start..end, ..]).mapv(|v| F::from(v).unwrap_or(F::nan()));
            let d = dirs.slice(ndarray::s![start..end, ..]).mapv(|v| F::from(v).unwrap_or(F::nan()));
            let mut tape = Tape::new();
            tape.no_grad(|t| {
                let out = field.forward(t, &self.params, &p, &d, None);
                sigma.extend(t.value(out.sigma).iter().map(|&v| to_f32(v)));
                let c: Vec<f32> = t.value(out.rgb).iter().map(|&v| to_f32(v)).collect();
                rgb.extend(c.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
            });
        }
        (sigma, rgb)
    }

    /// Copies every weight of `other` (the same layout) into this model,
    /// e.g. a pixel-loss fit to fine-tune.
    pub fn copy_weights_from(&mut self, other: &Model<F>) -> Result<(), String> {
        for id in other.params.ids() {
            let name = other.params.name(id);
            let dst = self.params.id(name).ok_or_else(|| format!("the models differ: {name} is not in this one"))?;
            if self.params.value(dst).shape() != other.params.value(id).shape() {
                return Err(format!("the models differ in the shape of {name}"));
            }
            *self.params.value_mut(dst) = other.params.value(id).clone();
        }
        Ok(())
    }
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

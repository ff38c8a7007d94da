//! The model: the radiance field (coarse and optional fine network) and how
//! it renders rays — stratified samples → field → composite, then
//! hierarchical samples from the coarse weights → fine field → composite —
//! and whole images, with their depth and opacity.

use crate::camera::Camera;
use crate::composite::{composite_over, Composite, LastDelta};
use crate::config::ModelConfig;
use crate::field::Field;
use crate::image::Image;
use crate::rays::{camera_rays, Rays};
use crate::sampling::{merge_sorted, sample_pdf, sample_points, stratified};
use autodiff::nn::ParamStore;
use autodiff::{Float, Tape, Var};
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The radiance fields and their parameters, in f32 (the default) or f64
/// (the sweep's precision knob).
pub struct Model<F: Float = f32> {
    pub cfg: ModelConfig,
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
        Model { cfg, params, coarse, fine }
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
        let (pts, dirs) = sample_points::<F>(rays, &t, &self.cfg.bound);
        let out = self.coarse.forward(tape, &self.params, &pts, &dirs, train.then_some(rng as &mut dyn rand::RngCore));
        let c = composite_over(tape, out.sigma, out.rgb, &t, rays, bg, self.last_delta());
        let Some(fine) = &self.fine else { return RayColours { coarse: c.color, fine: None, last: c } };
        // Hierarchical sampling from the coarse weights (positions carry no gradient).
        let w = tape.value(c.weights).view().into_dimensionality::<ndarray::Ix2>().expect("2-D").mapv(to_f32);
        let s = t.ncols();
        let mids = Array2::from_shape_fn((t.nrows(), s - 1), |(r, k)| 0.5 * (t[[r, k]] + t[[r, k + 1]]));
        let inner = w.slice(ndarray::s![.., 1..s - 1]).to_owned();
        let tf = merge_sorted(&t, &sample_pdf(&mids, &inner, self.cfg.fine_samples, train, rng));
        let (pts, dirs) = sample_points::<F>(rays, &tf, &self.cfg.bound);
        let out = fine.forward(tape, &self.params, &pts, &dirs, train.then_some(rng as &mut dyn rand::RngCore));
        let f = composite_over(tape, out.sigma, out.rgb, &tf, rays, bg, self.last_delta());
        RayColours { coarse: c.color, fine: Some(f.color), last: f }
    }

    /// Renders a whole image without recording gradients, in chunks of rays.
    pub fn render(&self, camera: &Camera) -> Rendered {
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

    /// Density σ and colour of the field the renders end with (the fine
    /// network when there is one) at world points `(P, 3)` seen along unit
    /// directions `(P, 3)`, without noise or gradients, in chunks.
    pub fn query(&self, points: &Array2<f32>, dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>) {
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

//! The prior as a model: encoder → condition head → conditioned field →
//! composite. [`PriorModel::encode`] turns input views into conditions
//! (one per view); [`PriorModel::render_rays`] renders any rays of the car an
//! input shows; [`PriorModel::render`] renders a whole image without a
//! gradient (the feed-forward use: encode once, render every angle).

use super::encoder::{image_batch, Encoder};
use super::field::CondField;
use super::{Conditioning, PriorConfig};
use crate::bound::SceneBound;
use crate::composite::{composite_over, Composite, LastDelta};
use crate::model::Rendered;
use crate::rays::{camera_rays, Rays};
use crate::sampling::{sample_points, stratified};
use autodiff::nn::{Init, Linear, ParamStore};
use autodiff::{Activation, Tape, Var};
use geometry::camera::Camera;
use geometry::image::Image;
use glam::{Mat3, Vec3};
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// How the encoder's maps become per-layer conditions.
#[derive(Clone, Debug)]
enum Head {
    /// Flattened last map → latent → every layer's share (`depth × width`).
    Global { to_latent: Linear, to_layers: Linear },
    /// Every map upsampled (bilinearly) to the input's size and concatenated
    /// (as pixelNeRF does with its ResNet stages), then one linear map — a
    /// 1×1 convolution — to every layer's share, sampled at each point.
    Pixel { project: Linear },
}

/// One input view: its camera and its image (over black).
#[derive(Clone, Debug)]
pub struct InputView {
    pub camera: Camera,
    pub image: Image,
}

/// What one input view conditions the field with, on a tape.
#[derive(Clone, Debug)]
pub enum Condition {
    /// `(1, latent)`: the latent code (a leaf when fine-tuned).
    Global { latent: Var, camera: Camera },
    /// The maps, upsampled and projected to every layer's share, `(depth·width, H, W)`.
    Pixel { map: Var, camera: Camera },
}

impl Condition {
    fn camera(&self) -> &Camera {
        match self {
            Condition::Global { camera, .. } | Condition::Pixel { camera, .. } => camera,
        }
    }

    /// The tensor that carries the condition (the latent, or the projected map).
    pub fn var(&self) -> Var {
        match self {
            Condition::Global { latent, .. } => *latent,
            Condition::Pixel { map, .. } => *map,
        }
    }

    /// A condition of `conditioning`'s kind carried by `v`, for the input `camera`.
    pub fn of(conditioning: Conditioning, v: Var, camera: Camera) -> Condition {
        match conditioning {
            Conditioning::Global => Condition::Global { latent: v, camera },
            Conditioning::Pixel => Condition::Pixel { map: v, camera },
        }
    }

    /// The same kind of condition, for the same camera, carried by `v`
    /// (a fine-tuned latent code, say).
    pub fn with_var(&self, v: Var) -> Condition {
        match self {
            Condition::Global { camera, .. } => Condition::Global { latent: v, camera: *camera },
            Condition::Pixel { camera, .. } => Condition::Pixel { map: v, camera: *camera },
        }
    }
}

/// Encoder, head and field with their parameters.
pub struct PriorModel {
    pub cfg: PriorConfig,
    pub params: ParamStore<f32>,
    encoder: Encoder,
    head: Head,
    field: CondField,
}

/// The rotation of a camera (its columns: right, up, back).
fn rotation(camera: &Camera) -> Mat3 {
    Mat3::from_mat4(camera.c2w)
}

/// Pixel coordinates `(P, 2)` (x right, y down, as `Camera::ray`) of world
/// points `(P, 3)` in `camera`'s image: the inverse of the camera's rays.
pub fn project(camera: &Camera, world: &Array2<f32>) -> Array2<f32> {
    let w2c = camera.c2w.inverse();
    let (f, w, h) = (camera.focal(), camera.width as f32, camera.height as f32);
    let mut uv = Array2::zeros((world.nrows(), 2));
    for (mut o, r) in uv.rows_mut().into_iter().zip(world.rows()) {
        let c = w2c.transform_point3(Vec3::new(r[0], r[1], r[2]));
        // The camera looks down −z; points behind it (never sampled: near > 0) are clamped.
        let depth = (-c.z).max(1e-6);
        o[0] = 0.5 * w + f * c.x / depth;
        o[1] = 0.5 * h - f * c.y / depth;
    }
    uv
}

impl PriorModel {
    /// A fresh prior for `image_size`² inputs, its weights drawn from `seed`.
    pub fn new(cfg: PriorConfig, image_size: usize, seed: u64) -> PriorModel {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = ParamStore::new();
        let encoder = Encoder::new(cfg.encoder.clone(), &mut params, "encoder", &mut rng);
        let share = cfg.field.depth * cfg.field.width;
        let head = match cfg.conditioning {
            Conditioning::Global => {
                let (h, w) = *encoder.sizes(image_size, image_size).last().expect("at least one conv");
                let flat = cfg.encoder.widths.last().expect("at least one conv") * h * w;
                let l = cfg.encoder.latent;
                Head::Global {
                    to_latent: Linear::new(&mut params, "head.latent", flat, l, Init::GlorotUniform, &mut rng),
                    to_layers: Linear::new(&mut params, "head.layers", l, share, Init::GlorotUniform, &mut rng),
                }
            }
            Conditioning::Pixel => {
                let channels = cfg.encoder.widths.iter().sum();
                Head::Pixel {
                    project: Linear::new(&mut params, "head.project", channels, share, Init::GlorotUniform, &mut rng),
                }
            }
        };
        let field = CondField::new(cfg.field.clone(), &mut params, "field", &mut rng);
        if cfg.zero_init_head {
            let last = match &head {
                Head::Global { to_layers, .. } => to_layers.w,
                Head::Pixel { project } => project.w,
            };
            params.value_mut(last).fill(0.0);
        }
        PriorModel { cfg, params, encoder, head, field }
    }

    /// Encodes `inputs` (one batch through the encoder) into one condition each.
    pub fn encode(&self, tape: &mut Tape<f32>, inputs: &[InputView]) -> Vec<Condition> {
        let images: Vec<&Image> = inputs.iter().map(|v| &v.image).collect();
        let x = tape.constant(image_batch(&images));
        let fm = self.encoder.forward(tape, &self.params, x);
        let n = inputs.len();
        match &self.head {
            Head::Global { to_latent, .. } => {
                let last = *fm.maps.last().expect("at least one map");
                let flat: usize = tape.shape(last)[1..].iter().product();
                let flat = tape.reshape(last, &[n, flat]);
                let latent = to_latent.forward(tape, &self.params, flat, Activation::Identity);
                (0..n)
                    .map(|b| Condition::Global { latent: tape.index_select(latent, 0, &[b]), camera: inputs[b].camera })
                    .collect()
            }
            Head::Pixel { project } => {
                let (h, w) = (inputs[0].image.height as usize, inputs[0].image.width as usize);
                let centres =
                    Array2::from_shape_fn(
                        (h * w, 2),
                        |(k, c)| if c == 0 { (k % w) as f32 + 0.5 } else { (k / w) as f32 + 0.5 },
                    );
                (0..n)
                    .map(|b| {
                        let upsampled: Vec<Var> = fm
                            .maps
                            .iter()
                            .zip(&fm.sizes)
                            .map(|(&m, &(mh, mw))| {
                                let one = tape.index_select(m, 0, &[b]);
                                let s = tape.shape(one)[1..].to_vec();
                                let one = tape.reshape(one, &s);
                                let uv = &centres * &ndarray::arr1(&[mw as f32 / w as f32, mh as f32 / h as f32]);
                                tape.bilinear_sample(one, &uv)
                            })
                            .collect();
                        let all = tape.concat(&upsampled, 1);
                        let shares = project.forward(tape, &self.params, all, Activation::Identity);
                        let chw = tape.transpose(shares, 0, 1);
                        let map = tape.reshape(chw, &[self.cfg.field.depth * self.cfg.field.width, h, w]);
                        Condition::Pixel { map, camera: inputs[b].camera }
                    })
                    .collect()
            }
        }
    }

    /// Points `(P, 3)` in the input view's frame and each trunk layer's condition.
    fn condition_at(&self, tape: &mut Tape<f32>, cond: &Condition, world: &Array2<f32>) -> (Array2<f32>, Vec<Var>) {
        let cam = cond.camera();
        let rt = rotation(cam).transpose();
        let mut x_in = Array2::zeros(world.dim());
        for (mut o, w) in x_in.rows_mut().into_iter().zip(world.rows()) {
            let v = rt * Vec3::new(w[0], w[1], w[2]);
            o.assign(&ndarray::arr1(&[v.x, v.y, v.z]));
        }
        let width = self.cfg.field.width;
        let layers = match (cond, &self.head) {
            (Condition::Global { latent, .. }, Head::Global { to_layers, .. }) => {
                let all = to_layers.forward(tape, &self.params, *latent, Activation::Identity);
                (0..self.cfg.field.depth).map(|l| tape.slice(all, 1, l * width, (l + 1) * width)).collect()
            }
            // Each layer's channels are sliced from the small map and sampled on
            // their own: the same values as slicing one (P, depth·width) sample,
            // without a P-row copy and a zero-filled P-row gradient per layer.
            (Condition::Pixel { map, .. }, Head::Pixel { .. }) => {
                let uv = project(cam, world);
                (0..self.cfg.field.depth)
                    .map(|l| {
                        let channels = tape.slice(*map, 0, l * width, (l + 1) * width);
                        tape.bilinear_sample(channels, &uv)
                    })
                    .collect()
            }
            _ => panic!("a condition of the other conditioning"),
        };
        (x_in, layers)
    }

    /// Renders `rays` of the car `cond` shows, over per-ray (or one)
    /// background colours; jittered samples when `train`.
    pub fn render_rays(
        &self,
        tape: &mut Tape<f32>,
        cond: &Condition,
        rays: &Rays,
        bg: &Array2<f32>,
        train: bool,
        rng: &mut ChaCha8Rng,
    ) -> Composite {
        self.render_rays_with(tape, cond, rays, bg, train, rng, self.cfg.samples)
    }

    /// [`PriorModel::render_rays`] at `s` samples per ray (the CS236
    /// variant's generated views use fewer).
    #[allow(clippy::too_many_arguments)]
    pub fn render_rays_with(
        &self,
        tape: &mut Tape<f32>,
        cond: &Condition,
        rays: &Rays,
        bg: &Array2<f32>,
        train: bool,
        rng: &mut ChaCha8Rng,
        s: usize,
    ) -> Composite {
        let t = stratified(rays, s, train, rng);
        // The prior conditions on world points (their projections into the input view).
        let (pts, _) = sample_points::<f32>(rays, &t, &SceneBound::OBJECT);
        let (x_in, conditions) = self.condition_at(tape, cond, &pts);
        let (sigma, rgb) = self.field.forward(tape, &self.params, &x_in, &conditions);
        // The ray ends at the far bound (`ModelConfig::open_far`), so empty space shows the background.
        composite_over(tape, sigma, rgb, &t, rays, bg, LastDelta::ToFarOfRayZero)
    }

    /// Density and colour at world points `(P, 3)` under `cond`, on `tape`
    /// (whose gradients should be off): the field the renders integrate,
    /// for export.
    pub fn query(&self, tape: &mut Tape<f32>, cond: &Condition, world: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>) {
        let mark = tape.len();
        let (x_in, conditions) = self.condition_at(tape, cond, world);
        let (sigma, rgb) = self.field.forward(tape, &self.params, &x_in, &conditions);
        let s = tape.value(sigma).iter().copied().collect();
        let c = tape.value(rgb).as_slice().expect("contiguous").chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        tape.truncate(mark);
        (s, c)
    }

    /// The condition tensor of `input` (no gradients): the latent code to
    /// fine-tune, or to store with a fit.
    pub fn condition_value(&self, input: &InputView) -> ndarray::ArrayD<f32> {
        let mut tape = Tape::new();
        tape.no_grad(|t| {
            let c = self.encode(t, std::slice::from_ref(input)).remove(0);
            t.value(c.var()).clone()
        })
    }

    /// Renders `camera`'s image of the car `input` shows, without gradients.
    pub fn render(&self, input: &InputView, camera: &Camera) -> Rendered {
        let mut tape = Tape::new();
        let mut out = None;
        tape.no_grad(|t| {
            let cond = self.encode(t, std::slice::from_ref(input)).remove(0);
            out = Some(self.render_condition(t, &cond, camera));
        });
        out.expect("rendered")
    }

    /// Renders `camera`'s image under an existing condition (on `tape`, whose
    /// gradients should be off), in chunks of rays.
    pub fn render_condition(&self, tape: &mut Tape<f32>, cond: &Condition, camera: &Camera) -> Rendered {
        let rays = camera_rays(camera, &SceneBound::OBJECT);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let bg = Array2::from_shape_fn((1, 3), |(_, c)| self.cfg.background[c]);
        let (mut rgb, mut acc, mut depth) = (Vec::new(), Vec::new(), Vec::new());
        for chunk in (0..rays.len()).collect::<Vec<_>>().chunks(1024) {
            let mark = tape.len();
            let c = self.render_rays(tape, cond, &rays.select(chunk), &bg, false, &mut rng);
            rgb.extend(tape.value(c.color).iter().copied());
            acc.extend(tape.value(c.opacity).iter().copied());
            depth.extend(tape.value(c.depth).iter().copied());
            tape.truncate(mark);
        }
        let data = (0..rays.len())
            .map(|k| [rgb[3 * k], rgb[3 * k + 1], rgb[3 * k + 2], acc[k]].map(|v| v.clamp(0.0, 1.0)))
            .collect();
        Rendered { image: Image { width: camera.width, height: camera.height, data }, depth }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::rig::Rig;

    /// Every point along the ray through a pixel centre projects back onto
    /// that centre, from any input angle (so pixel features are aligned).
    #[test]
    fn points_on_a_pixel_ray_project_to_that_pixel() {
        for deg in [0.0, 37.0, 180.0, 300.0] {
            let cam = Rig::default().camera(deg);
            for (px, py) in [(0.5, 0.5), (15.5, 16.5), (31.5, 3.5)] {
                let ray = cam.ray(px, py);
                let pts = Array2::from_shape_fn((3, 3), |(k, c)| ray.at(2.5 + 0.4 * k as f32)[c]);
                for uv in project(&cam, &pts).rows() {
                    assert!((uv[0] - px).abs() < 1e-3 && (uv[1] - py).abs() < 1e-3, "{deg}°: {uv} vs ({px}, {py})");
                }
            }
        }
    }
}

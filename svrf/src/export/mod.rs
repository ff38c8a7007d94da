//! Meshes and point clouds out of a radiance field (`svrf export`): the
//! density is sampled on an `N³` grid over the scene's box ([`grid`]), its
//! level set σ = τ is extracted by marching tetrahedra ([`march`]), each
//! vertex is coloured by the field, and the result is written as GLB, PLY
//! or OBJ ([`write`]), in the field's own frame (y up, the car's front +x,
//! the ring cameras at radius 3; for a posed dataset, the dataset's world
//! frame).
//!
//! The grid and the calibration work in the frame the field sees (see
//! `bound`), where every scene's bound has radius 0.6; the mesh's vertices
//! are mapped back to the world before they are coloured and written.
//!
//! **The default threshold (ours).** A density has no natural surface
//! value: τ = 50 suits one field and misses another by an order of
//! magnitude. So by default τ is calibrated on the field's own renders: at
//! the six ring angles of the paper's figures, a pixel is *solid* when the
//! render's opacity is ≥ ½, and a ray sees the level set when the largest
//! σ along it reaches τ. The τ whose level-set silhouettes best match the
//! solid pixels (the largest IoU over all of them) is chosen, in one sort of
//! the rays' maxima. `--threshold σ` sets τ by hand instead.

pub mod grid;
pub mod march;
pub mod write;

use geometry::camera::Camera;
use geometry::rig::{Rig, EVAL_ANGLES};
use glam::Vec3;
use grid::DensityGrid;
use ndarray::Array2;
use nerf::bound::{SceneBound, OBJECT_RADIUS};
use nerf::model::Rendered;
use nerf::rays::camera_rays;
use nerf::render::Render;

/// What can stop an export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{0}")]
    Config(String),
    #[error("the field has no surface at σ = {threshold} (its largest density on the grid is {max_sigma})")]
    NoSurface { threshold: f32, max_sigma: f32 },
    #[error("the field's renders are empty (no pixel is half opaque at {angles:?}°): there is no surface to calibrate the threshold on; give --threshold")]
    EmptyRenders { angles: Vec<f32> },
    #[error(transparent)]
    Io(#[from] autodiff::Error),
}

/// How τ is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Threshold {
    /// Calibrated on the field's renders (the module docs).
    Auto,
    Sigma(f32),
}

/// What `svrf export` was asked.
#[derive(Clone, Debug)]
pub struct ExportConfig {
    /// Grid points per axis (default 128).
    pub resolution: usize,
    pub threshold: Threshold,
    /// Half the side of the box sampled, in the field frame (where the
    /// scene bound has radius 0.6; default 0.6, the box around that sphere).
    pub bound: f32,
    /// Size of the calibration renders (default 64).
    pub calibration_size: u32,
}

impl Default for ExportConfig {
    fn default() -> Self {
        ExportConfig { resolution: 128, threshold: Threshold::Auto, bound: OBJECT_RADIUS, calibration_size: 64 }
    }
}

/// A field seen in its own frame: points and cameras of the frame map to
/// the world through the field's bound (σ stays per world unit).
struct FieldFrame<'a> {
    field: &'a dyn Render,
    bound: SceneBound,
}

impl FieldFrame<'_> {
    fn to_world(&self, p: Vec3) -> Vec3 {
        self.bound.centre() + p / self.bound.scale()
    }
}

impl Render for FieldFrame<'_> {
    fn render(&self, camera: &Camera) -> Rendered {
        let mut world = *camera;
        world.c2w.w_axis = self.to_world(camera.position()).extend(1.0);
        world.near = camera.near / self.bound.scale();
        self.field.render(&world)
    }
    fn query(&self, points: &Array2<f32>, dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>) {
        let world =
            Array2::from_shape_fn(points.dim(), |(p, c)| self.bound.centre[c] + points[[p, c]] / self.bound.scale());
        self.field.query(&world, dirs)
    }
}

/// A coloured triangle mesh in the field's frame.
#[derive(Clone, Debug, Default)]
pub struct FieldMesh {
    pub name: String,
    pub positions: Vec<Vec3>,
    /// Unit, outward (area-weighted face normals).
    pub normals: Vec<Vec3>,
    /// Display (sRGB) colours in [0, 1].
    pub colours: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// The density σ of the surface.
    pub threshold: f32,
    /// With an automatic threshold: the silhouette IoU of the surface
    /// against the field's renders it was calibrated on.
    pub calibration_iou: Option<f64>,
    /// How it was made (threshold, resolution, calibration IoU), written into each file.
    pub extras: serde_json::Value,
}

impl FieldMesh {
    /// As a scene mesh for our renderer: a white diffuse material times the
    /// vertex colours (in linear light).
    pub fn to_scene_mesh(&self) -> scene::Mesh {
        use scene::{Material, Mesh};
        Mesh {
            name: self.name.clone(),
            positions: self.positions.clone(),
            triangles: self.triangles.clone(),
            triangle_material: vec![0; self.triangles.len()],
            materials: vec![Material::diffuse("field colour", Vec3::ONE)],
            colors: Some(self.colours.iter().map(|c| Vec3::from(c.map(geometry::colour::srgb_to_linear))).collect()),
            ..Default::default()
        }
    }
}

/// The calibrated τ and how well its silhouettes match the renders.
#[derive(Clone, Copy, Debug)]
pub struct Calibration {
    pub threshold: f32,
    pub iou: f64,
}

/// The τ whose level-set silhouettes best match the field's solid pixels
/// at the six ring angles (see the module docs).
pub fn calibrate(field: &dyn Render, grid: &DensityGrid, size: u32) -> Result<Calibration, ExportError> {
    let rig = Rig::with_out_size(size);
    let (mut maxima, mut solid) = (Vec::new(), Vec::new());
    for deg in EVAL_ANGLES {
        let camera = rig.camera(deg);
        solid.extend(field.render(&camera).image.data.iter().map(|p| p[3] >= 0.5));
        maxima.extend(grid.max_along(&camera_rays(&camera, &SceneBound::OBJECT)));
    }
    let total_solid = solid.iter().filter(|&&s| s).count();
    if total_solid == 0 {
        return Err(ExportError::EmptyRenders { angles: EVAL_ANGLES.to_vec() });
    }
    // Lower τ past the rays' maxima one by one: the level set's silhouette
    // gains that ray; keep the prefix with the best IoU.
    let mut order: Vec<usize> = (0..maxima.len()).filter(|&k| maxima[k] > 0.0).collect();
    order.sort_by(|&a, &b| maxima[b].total_cmp(&maxima[a]));
    let (mut inter, mut best) = (0usize, (0.0f64, 0usize));
    for (k, &r) in order.iter().enumerate() {
        inter += solid[r] as usize;
        let union = total_solid + (k + 1) - inter;
        let iou = inter as f64 / union as f64;
        if iou > best.0 {
            best = (iou, k);
        }
    }
    let (iou, k) = best;
    if iou == 0.0 {
        return Err(ExportError::EmptyRenders { angles: EVAL_ANGLES.to_vec() });
    }
    // Halfway to the next ray's maximum (σ > τ is inside).
    let next = order.get(k + 1).map_or(0.0, |&r| maxima[r]);
    Ok(Calibration { threshold: 0.5 * (maxima[order[k]] + next), iou })
}

/// Area-weighted vertex normals, unit length (zero where no triangle meets).
fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        let face = (b - a).cross(c - a);
        t.iter().for_each(|&v| n[v as usize] += face);
    }
    n.into_iter().map(|v| v.normalize_or_zero()).collect()
}

/// Samples per vertex of the short ray that colours it.
const COLOUR_SAMPLES: usize = 8;

/// The colour a camera outside would see at each vertex: a short ray along
/// −normal, from `2h` outside the surface to `4h` inside (`h` the grid
/// spacing), volume-rendered (weights `T_k (1 − e^{−σ_k δ})`, normalised),
/// so the colour is the one the renders show rather than the field's value
/// at the faint edge of its density.
fn vertex_colours(field: &dyn Render, positions: &[Vec3], normals: &[Vec3], h: f32) -> Vec<[f32; 3]> {
    let k = COLOUR_SAMPLES;
    let delta = 6.0 * h / k as f32;
    let mut colours = Vec::with_capacity(positions.len());
    for (ps, ns) in positions.chunks(4096).zip(normals.chunks(4096)) {
        let m = ps.len() * k;
        let (mut pts, mut dirs) = (Array2::zeros((m, 3)), Array2::zeros((m, 3)));
        for (v, (p, n)) in ps.iter().zip(ns).enumerate() {
            let n = if n.length_squared() > 0.0 { *n } else { Vec3::Z };
            for s in 0..k {
                let q = *p + n * (2.0 * h - (s as f32 + 0.5) * delta);
                for c in 0..3 {
                    (pts[[v * k + s, c]], dirs[[v * k + s, c]]) = (q[c], -n[c]);
                }
            }
        }
        let (sigma, rgb) = field.query(&pts, &dirs);
        for v in 0..ps.len() {
            let (mut transmittance, mut acc, mut weight) = (1.0f32, [0.0f32; 3], 0.0f32);
            for s in 0..k {
                let sg = sigma[v * k + s];
                let alpha = 1.0 - (-(if sg.is_finite() { sg.max(0.0) } else { 0.0 }) * delta).exp();
                let w = transmittance * alpha;
                (0..3).for_each(|c| acc[c] += w * rgb[v * k + s][c]);
                weight += w;
                transmittance *= 1.0 - alpha;
            }
            let c = if weight > 1e-6 { acc.map(|a| a / weight) } else { rgb[v * k + k - 1] };
            colours.push(c.map(|x| if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 }));
        }
    }
    colours
}

/// The field's surface as a coloured mesh.
pub fn extract(field: &dyn Render, cfg: &ExportConfig, name: &str) -> Result<FieldMesh, ExportError> {
    if !(8..=1024).contains(&cfg.resolution) {
        return Err(ExportError::Config(format!("--resolution must be 8 to 1024, not {}", cfg.resolution)));
    }
    if !(cfg.bound.is_finite() && cfg.bound > 0.0) {
        return Err(ExportError::Config(format!("the box bound must be finite and > 0, not {}", cfg.bound)));
    }
    let framed = FieldFrame { field, bound: field.bound() };
    let grid = DensityGrid::sample(&framed, cfg.resolution, cfg.bound);
    let max_sigma = grid.sigma.iter().copied().fold(0.0, f32::max);
    let (threshold, iou) = match cfg.threshold {
        Threshold::Sigma(t) if t.is_finite() && t > 0.0 => (t, None),
        Threshold::Sigma(t) => return Err(ExportError::Config(format!("--threshold must be finite and > 0, not {t}"))),
        Threshold::Auto => {
            let c = calibrate(&framed, &grid, cfg.calibration_size)?;
            (c.threshold, Some(c.iou))
        }
    };
    let surface = march::level_set(&grid, threshold);
    if surface.triangles.is_empty() {
        return Err(ExportError::NoSurface { threshold, max_sigma });
    }
    let positions: Vec<Vec3> = surface.positions.iter().map(|&p| framed.to_world(p)).collect();
    let normals = vertex_normals(&positions, &surface.triangles);
    let colours = vertex_colours(field, &positions, &normals, grid.spacing() / framed.bound.scale());
    let extras = serde_json::json!({
        "threshold_sigma": threshold,
        "threshold_choice": if iou.is_some() { "auto: the level set whose silhouettes best match the renders' opacity ≥ 0.5 at 0,45,90,180,225,270°" } else { "given" },
        "calibration_iou": iou,
        "resolution": cfg.resolution,
        "box_half_side_field_frame": cfg.bound,
        "scene_bound": framed.bound,
        "frame": "the field's world frame: y up, front +x, ring cameras at radius 3 looking at the origin (a posed dataset's own frame)",
    });
    let triangles = surface.triangles;
    Ok(FieldMesh {
        name: name.to_string(),
        positions,
        normals,
        colours,
        triangles,
        threshold,
        calibration_iou: iou,
        extras,
    })
}

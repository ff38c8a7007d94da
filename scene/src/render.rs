//! The ray tracer: primary rays through a BVH, spotlights with optional
//! hard shadows, Lambertian diffuse with optional Blinn-Phong specular and
//! an optional ambient term, n×n supersampling, a black (or declared)
//! background and an alpha mask. Rows render in parallel (rayon).
//!
//! Pay only for what a scene declares: every effect is behind a branch on
//! the [`SceneConfig`], and [`RenderStats`] counts the rays and shading
//! evaluations actually done, so tests can prove that an effect declared off
//! costs nothing.

use super::config::SceneConfig;
pub use super::trace::{PreparedMesh, Render, RenderStats};
use geometry::camera::{Camera, Ray};
use geometry::colour::linear_to_srgb;
use geometry::image::Image;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

struct Light {
    pos: Vec3,
    axis: Vec3,
    power: Vec3,
    cos_total: f32,
    cos_start: f32,
}

/// Renders `scene` seen by `camera` under `cfg` (as a line drawing when
/// the scene declares `[sketch]`, `scene::sketch`).
pub fn render(scene: &PreparedMesh, camera: &Camera, cfg: &SceneConfig) -> Render {
    render_region(scene, camera, cfg, PixelRect::whole(camera))
}

/// A rectangle of a camera's pixels: columns `x0..x0 + width`, rows
/// `y0..y0 + height`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
}

impl PixelRect {
    /// Every pixel of `camera`.
    pub fn whole(camera: &Camera) -> PixelRect {
        PixelRect { x0: 0, y0: 0, width: camera.width, height: camera.height }
    }

    /// `camera`'s pixels without `crop` on each side (eq. 4's crop, as `Image::crop` cuts it).
    pub fn cropped(camera: &Camera, crop: u32) -> PixelRect {
        let (width, height) = (camera.width.saturating_sub(2 * crop), camera.height.saturating_sub(2 * crop));
        PixelRect { x0: crop, y0: crop, width, height }
    }
}

/// Only the pixels of `rect`, each exactly as [`render`] makes it: the
/// dataset keeps 196² of its 256² render (eq. 4's crop), so tracing only
/// those skips 41 % of the rays. A sketch's strokes look at neighbouring
/// pixels, so a sketch renders whole and is cut afterwards.
pub fn render_region(scene: &PreparedMesh, camera: &Camera, cfg: &SceneConfig, rect: PixelRect) -> Render {
    if let Some(style) = &cfg.sketch {
        let whole = super::sketch::render(scene, camera, cfg.supersample, style);
        if rect == PixelRect::whole(camera) {
            return whole;
        }
        return Render { image: whole.image.window(rect.x0, rect.y0, rect.width, rect.height), stats: whole.stats };
    }
    let lights: Vec<Light> = cfg
        .lights
        .iter()
        .map(|l| Light {
            pos: Vec3::from(l.position),
            axis: (Vec3::from(l.target) - Vec3::from(l.position)).normalize(),
            power: Vec3::from(l.color) * l.intensity,
            cos_total: l.cone_deg.to_radians().cos(),
            cos_start: (l.cone_deg - l.falloff_deg).to_radians().cos(),
        })
        .collect();
    let n = cfg.supersample.max(1);
    let bg = Vec3::from(cfg.background);
    let rows: Vec<(Vec<[f32; 4]>, RenderStats)> = (rect.y0..rect.y0 + rect.height)
        .into_par_iter()
        .map(|y| {
            let mut stats = RenderStats::default();
            let row = (rect.x0..rect.x0 + rect.width)
                .map(|x| {
                    let (mut color, mut cover) = (Vec3::ZERO, 0.0f32);
                    for sy in 0..n {
                        for sx in 0..n {
                            let px = x as f32 + (sx as f32 + 0.5) / n as f32;
                            let py = y as f32 + (sy as f32 + 0.5) / n as f32;
                            let ray = camera.ray(px, py);
                            stats.primary_rays += 1;
                            match shade(scene, &lights, cfg, &ray, camera.near, &mut stats) {
                                Some(c) => {
                                    color += c;
                                    cover += 1.0;
                                }
                                None => color += bg,
                            }
                        }
                    }
                    let k = 1.0 / (n * n) as f32;
                    let c = (color * k).clamp(Vec3::ZERO, Vec3::ONE);
                    [linear_to_srgb(c.x), linear_to_srgb(c.y), linear_to_srgb(c.z), cover * k]
                })
                .collect();
            (row, stats)
        })
        .collect();
    let mut stats = RenderStats::default();
    let mut data = Vec::with_capacity((rect.width * rect.height) as usize);
    for (row, s) in rows {
        data.extend(row);
        stats = stats + s;
    }
    Render { image: Image { width: rect.width, height: rect.height, data }, stats }
}

/// Radiance along one primary ray, or `None` if it hits nothing.
fn shade(
    scene: &PreparedMesh,
    lights: &[Light],
    cfg: &SceneConfig,
    ray: &Ray,
    near: f32,
    stats: &mut RenderStats,
) -> Option<Vec3> {
    let hit = scene.bvh.intersect(ray, near, f32::INFINITY)?;
    let mesh = &scene.mesh;
    let tri = mesh.triangles[hit.triangle as usize];
    let material = &mesh.materials[mesh.triangle_material[hit.triangle as usize] as usize];
    let bary = Vec3::new(1.0 - hit.u - hit.v, hit.u, hit.v);
    let mut albedo = material.base_color;
    if let Some(colors) = &mesh.colors {
        albedo *=
            bary.x * colors[tri[0] as usize] + bary.y * colors[tri[1] as usize] + bary.z * colors[tri[2] as usize];
    }
    if let (Some(t), Some(uvs)) = (material.texture, &mesh.uvs) {
        let uv: Vec2 = bary.x * uvs[tri[0] as usize] + bary.y * uvs[tri[1] as usize] + bary.z * uvs[tri[2] as usize];
        albedo *= mesh.textures[t].sample(uv);
        stats.texture_lookups += 1;
    }
    let p = ray.at(hit.t);
    // Two-sided: the normal faces the viewer.
    let mut normal = scene.normals[hit.triangle as usize];
    if normal.dot(ray.dir) > 0.0 {
        normal = -normal;
    }
    let mut color = Vec3::ZERO;
    if let Some(a) = cfg.ambient {
        color += a * albedo;
        stats.ambient_evals += 1;
    }
    let specular = if cfg.specular { material.specular } else { None };
    for light in lights {
        let to_light = light.pos - p;
        let dist2 = to_light.length_squared();
        let l = to_light / dist2.sqrt();
        let ndotl = normal.dot(l);
        if ndotl <= 0.0 {
            continue;
        }
        let cos = (-l).dot(light.axis);
        let falloff = spot_falloff(cos, light.cos_total, light.cos_start);
        if falloff <= 0.0 {
            continue;
        }
        if cfg.shadows {
            stats.shadow_rays += 1;
            let shadow = Ray { origin: p + 1e-4 * normal, dir: l };
            if scene.bvh.occluded(&shadow, 0.0, dist2.sqrt()) {
                continue;
            }
        }
        let radiance = light.power * (falloff / dist2);
        color += radiance * albedo * ndotl;
        stats.diffuse_evals += 1;
        if let Some((ks, shininess)) = specular {
            let half = (l - ray.dir).normalize();
            color += radiance * ks * normal.dot(half).max(0.0).powf(shininess);
            stats.specular_evals += 1;
        }
    }
    Some(color)
}

/// pbrt-v3's spotlight falloff: 1 inside the inner cone, 0 outside the
/// outer, `δ⁴` between with δ = (cos − cos_total)/(cos_start − cos_total).
fn spot_falloff(cos: f32, cos_total: f32, cos_start: f32) -> f32 {
    if cos < cos_total {
        0.0
    } else if cos >= cos_start {
        1.0
    } else {
        let d = (cos - cos_total) / (cos_start - cos_total);
        d * d * d * d
    }
}

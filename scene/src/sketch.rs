//! The `sketch` style: a line drawing of the view on white paper, for the
//! drawings-in goal (the paper's Fig. 1). It is an effect a scene declares
//! (`[sketch]` in the scene file), and it costs only what it needs: one
//! primary ray per sample into a G-buffer (depth, face normal, material),
//! with no lights, shadows or shading.
//!
//! Lines are drawn where neighbouring samples disagree (Saito & Takahashi's
//! G-buffer edges, 1990):
//! - **silhouette**: one sample hits the mesh and the other does not;
//! - **occluding contour**: both hit, at depths more than `depth_ratio`
//!   apart (relative to the nearer);
//! - **crease**: face normals more than `crease_deg` apart;
//! - **part edge**: different materials (body, glass, wheels).
//!
//! Each edge sample is stamped with a disc of `stroke_px` output pixels,
//! the page is box-filtered down from the supersampled G-buffer, and with
//! `wobble_px` the lookup is displaced by a smooth seeded noise field so
//! the lines waver like a hand's. With `fills` the regions are flat
//! material colours (a coloured drawing); otherwise the page is white.
//! The result is opaque (alpha 1): a drawing is a page, not a cut-out.

use super::trace::{PreparedMesh, Render, RenderStats};
use geometry::camera::Camera;
use geometry::colour::linear_to_srgb;
use geometry::image::Image;
use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How a sketch is drawn (the scene file's `[sketch]` table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SketchStyle {
    /// Line width in output pixels.
    #[serde(default = "default_stroke")]
    pub stroke_px: f32,
    /// Normals further apart than this make a crease line.
    #[serde(default = "default_crease")]
    pub crease_deg: f32,
    /// Depths further apart than this fraction make a contour line.
    #[serde(default = "default_depth_ratio")]
    pub depth_ratio: f32,
    /// Amplitude of the hand-drawn waver, output pixels (0: ruler-straight).
    #[serde(default)]
    pub wobble_px: f32,
    /// Flat material colours inside the lines.
    #[serde(default)]
    pub fills: bool,
    /// Stroke colour, display sRGB.
    #[serde(default)]
    pub ink: [f32; 3],
    /// Seeds the waver.
    #[serde(default)]
    pub seed: u64,
}

fn default_stroke() -> f32 {
    1.5
}
fn default_crease() -> f32 {
    35.0
}
fn default_depth_ratio() -> f32 {
    0.03
}

impl Default for SketchStyle {
    fn default() -> Self {
        SketchStyle {
            stroke_px: default_stroke(),
            crease_deg: default_crease(),
            depth_ratio: default_depth_ratio(),
            wobble_px: 0.0,
            fills: false,
            ink: [0.0; 3],
            seed: 0,
        }
    }
}

impl SketchStyle {
    /// Checks values a renderer cannot use.
    pub fn validate(&self) -> Result<(), String> {
        let finite = [self.stroke_px, self.crease_deg, self.depth_ratio, self.wobble_px].iter().all(|v| v.is_finite());
        if !finite || !(0.25..=64.0).contains(&self.stroke_px) {
            return Err(format!("sketch stroke_px must be 0.25 to 64, not {}", self.stroke_px));
        }
        if !(0.0..180.0).contains(&self.crease_deg) || self.depth_ratio <= 0.0 || self.wobble_px < 0.0 {
            return Err("sketch crease_deg must be in [0, 180), depth_ratio > 0 and wobble_px ≥ 0".into());
        }
        Ok(())
    }
}

/// What one G-buffer sample saw.
#[derive(Clone, Copy)]
struct Sample {
    depth: f32,
    normal: Vec3,
    material: u32,
    /// The unlit albedo (for fills).
    albedo: Vec3,
}

/// The G-buffer at `n`× the camera's resolution: one primary ray a sample.
fn gbuffer(scene: &PreparedMesh, camera: &Camera, n: usize) -> (Vec<Option<Sample>>, usize, usize) {
    let (w, h) = (camera.width as usize * n, camera.height as usize * n);
    let buf = (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..w).map(move |x| {
                let ray = camera.ray((x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32);
                let hit = scene.intersect(&ray, camera.near)?;
                let mesh = &scene.mesh;
                let material = mesh.triangle_material[hit.triangle as usize];
                let mut normal = scene.face_normal(hit.triangle);
                if normal.dot(ray.dir) > 0.0 {
                    normal = -normal;
                }
                let mut albedo = mesh.materials[material as usize].base_color;
                if let Some(colors) = &mesh.colors {
                    let t = mesh.triangles[hit.triangle as usize];
                    let b = Vec3::new(1.0 - hit.u - hit.v, hit.u, hit.v);
                    albedo *= b.x * colors[t[0] as usize] + b.y * colors[t[1] as usize] + b.z * colors[t[2] as usize];
                }
                Some(Sample { depth: hit.t, normal, material, albedo })
            })
        })
        .collect();
    (buf, w, h)
}

/// Whether two neighbouring samples have a line between them.
fn is_edge(a: Option<Sample>, b: Option<Sample>, style: &SketchStyle) -> bool {
    match (a, b) {
        (None, None) => false,
        (Some(_), None) | (None, Some(_)) => true,
        (Some(a), Some(b)) => {
            a.material != b.material
                || a.normal.dot(b.normal) < style.crease_deg.to_radians().cos()
                || (a.depth - b.depth).abs() > style.depth_ratio * a.depth.min(b.depth)
        }
    }
}

/// A smooth displacement field of amplitude `amp` (a few seeded sines of
/// wavelengths 12–40 px, in G-buffer samples).
struct Wobble {
    waves: Vec<(f32, f32, f32, f32)>,
    amp: f32,
}

impl Wobble {
    fn new(amp: f32, n: usize, seed: u64) -> Wobble {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5ce7_c400);
        let waves = (0..6)
            .map(|_| {
                let k = std::f32::consts::TAU / (rng.gen_range(12.0..40.0) * n as f32);
                let a = rng.gen_range(0.0..std::f32::consts::TAU);
                (k * a.cos(), k * a.sin(), rng.gen_range(0.0..std::f32::consts::TAU), rng.gen_range(0.5..1.0))
            })
            .collect();
        Wobble { waves, amp: amp * n as f32 }
    }

    fn at(&self, x: f32, y: f32) -> (f32, f32) {
        let (mut dx, mut dy, mut norm) = (0.0, 0.0, 0.0);
        for (i, &(kx, ky, phase, a)) in self.waves.iter().enumerate() {
            let v = a * (kx * x + ky * y + phase).sin();
            if i % 2 == 0 {
                dx += v;
            } else {
                dy += v;
            }
            norm += a;
        }
        let s = 2.0 * self.amp / norm;
        (dx * s, dy * s)
    }
}

/// Renders `scene` from `camera` as a sketch; `supersample` samples per
/// output pixel along each axis (at least 2, so lines are anti-aliased).
pub fn render(scene: &PreparedMesh, camera: &Camera, supersample: u32, style: &SketchStyle) -> Render {
    let n = supersample.max(2) as usize;
    let (buf, w, h) = gbuffer(scene, camera, n);
    // Edge samples: against the right and lower neighbour, both sides marked.
    let mut edge = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            for (dx, dy) in [(1, 0), (0, 1)] {
                let (nx, ny) = (x + dx, y + dy);
                if nx < w && ny < h && is_edge(buf[k], buf[ny * w + nx], style) {
                    edge[k] = true;
                    edge[ny * w + nx] = true;
                }
            }
        }
    }
    // Stamp discs of the stroke's radius (in samples) around every edge sample.
    let r = (0.5 * style.stroke_px * n as f32).max(0.5);
    let ri = r.ceil() as isize;
    let mut ink = vec![false; w * h];
    for (k, _) in edge.iter().enumerate().filter(|(_, &e)| e) {
        let (x, y) = ((k % w) as isize, (k / w) as isize);
        for oy in -ri..=ri {
            for ox in -ri..=ri {
                let (px, py) = (x + ox, y + oy);
                if (ox * ox + oy * oy) as f32 <= r * r && px >= 0 && py >= 0 && (px as usize) < w && (py as usize) < h {
                    ink[py as usize * w + px as usize] = true;
                }
            }
        }
    }
    let wobble = (style.wobble_px > 0.0).then(|| Wobble::new(style.wobble_px, n, style.seed));
    let inked = |x: usize, y: usize| -> bool {
        let (sx, sy) = match &wobble {
            Some(wb) => {
                let (dx, dy) = wb.at(x as f32, y as f32);
                (
                    (x as f32 + dx).round().clamp(0.0, (w - 1) as f32) as usize,
                    (y as f32 + dy).round().clamp(0.0, (h - 1) as f32) as usize,
                )
            }
            None => (x, y),
        };
        ink[sy * w + sx]
    };
    let ink_colour = Vec3::from(style.ink);
    let (ow, oh) = (camera.width as usize, camera.height as usize);
    let mut data = Vec::with_capacity(ow * oh);
    for oy in 0..oh {
        for ox in 0..ow {
            let mut c = Vec3::ZERO;
            for sy in 0..n {
                for sx in 0..n {
                    let (x, y) = (ox * n + sx, oy * n + sy);
                    c += if inked(x, y) {
                        ink_colour
                    } else {
                        match (style.fills, buf[y * w + x]) {
                            (true, Some(s)) => s.albedo.clamp(Vec3::ZERO, Vec3::ONE).map(linear_to_srgb),
                            _ => Vec3::ONE,
                        }
                    };
                }
            }
            let c = c / (n * n) as f32;
            data.push([c.x, c.y, c.z, 1.0]);
        }
    }
    let stats = RenderStats { primary_rays: (w * h) as u64, ..RenderStats::default() };
    Render { image: Image { width: camera.width, height: camera.height, data }, stats }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SceneConfig;
    use crate::procedural::{box_mesh, car};
    use crate::render::render as render_scene;
    use crate::Material;

    fn boxed() -> PreparedMesh {
        let mut m = box_mesh(Vec3::new(-0.3, -0.2, -0.25), Vec3::new(0.3, 0.2, 0.25), 0);
        m.materials = vec![Material::diffuse("red", Vec3::new(0.8, 0.1, 0.1))];
        m.triangle_material = vec![0; m.triangles.len()];
        PreparedMesh::new(m).unwrap()
    }

    fn dark(p: &[f32; 4]) -> bool {
        p[0] < 0.5 && p[1] < 0.5 && p[2] < 0.5
    }

    #[test]
    fn a_box_is_drawn_as_its_outline_and_its_creases_on_white() {
        let cam = Camera::on_ring(30.0, 20.0, 3.0, 22.0, 64, 64);
        let cfg = SceneConfig { supersample: 2, sketch: Some(SketchStyle::default()), ..SceneConfig::default() };
        let r = render_scene(&boxed(), &cam, &cfg);
        let img = &r.image;
        assert!(img.data.iter().all(|p| p[3] == 1.0), "a page is opaque");
        // Paper at the corners, ink somewhere, and most of the page white.
        assert!(!dark(&img.data[0]) && !dark(&img.data[64 * 64 - 1]));
        let inked = img.data.iter().filter(|p| dark(p)).count();
        assert!(inked > 60 && inked < 64 * 64 / 4, "{inked} inked pixels");
        // The centre row crosses the silhouette twice and the box's vertical crease once: ≥ 3 ink runs.
        let row: Vec<bool> = (0..64).map(|x| dark(&img.data[32 * 64 + x])).collect();
        let runs = row.windows(2).filter(|w| !w[0] && w[1]).count();
        assert!(runs >= 3, "ink runs along the centre row: {runs} ({row:?})");
        // No lighting is paid for.
        assert_eq!((r.stats.shadow_rays, r.stats.diffuse_evals, r.stats.primary_rays), (0, 0, 64 * 64 * 4));
    }

    #[test]
    fn fills_wobble_and_seeds_change_the_drawing_deterministically() {
        let (_, mut mesh) = car(0, 0);
        mesh.normalize();
        let scene = PreparedMesh::new(mesh).unwrap();
        let cam = Camera::paper(0.0, 64);
        let draw = |style: SketchStyle| render(&scene, &cam, 2, &style).image;
        let plain = draw(SketchStyle::default());
        assert_eq!(plain.data, draw(SketchStyle::default()).data, "deterministic");
        let filled = draw(SketchStyle { fills: true, ..SketchStyle::default() });
        let coloured = filled.data.iter().filter(|p| (p[0] - p[2]).abs() > 0.05 || p[0] < 0.9 && !dark(p)).count();
        assert!(coloured > 50, "fills colour the regions: {coloured}");
        let w1 = draw(SketchStyle { wobble_px: 1.5, seed: 1, ..SketchStyle::default() });
        let w2 = draw(SketchStyle { wobble_px: 1.5, seed: 2, ..SketchStyle::default() });
        assert_ne!(w1.data, plain.data);
        assert_ne!(w1.data, w2.data, "the seed moves the waver");
        assert!(SketchStyle { stroke_px: 0.0, ..SketchStyle::default() }.validate().is_err());
    }
}

//! # scene — svrf's stand-in for ShapeNet + pbrt (Sec. 2.9.3)
//!
//! * the meshes: [`procedural`] cars and [`import`]ed OBJ/glTF, with the
//!   [`Mesh`], [`Material`] and [`Texture`] types here;
//! * the ray tracer: [`bvh`] and [`render`], which pays only for the effects
//!   a scene [`config`] declares, and the [`sketch`] style (a line drawing as
//!   an effect);
//! * [`doodle`]: quick car drawings our renderer did not make, to test
//!   drawings against;
//! * [`dataset`]: the formats on disk (NeRF-synthetic, SRN, the car dataset);
//! * [`tradeoffs`]: what each effect costs in time against what it changes.

use geometry::error::FileError;

pub mod bvh;
pub mod config;
pub mod dataset;
pub mod doodle;
pub mod import;
pub mod procedural;
pub mod render;
pub mod sketch;
pub mod trace;
pub mod tradeoffs;

use glam::{Vec2, Vec3};

/// A scene or mesh problem, naming the file where there is one.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("mesh {name}: {msg}")]
    InvalidMesh { name: String, msg: String },
}

/// An RGB texture, linear values in [0, 1], sampled bilinearly with wrap.
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<Vec3>,
}

impl Texture {
    /// Bilinear lookup at uv (glTF convention: v = 0 is the top row).
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        let (w, h) = (self.width as f32, self.height as f32);
        let x = (uv.x.rem_euclid(1.0)) * w - 0.5;
        let y = (uv.y.rem_euclid(1.0)) * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let at = |xi: f32, yi: f32| {
            let xi = (xi as i64).rem_euclid(self.width as i64) as usize;
            let yi = (yi as i64).rem_euclid(self.height as i64) as usize;
            self.texels[yi * self.width as usize + xi]
        };
        let top = at(x0, y0).lerp(at(x0 + 1.0, y0), fx);
        let bottom = at(x0, y0 + 1.0).lerp(at(x0 + 1.0, y0 + 1.0), fx);
        top.lerp(bottom, fy)
    }
}

/// Surface properties. Specular is optional: a diffuse material costs no
/// specular evaluation (the renderer checks `specular`).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Linear RGB albedo.
    pub base_color: Vec3,
    /// Index into `Mesh::textures`.
    pub texture: Option<usize>,
    /// Blinn-Phong (strength, shininess exponent); `None` for diffuse only.
    pub specular: Option<(f32, f32)>,
}

impl Material {
    /// A diffuse material.
    pub fn diffuse(name: &str, rgb: Vec3) -> Self {
        Material { name: name.into(), base_color: rgb, texture: None, specular: None }
    }
    /// A glossy material (Blinn-Phong).
    pub fn glossy(name: &str, rgb: Vec3, strength: f32, shininess: f32) -> Self {
        Material { name: name.into(), base_color: rgb, texture: None, specular: Some((strength, shininess)) }
    }
}

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub name: String,
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Material of each triangle (index into `materials`).
    pub triangle_material: Vec<u32>,
    pub materials: Vec<Material>,
    /// Optional per-vertex colour multiplier (OBJ vertex colours).
    pub colors: Option<Vec<Vec3>>,
    /// Optional per-vertex texture coordinates.
    pub uvs: Option<Vec<Vec2>>,
    pub textures: Vec<Texture>,
}

/// Axis-aligned bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub const EMPTY: Bounds = Bounds { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };
    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    pub fn union(a: Bounds, b: Bounds) -> Bounds {
        Bounds { min: a.min.min(b.min), max: a.max.max(b.max) }
    }
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }
}

impl Mesh {
    /// Appends another mesh (its materials and textures re-indexed).
    pub fn append(&mut self, other: Mesh) {
        let v0 = self.positions.len() as u32;
        let m0 = self.materials.len() as u32;
        let t0 = self.textures.len();
        let (nv_self, nv_other) = (self.positions.len(), other.positions.len());
        self.positions.extend(other.positions);
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + v0, t[1] + v0, t[2] + v0]));
        self.triangle_material.extend(other.triangle_material.iter().map(|m| m + m0));
        self.materials.extend(other.materials.into_iter().map(|mut m| {
            m.texture = m.texture.map(|t| t + t0);
            m
        }));
        self.textures.extend(other.textures);
        self.colors = merge_attr(self.colors.take(), other.colors, nv_self, nv_other, Vec3::ONE);
        self.uvs = merge_attr(self.uvs.take(), other.uvs, nv_self, nv_other, Vec2::ZERO);
    }

    /// Bounds of the vertices.
    pub fn bounds(&self) -> Bounds {
        let mut b = Bounds::EMPTY;
        self.positions.iter().for_each(|&p| b.grow(p));
        b
    }

    /// Checks the mesh can be rendered: non-empty, finite vertices, indices
    /// and materials in range, attributes of the right length.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |msg: String| Err(SceneError::InvalidMesh { name: self.name.clone(), msg });
        if self.positions.is_empty() || self.triangles.is_empty() {
            return bad("has no triangles".into());
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return bad(format!("vertex {i} is not finite ({})", self.positions[i]));
        }
        let n = self.positions.len() as u32;
        if let Some((k, t)) = self.triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i >= n)) {
            return bad(format!("triangle {k} has index out of range {t:?} (only {n} vertices)"));
        }
        // Zero-area triangles are never hit; a mesh of nothing else would render an empty picture.
        let area2 = |t: &[u32; 3]| {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            (b - a).cross(c - a).length()
        };
        if self.triangles.iter().all(|t| area2(t) <= 1e-12) {
            return bad(format!(
                "all {} triangles are degenerate (zero area): there is nothing to render",
                self.triangles.len()
            ));
        }
        if self.triangle_material.len() != self.triangles.len() {
            return bad("triangle materials do not match the triangles".into());
        }
        if self.triangle_material.iter().any(|&m| m as usize >= self.materials.len()) {
            return bad("a triangle names a material that does not exist".into());
        }
        for (attr, len) in
            [("colours", self.colors.as_ref().map(|c| c.len())), ("uvs", self.uvs.as_ref().map(|u| u.len()))]
        {
            if len.is_some_and(|l| l != self.positions.len()) {
                return bad(format!("per-vertex {attr} do not match the vertices"));
            }
        }
        Ok(())
    }

    /// Turns a mesh whose front is +z so that its front is +x (the
    /// convention of every normalised mesh: front +x, y up, so the camera at
    /// θ = 0 sees the car's side and θ = 180° the mirror image of that side).
    pub fn front_z_to_x(&mut self) {
        let r = glam::Mat3::from_rotation_y(std::f32::consts::FRAC_PI_2);
        self.positions.iter_mut().for_each(|p| *p = r * *p);
    }

    /// ShapeNet's normalisation: centre the bounding box at the origin and
    /// scale it to a unit diagonal. Meshes are expected y up, front +x.
    pub fn normalize(&mut self) {
        let b = self.bounds();
        let diag = b.extent().length();
        let s = if diag > 0.0 { 1.0 / diag } else { 1.0 };
        let c = b.center();
        self.positions.iter_mut().for_each(|p| *p = (*p - c) * s);
    }

    /// The mesh mirrored about the xy-plane (z → −z, left ↔ right of a car),
    /// triangles re-wound.
    pub fn mirrored_z(&self) -> Mesh {
        let mut m = self.clone();
        m.positions.iter_mut().for_each(|p| p.z = -p.z);
        m.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        m
    }
}

fn merge_attr<T: Copy>(a: Option<Vec<T>>, b: Option<Vec<T>>, na: usize, nb: usize, fill: T) -> Option<Vec<T>> {
    match (a, b) {
        (None, None) => None,
        (a, b) => {
            let mut v = a.unwrap_or_else(|| vec![fill; na]);
            v.extend(b.unwrap_or_else(|| vec![fill; nb]));
            Some(v)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn triangle() -> Mesh {
        Mesh {
            name: "tri".into(),
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            triangles: vec![[0, 1, 2]],
            triangle_material: vec![0],
            materials: vec![Material::diffuse("m", Vec3::ONE)],
            ..Default::default()
        }
    }

    #[test]
    fn validation_catches_bad_meshes() {
        assert!(triangle().validate().is_ok());
        let mut m = triangle();
        m.positions[1].y = f32::NAN;
        assert!(m.validate().unwrap_err().to_string().contains("vertex 1 is not finite"));
        let mut m = triangle();
        m.triangles[0][2] = 9;
        assert!(m.validate().unwrap_err().to_string().contains("index out of range"));
        let m = Mesh { name: "empty".into(), ..Default::default() };
        assert!(m.validate().unwrap_err().to_string().contains("no triangles"));
    }

    #[test]
    fn normalize_centres_and_scales_to_unit_diagonal() {
        let mut m = triangle();
        m.positions.iter_mut().for_each(|p| *p = *p * 5.0 + Vec3::new(3.0, -2.0, 1.0));
        m.normalize();
        let b = m.bounds();
        assert!((b.extent().length() - 1.0).abs() < 1e-6);
        assert!(b.center().length() < 1e-6);
    }

    #[test]
    fn append_reindexes() {
        let mut a = triangle();
        let mut b = triangle();
        b.materials[0].base_color = Vec3::X;
        a.append(b);
        assert_eq!(a.triangles[1], [3, 4, 5]);
        assert_eq!(a.triangle_material, vec![0, 1]);
        assert!(a.validate().is_ok());
    }
}

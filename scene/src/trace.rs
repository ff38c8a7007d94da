//! What both renderers share ([`crate::render`]'s ray tracer and
//! [`crate::sketch`]'s line drawing): a mesh prepared for tracing and what a
//! render returns.

use super::bvh::Bvh;
use super::Mesh;
use geometry::camera::Ray;
use geometry::image::Image;
use glam::Vec3;

/// A mesh ready to render: its BVH and face normals.
pub struct PreparedMesh {
    pub mesh: Mesh,
    pub(crate) bvh: Bvh,
    pub(crate) normals: Vec<Vec3>,
}

impl PreparedMesh {
    /// Validates the mesh and builds its BVH.
    pub fn new(mesh: Mesh) -> Result<Self, super::SceneError> {
        mesh.validate()?;
        let bvh = Bvh::build(&mesh);
        let normals = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                (b - a).cross(c - a).normalize_or_zero()
            })
            .collect();
        Ok(PreparedMesh { mesh, bvh, normals })
    }

    /// The nearest hit of `ray` beyond `near`.
    pub(crate) fn intersect(&self, ray: &Ray, near: f32) -> Option<super::bvh::Hit> {
        self.bvh.intersect(ray, near, f32::INFINITY)
    }

    /// The unit normal of triangle `t` (by its winding).
    pub(crate) fn face_normal(&self, t: u32) -> Vec3 {
        self.normals[t as usize]
    }
}

/// What a render did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderStats {
    pub primary_rays: u64,
    pub shadow_rays: u64,
    pub diffuse_evals: u64,
    pub specular_evals: u64,
    pub ambient_evals: u64,
    pub texture_lookups: u64,
}

impl std::ops::Add for RenderStats {
    type Output = RenderStats;
    fn add(self, o: RenderStats) -> RenderStats {
        RenderStats {
            primary_rays: self.primary_rays + o.primary_rays,
            shadow_rays: self.shadow_rays + o.shadow_rays,
            diffuse_evals: self.diffuse_evals + o.diffuse_evals,
            specular_evals: self.specular_evals + o.specular_evals,
            ambient_evals: self.ambient_evals + o.ambient_evals,
            texture_lookups: self.texture_lookups + o.texture_lookups,
        }
    }
}

/// An image (display-encoded sRGB with alpha) and what it cost.
pub struct Render {
    pub image: Image,
    pub stats: RenderStats,
}

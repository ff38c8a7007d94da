//! `svrf render-mesh`: a mesh file or a procedural car seen at ring angles,
//! as one PNG row, rendered by `scene`'s ray tracer.

use crate::error::Result;
use geometry::camera::Camera;
use geometry::image::Image;
use scene::config::SceneConfig;
use scene::import::{load_mesh, load_mesh_as_is, Front};
use scene::render::{render, PreparedMesh};
use std::path::PathBuf;

/// What to preview.
#[derive(Clone, Debug)]
pub enum MeshSource {
    /// The n-th procedural car of the fleet of `seed`.
    Procedural { seed: u64, index: usize },
    /// A mesh file (OBJ, glTF, GLB), turned so its front is `front` and
    /// normalised like the dataset's cars.
    File { path: PathBuf, front: Front },
    /// A mesh file as it is, seen by the cameras `svrf render` uses: for
    /// files in a field's frame, such as `svrf export`'s.
    FileAsIs(PathBuf),
}

/// A preview's settings.
#[derive(Clone, Debug)]
pub struct PreviewConfig {
    pub source: MeshSource,
    /// Ring angles in degrees (0 sees the side, 90 the front).
    pub angles: Vec<f32>,
    /// Elevation above the xz-plane in degrees.
    pub elevation: f32,
    /// Each view's size in pixels.
    pub size: u32,
    pub scene: SceneConfig,
}

/// The views side by side, the mesh's name and the importer's warnings.
pub struct Preview {
    pub name: String,
    pub image: Image,
    pub views: usize,
    pub warnings: Vec<String>,
}

/// Renders `cfg.source` at every angle.
pub fn preview_mesh(cfg: &PreviewConfig) -> Result<Preview> {
    let (mesh, warnings) = match &cfg.source {
        MeshSource::Procedural { seed, index } => (scene::procedural::car(*seed, *index).1, Vec::new()),
        MeshSource::File { path, front } => {
            let m = load_mesh(path, *front)?;
            (m.mesh, m.warnings)
        }
        MeshSource::FileAsIs(path) => {
            let m = load_mesh_as_is(path)?;
            (m.mesh, m.warnings)
        }
    };
    let name = mesh.name.clone();
    let scene = PreparedMesh::new(mesh)?;
    let as_is = matches!(cfg.source, MeshSource::FileAsIs(_));
    let views: Vec<Image> = cfg
        .angles
        .iter()
        .map(|&deg| {
            let camera = if as_is {
                geometry::rig::Rig::with_out_size(cfg.size).camera_at(deg, cfg.elevation)
            } else {
                Camera::on_ring(deg, cfg.elevation, 3.0, 22.0, cfg.size, cfg.size)
            };
            render(&scene, &camera, &cfg.scene).image
        })
        .collect();
    Ok(Preview { name, image: Image::grid(&views, views.len()), views: views.len(), warnings })
}

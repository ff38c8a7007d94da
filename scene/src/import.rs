//! Mesh import: Wavefront OBJ + MTL (ShapeNet's format, through `tobj`,
//! with optional per-vertex colours) and glTF 2.0 / GLB (through `gltf`,
//! with node transforms, the base-colour factor and the base-colour
//! texture).
//!
//! Every mesh is normalised the same way: rotated so its front faces +x
//! (given where the file's front points, `--front`; the Kenney glTF cars
//! face +z, the default), then centred with a unit bounding-box diagonal
//! (ShapeNet's normalisation). Y is up. The camera at θ = 0 (on +z) then
//! sees the car's side, as the paper's canonical view.
//!
//! A texture that is missing or unreadable is not fatal: the material
//! falls back to its base colour and a warning says so.

use super::{Material, Mesh, SceneError, Texture};
use geometry::colour::srgb_to_linear;
use geometry::error::FileError;
use geometry::guard::guarded;
use glam::{Mat4, Vec2, Vec3};
use std::path::Path;

/// Where a file's front points (it is turned to +z).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Front {
    #[default]
    PlusZ,
    MinusZ,
    PlusX,
    MinusX,
}

impl std::str::FromStr for Front {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "+z" | "z" => Ok(Front::PlusZ),
            "-z" => Ok(Front::MinusZ),
            "+x" | "x" => Ok(Front::PlusX),
            "-x" => Ok(Front::MinusX),
            _ => Err(format!("front must be +z, -z, +x or -x, not {s:?}")),
        }
    }
}

impl Front {
    /// Rotation about y taking this direction to +z.
    fn to_plus_z(self) -> Mat4 {
        let deg: f32 = match self {
            Front::PlusZ => 0.0,
            Front::MinusZ => 180.0,
            Front::PlusX => -90.0,
            Front::MinusX => 90.0,
        };
        Mat4::from_rotation_y(deg.to_radians())
    }
}

/// An imported mesh and what went wrong along the way that was not fatal.
#[derive(Debug)]
pub struct Imported {
    pub mesh: Mesh,
    pub warnings: Vec<String>,
}

/// Loads `.obj`, `.gltf` or `.glb` by extension, validates and normalises it.
pub fn load_mesh(path: &Path, front: Front) -> Result<Imported, SceneError> {
    let mut imported = load_mesh_as_is(path)?;
    let rot = front.to_plus_z();
    imported.mesh.positions.iter_mut().for_each(|p| *p = rot.transform_point3(*p));
    imported.mesh.front_z_to_x();
    imported.mesh.normalize();
    Ok(imported)
}

/// Loads `.obj`, `.gltf` or `.glb` and validates it, as it is: no turn to
/// front +x and no normalisation (for files already in a field's frame,
/// such as `svrf export`'s).
pub fn load_mesh_as_is(path: &Path) -> Result<Imported, SceneError> {
    let fail = |msg: String| SceneError::from(FileError::format(path, msg));
    let meta = std::fs::metadata(path).map_err(|source| SceneError::from(FileError::io(path, source)))?;
    if meta.len() == 0 {
        return Err(fail("file is empty".into()));
    }
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    // The readers (tobj, gltf) panic on some malformed files: that is an error here.
    let read = |load: fn(&Path) -> Result<Imported, SceneError>, what: &str| {
        guarded(|| load(path))
            .map_err(|panic| fail(format!("not a readable {what} file (its reader failed: {panic})")))?
    };
    let mut imported = match ext.as_deref() {
        Some("obj") => read(load_obj, "OBJ")?,
        Some("gltf") | Some("glb") => read(load_gltf, "glTF")?,
        other => return Err(fail(format!("unsupported mesh format {other:?}: use .obj, .gltf or .glb"))),
    };
    imported.mesh.name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    imported.mesh.validate().map_err(|e| fail(e.to_string()))?;
    Ok(imported)
}

fn load_texture(path: &Path, warnings: &mut Vec<String>) -> Option<Texture> {
    match image::open(path) {
        Ok(img) => Some(texture_from(img)),
        Err(e) => {
            warnings.push(format!("texture {}: {e}; using the base colour", path.display()));
            None
        }
    }
}

fn texture_from(img: image::DynamicImage) -> Texture {
    let rgb = img.to_rgb8();
    let texels = rgb
        .pixels()
        .map(|p| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32).map(|v| srgb_to_linear(v / 255.0)))
        .collect();
    Texture { width: rgb.width(), height: rgb.height(), texels }
}

fn load_obj(path: &Path) -> Result<Imported, SceneError> {
    let fail = |msg: String| SceneError::from(FileError::format(path, msg));
    let opts = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, materials) =
        tobj::load_obj(path, &opts).map_err(|e| fail(format!("not a readable OBJ file ({e})")))?;
    let mut warnings = Vec::new();
    let obj_materials = materials.unwrap_or_else(|e| {
        warnings.push(format!("{}: materials unreadable ({e}); using grey", path.display()));
        Vec::new()
    });
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut mesh = Mesh::default();
    for m in &obj_materials {
        let base = m.diffuse.map(Vec3::from).unwrap_or(Vec3::splat(0.7));
        let mut mat = Material::diffuse(&m.name, base);
        if let Some(shininess) = m.shininess.filter(|s| *s > 1.0) {
            let ks = m.specular.map(|s| (s[0] + s[1] + s[2]) / 3.0).unwrap_or(0.0);
            if ks > 0.0 {
                mat.specular = Some((ks, shininess));
            }
        }
        if let Some(tex) = m.diffuse_texture.as_ref().filter(|t| !t.is_empty()) {
            if let Some(t) = load_texture(&dir.join(tex), &mut warnings) {
                mesh.textures.push(t);
                mat.texture = Some(mesh.textures.len() - 1);
            }
        }
        mesh.materials.push(mat);
    }
    let default_mat = mesh.materials.len() as u32;
    mesh.materials.push(Material::diffuse("default", Vec3::splat(0.7)));
    let any_colors = models.iter().any(|m| !m.mesh.vertex_color.is_empty());
    let any_uvs = models.iter().any(|m| !m.mesh.texcoords.is_empty());
    let (mut colors, mut uvs) = (Vec::new(), Vec::new());
    for model in &models {
        let m = &model.mesh;
        let v0 = mesh.positions.len() as u32;
        let nv = m.positions.len() / 3;
        mesh.positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        if any_colors {
            if m.vertex_color.len() == 3 * nv {
                // Display (sRGB) values, as MeshLab and Blender write them.
                colors.extend(m.vertex_color.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2]).map(srgb_to_linear)));
            } else {
                colors.extend(std::iter::repeat_n(Vec3::ONE, nv));
            }
        }
        if any_uvs {
            if m.texcoords.len() == 2 * nv {
                // OBJ's v points up; textures are stored top row first.
                uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], 1.0 - t[1])));
            } else {
                uvs.extend(std::iter::repeat_n(Vec2::ZERO, nv));
            }
        }
        let mat = m.material_id.filter(|&i| i < obj_materials.len()).map(|i| i as u32).unwrap_or(default_mat);
        for t in m.indices.chunks_exact(3) {
            mesh.triangles.push([t[0] + v0, t[1] + v0, t[2] + v0]);
            mesh.triangle_material.push(mat);
        }
    }
    mesh.colors = any_colors.then_some(colors);
    mesh.uvs = any_uvs.then_some(uvs);
    Ok(Imported { mesh, warnings })
}

fn load_gltf(path: &Path) -> Result<Imported, SceneError> {
    let fail = |msg: String| SceneError::from(FileError::format(path, msg));
    let bytes = std::fs::read(path).map_err(|source| SceneError::from(FileError::io(path, source)))?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| fail(format!("not a readable glTF file ({e})")))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let buffers = gltf::import_buffers(&gltf.document, Some(dir), gltf.blob.clone())
        .map_err(|e| fail(format!("glTF buffers unreadable ({e})")))?;
    let mut warnings = Vec::new();
    let mut mesh = Mesh::default();
    let mut uvs = Vec::new();
    gltf_materials(&gltf.document, &buffers, dir, path, &mut mesh, &mut warnings);
    let default_mat = mesh.materials.len() as u32;
    mesh.materials.push(Material::diffuse("default", Vec3::splat(0.7)));
    let scene = gltf
        .document
        .default_scene()
        .or_else(|| gltf.document.scenes().next())
        .ok_or_else(|| fail("glTF file has no scene".into()))?;
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(m) = node.mesh() {
            for prim in m.primitives() {
                let mut out = GltfOut { mesh: &mut mesh, uvs: &mut uvs, warnings: &mut warnings };
                gltf_primitive(&prim, world, &buffers, default_mat, path, &mut out)?;
            }
        }
        stack.extend(node.children().map(|c| (c, world)));
    }
    mesh.uvs = Some(uvs);
    if let Some(c) = &mut mesh.colors {
        c.resize(mesh.positions.len(), Vec3::ONE);
    }
    Ok(Imported { mesh, warnings })
}

/// What one glTF primitive adds to.
struct GltfOut<'a> {
    mesh: &'a mut Mesh,
    uvs: &'a mut Vec<Vec2>,
    warnings: &'a mut Vec<String>,
}

/// Every material of `doc`, with its base-colour texture when it loads.
fn gltf_materials(
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    dir: &Path,
    path: &Path,
    mesh: &mut Mesh,
    warnings: &mut Vec<String>,
) {
    let mut texture_of_image = std::collections::HashMap::new();
    for m in doc.materials() {
        let pbr = m.pbr_metallic_roughness();
        let f = pbr.base_color_factor();
        let mut mat = Material::diffuse(m.name().unwrap_or("material"), Vec3::new(f[0], f[1], f[2]));
        if let Some(info) = pbr.base_color_texture() {
            let image = info.texture().source();
            let idx = image.index();
            let tex = *texture_of_image.entry(idx).or_insert_with(|| {
                let loaded = match image.source() {
                    gltf::image::Source::Uri { uri, .. } => {
                        let p = dir.join(urlencoding_decode(uri));
                        load_texture(&p, warnings)
                    }
                    gltf::image::Source::View { view, .. } => {
                        let buf = &buffers[view.buffer().index()];
                        let slice = buf.get(view.offset()..view.offset() + view.length());
                        match slice.map(image::load_from_memory) {
                            Some(Ok(img)) => Some(texture_from(img)),
                            _ => {
                                warnings.push(format!(
                                    "{}: embedded texture {idx} unreadable; using the base colour",
                                    path.display()
                                ));
                                None
                            }
                        }
                    }
                };
                loaded.map(|t| {
                    mesh.textures.push(t);
                    mesh.textures.len() - 1
                })
            });
            mat.texture = tex;
        }
        mesh.materials.push(mat);
    }
}

/// One triangle primitive, its positions moved to the world by `world`.
fn gltf_primitive(
    prim: &gltf::Primitive,
    world: Mat4,
    buffers: &[gltf::buffer::Data],
    default_mat: u32,
    path: &Path,
    out: &mut GltfOut,
) -> Result<(), SceneError> {
    let fail = |msg: String| SceneError::from(FileError::format(path, msg));
    if prim.mode() != gltf::mesh::Mode::Triangles {
        out.warnings.push(format!("{}: skipped a non-triangle primitive", path.display()));
        return Ok(());
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let Some(pos) = reader.read_positions() else { return Ok(()) };
    let v0 = out.mesh.positions.len() as u32;
    let pos: Vec<Vec3> = pos.map(|p| world.transform_point3(Vec3::from(p))).collect();
    let nv = pos.len() as u32;
    out.mesh.positions.extend(&pos);
    let prim_uvs: Vec<Vec2> =
        reader.read_tex_coords(0).map(|t| t.into_f32().map(Vec2::from).collect()).unwrap_or_default();
    if prim_uvs.len() == pos.len() {
        out.uvs.extend(prim_uvs);
    } else {
        out.uvs.extend(std::iter::repeat_n(Vec2::ZERO, pos.len()));
    }
    // COLOR_0 (linear, by the spec) multiplies the material colour, as OBJ vertex colours do.
    if let Some(colors) = reader.read_colors(0) {
        let colors: Vec<Vec3> = colors.into_rgb_f32().map(Vec3::from).collect();
        if colors.len() == pos.len() {
            let before = out.mesh.positions.len() - pos.len();
            let all = out.mesh.colors.get_or_insert_with(Vec::new);
            all.resize(before, Vec3::ONE);
            all.extend(colors);
        }
    }
    let idx: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..nv).collect(),
    };
    if let Some(bad) = idx.iter().find(|&&i| i >= nv) {
        return Err(fail(format!("face index {bad} out of range ({nv} vertices in the primitive)")));
    }
    let mat = prim.material().index().map(|i| i as u32).unwrap_or(default_mat);
    for t in idx.chunks_exact(3) {
        out.mesh.triangles.push([t[0] + v0, t[1] + v0, t[2] + v0]);
        out.mesh.triangle_material.push(mat);
    }
    Ok(())
}

/// Decodes %XX escapes in a glTF URI.
fn urlencoding_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let Ok(v) = u8::from_str_radix(&uri[i + 1..i + 3], 16) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

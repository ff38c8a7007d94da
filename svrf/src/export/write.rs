//! Writers for exported meshes and point clouds: glTF 2.0 binary (GLB),
//! PLY (binary little-endian) and OBJ. Colours are the field's, which are
//! display (sRGB) values: PLY and OBJ store them as they are, as MeshLab and
//! Blender read them; glTF's `COLOR_0` is linear by the spec, so it gets
//! the sRGB → linear transfer. Every file is written atomically.

use super::FieldMesh;
use autodiff::io::atomic_write;
use geometry::colour::srgb_to_linear;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

fn bytes_of(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The mesh as a GLB: one node, one primitive with POSITION, NORMAL,
/// COLOR_0 and indices, and a white, rough, non-metallic material (so the
/// vertex colours are the surface colour).
pub fn glb(mesh: &FieldMesh) -> Vec<u8> {
    let n = mesh.positions.len();
    let pos: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
    let nrm: Vec<f32> = mesh.normals.iter().flat_map(|p| p.to_array()).collect();
    let col: Vec<f32> = mesh.colours.iter().flat_map(|c| c.map(srgb_to_linear)).collect();
    let idx: Vec<u8> = mesh.triangles.iter().flatten().flat_map(|i| i.to_le_bytes()).collect();
    let mut bin = Vec::new();
    let mut views = Vec::new();
    for (bytes, target) in [(bytes_of(&pos), 34962), (bytes_of(&nrm), 34962), (bytes_of(&col), 34962), (idx, 34963)] {
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len(), "target": target}));
        bin.extend(bytes);
    }
    let (lo, hi) = mesh.positions.iter().fold(([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]), |(lo, hi), p| {
        (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])))
    });
    let doc = json!({
        "asset": {"version": "2.0", "generator": "svrf export"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": mesh.name}],
        "meshes": [{"name": mesh.name, "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "COLOR_0": 2},
            "indices": 3, "material": 0, "mode": 4}]}],
        "materials": [{"name": "field colour", "pbrMetallicRoughness":
            {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC3"},
            {"bufferView": 3, "componentType": 5125, "count": 3 * mesh.triangles.len(), "type": "SCALAR"}],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
        "extras": mesh.extras,
    });
    let mut text = serde_json::to_vec(&doc).expect("JSON of plain values");
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((text.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(text);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}

fn to_byte(c: f32) -> u8 {
    (c.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Binary PLY: coloured vertices (with normals), and the triangles unless `points`.
pub fn ply(mesh: &FieldMesh, points: bool) -> Vec<u8> {
    let mut head = String::from("ply\nformat binary_little_endian 1.0\ncomment svrf export\n");
    for (k, v) in mesh.extras.as_object().into_iter().flatten() {
        let _ = writeln!(head, "comment {k} {v}");
    }
    let _ = writeln!(head, "element vertex {}", mesh.positions.len());
    head += "property float x\nproperty float y\nproperty float z\n";
    head += "property float nx\nproperty float ny\nproperty float nz\n";
    head += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    if !points {
        let _ = writeln!(head, "element face {}", mesh.triangles.len());
        head += "property list uchar uint vertex_indices\n";
    }
    head += "end_header\n";
    let mut out = head.into_bytes();
    for ((p, n), c) in mesh.positions.iter().zip(&mesh.normals).zip(&mesh.colours) {
        for v in p.to_array().into_iter().chain(n.to_array()) {
            out.extend(v.to_le_bytes());
        }
        out.extend(c.map(to_byte));
    }
    if !points {
        for t in &mesh.triangles {
            out.push(3);
            for i in t {
                out.extend(i.to_le_bytes());
            }
        }
    }
    out
}

/// OBJ with vertex colours (`v x y z r g b`) and normals.
pub fn obj(mesh: &FieldMesh) -> Vec<u8> {
    let mut s = String::from("# svrf export\n");
    for (k, v) in mesh.extras.as_object().into_iter().flatten() {
        let _ = writeln!(s, "# {k} {v}");
    }
    let _ = writeln!(s, "o {}", mesh.name);
    for (p, c) in mesh.positions.iter().zip(&mesh.colours) {
        let _ = writeln!(s, "v {} {} {} {:.4} {:.4} {:.4}", p.x, p.y, p.z, c[0], c[1], c[2]);
    }
    for n in &mesh.normals {
        let _ = writeln!(s, "vn {} {} {}", n.x, n.y, n.z);
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        let _ = writeln!(s, "f {a}//{a} {b}//{b} {c}//{c}");
    }
    s.into_bytes()
}

/// The export formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Format {
    Glb,
    Ply,
    Obj,
}

/// Writes `mesh` to `path` in `format` (a PLY point cloud when `points`).
pub fn write(mesh: &FieldMesh, format: Format, points: bool, path: &Path) -> Result<(), autodiff::Error> {
    let bytes = match format {
        Format::Glb => glb(mesh),
        Format::Ply => ply(mesh, points),
        Format::Obj => obj(mesh),
    };
    atomic_write(path, &bytes)
}

//! The valid files each target's mutations start from, all made here: a
//! cube OBJ with its MTL, a tetrahedron GLB from our exporter, the dataset's scene as JSON and
//! TOML, a two-car dataset's `split.json`, `transforms.json` and views, and
//! a `fast` fit's checkpoint.

use glam::Vec3;
use nerf::config::{FitConfig, Preset};
use scene::dataset::cars::{dataset_scene, generate, DatasetConfig, Split};
use std::path::PathBuf;
use std::sync::OnceLock;

pub const OBJ: &str = "mtllib car.mtl
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
vt 0 0
vt 1 0
vt 1 1
vn 0 0 1
usemtl paint
f 1/1/1 3/2/1 2/3/1
f 1/1/1 4/2/1 3/3/1
f 5/1/1 6/2/1 7/3/1
f 5/1/1 7/2/1 8/3/1
usemtl glass
f 1/1/1 2/2/1 6/3/1
f 1/1/1 6/2/1 5/3/1
f 4/1/1 8/2/1 7/3/1
f 4/1/1 7/2/1 3/3/1
f 1 5 8
f 1 8 4
f 2 3 7
f 2 7 6
";

pub const MTL: &str = "newmtl paint
Kd 0.8 0.1 0.1
Ks 0.5 0.5 0.5
Ns 64
newmtl glass
Kd 0.1 0.1 0.2
d 0.5
";

/// A tetrahedron as `svrf export` writes it: a GLB with positions, normals,
/// colours and u32 indices in one buffer.
pub fn glb() -> Vec<u8> {
    let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
    let mesh = svrf::export::FieldMesh {
        name: "tetrahedron".into(),
        normals: positions.iter().map(|p| (*p - Vec3::splat(0.25)).normalize()).collect(),
        colours: vec![[0.8, 0.1, 0.1]; 4],
        triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        positions,
        ..Default::default()
    };
    svrf::export::write::glb(&mesh)
}

pub fn scene_json() -> Vec<u8> {
    serde_json::to_string_pretty(&dataset_scene()).unwrap().into_bytes()
}

pub fn scene_toml() -> Vec<u8> {
    toml::to_string(&dataset_scene()).unwrap().into_bytes()
}

/// A two-car dataset (one held out, two views), rendered once per process.
pub fn dataset() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = crate::scratch().join("cars");
        let cfg = DatasetConfig { cars: 2, held_out: 1, views: 2, seed: 0, ..DatasetConfig::default() };
        generate(&dir, &cfg, |_, _| {}).unwrap();
        dir
    })
    .clone()
}

/// The dataset's train car's folder.
pub fn dataset_car() -> PathBuf {
    let data = dataset();
    let car = Split::load(&data).unwrap().train[0].clone();
    data.join(car)
}

/// A new `fast` fit's checkpoint file.
pub fn checkpoint() -> Vec<u8> {
    let dir = crate::scratch().join("fit");
    let path = nerf::train::Trainer::new(FitConfig::preset(Preset::Fast)).save(&dir).unwrap();
    std::fs::read(path).unwrap()
}

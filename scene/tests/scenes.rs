//! Scenes end to end: procedural cars, the real Kenney GLB cars, declared
//! effects (what they cost and what they change), the crop pipeline, and
//! bad input.

use geometry::camera::Camera;
use geometry::image::Image;
use glam::Vec3;
use scene::config::SceneConfig;
use scene::import::{load_mesh, Front};
use scene::procedural::{car, CarKind};
use scene::render::{render, PreparedMesh};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

fn kenney() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/real/kenney_racing_vehicles")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("svrf-scenes-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Bounding box (x0, y0, x1, y1) of alpha > 0.5 and the covered fraction.
fn silhouette(img: &Image) -> ((u32, u32, u32, u32), f32) {
    let (mut x0, mut y0, mut x1, mut y1, mut n) = (u32::MAX, u32::MAX, 0, 0, 0);
    for y in 0..img.height {
        for x in 0..img.width {
            if img.at(x, y)[3] > 0.5 {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                n += 1;
            }
        }
    }
    ((x0, y0, x1, y1), n as f32 / (img.width * img.height) as f32)
}

fn plain() -> SceneConfig {
    SceneConfig { shadows: false, specular: false, ambient: None, supersample: 1, ..SceneConfig::default() }
}

#[test]
fn at_least_317_distinct_symmetric_cars_of_every_kind() {
    let mut seen = HashSet::new();
    let mut kinds = HashSet::new();
    for i in 0..317 {
        let (spec, mesh) = car(7, i);
        mesh.validate().unwrap();
        kinds.insert(spec.kind.name());
        let key = format!(
            "{:?} {:.3} {:.3} {:.3} {:?}",
            spec.kind, spec.length, spec.body_height, spec.wheel_radius, spec.paint
        );
        assert!(seen.insert(key), "car {i} repeats an earlier car");
        // Mirror symmetry under z → −z: every vertex's mirror is a vertex.
        let q = |p: Vec3| ((p.x * 1e4).round() as i64, (p.y * 1e4).round() as i64, (p.z * 1e4).round() as i64);
        let set: HashSet<_> = mesh.positions.iter().map(|&p| q(p)).collect();
        assert!(
            mesh.positions.iter().all(|&p| set.contains(&q(Vec3::new(p.x, p.y, -p.z)))),
            "car {i} is not symmetric"
        );
        let b = mesh.bounds();
        assert!(
            (b.extent().length() - 1.0).abs() < 1e-4 && b.extent().x > b.extent().z,
            "car {i}: long axis must be x"
        );
    }
    assert_eq!(kinds.len(), CarKind::ALL.len());
    // Same seed, same car; another seed, another car.
    assert_eq!(car(7, 5).0, car(7, 5).0);
    assert_ne!(car(7, 5).0, car(8, 5).0);
}

/// A procedural car renders as a car: wider from the side (θ = 0) than from
/// the front (θ = 90°), and views from θ and 180° − θ... are mirror images:
/// the silhouette seen from θ equals the mirrored silhouette from 180° − θ
/// (reflection z → −z maps the camera at θ to the one at 180° − θ).
#[test]
fn procedural_car_silhouettes_and_symmetry() {
    let (_, mesh) = car(1, 0);
    let scene = PreparedMesh::new(mesh).unwrap();
    let at = |deg: f32| render(&scene, &Camera::paper(deg, 96), &plain()).image;
    let (front, side) = (at(90.0), at(0.0));
    let ((fx0, fy0, fx1, fy1), cf) = silhouette(&front);
    let ((sx0, sy0, sx1, sy1), cs) = silhouette(&side);
    assert!(cf > 0.05 && cs > 0.05, "coverage {cf} {cs}");
    let aspect_front = (fx1 - fx0 + 1) as f32 / (fy1 - fy0 + 1) as f32;
    let aspect_side = (sx1 - sx0 + 1) as f32 / (sy1 - sy0 + 1) as f32;
    assert!(aspect_side > 1.6 * aspect_front, "side {aspect_side} vs front {aspect_front}");
    // θ and 180° − θ see mirror-image silhouettes (the symmetry assumption).
    let (a, b) = (at(35.0), at(145.0).mirrored());
    let (c, d) = (at(0.0), at(180.0).mirrored());
    let mismatch0 = c.data.iter().zip(&d.data).filter(|(p, q)| (p[3] > 0.5) != (q[3] > 0.5)).count();
    assert!(mismatch0 <= 2, "{mismatch0} silhouette pixels differ between 0° and mirrored 180°");
    let mismatch = a.data.iter().zip(&b.data).filter(|(p, q)| (p[3] > 0.5) != (q[3] > 0.5)).count();
    assert!(mismatch <= 2, "{mismatch} silhouette pixels differ");
}

#[test]
fn kenney_glb_cars_load_and_render_recognisably() {
    let mut total_tris = 0;
    for color in ["green", "purple", "red", "yellow"] {
        let path = kenney().join(format!("vehicle-truck-{color}.glb"));
        let imported = load_mesh(&path, Front::PlusZ).unwrap();
        assert!(imported.warnings.is_empty(), "{:?}", imported.warnings);
        let mesh = imported.mesh;
        total_tris += mesh.triangles.len();
        assert!(!mesh.textures.is_empty(), "{color}: the palette texture must load");
        let b = mesh.bounds();
        assert!((b.extent().length() - 1.0).abs() < 1e-4);
        assert!(b.extent().x > 1.5 * b.extent().z, "{color}: front must be along x, extent {}", b.extent());
        let scene = PreparedMesh::new(mesh).unwrap();
        let cfg = SceneConfig { supersample: 1, ..SceneConfig::default() };
        let front = render(&scene, &Camera::paper(90.0, 96), &cfg).image;
        let side = render(&scene, &Camera::paper(0.0, 96), &cfg).image;
        let ((fx0, fy0, fx1, fy1), cf) = silhouette(&front);
        let ((sx0, sy0, sx1, sy1), cs) = silhouette(&side);
        assert!(cf > 0.05 && cf < 0.6 && cs > 0.05 && cs < 0.6, "{color}: coverage {cf} {cs}");
        let af = (fx1 - fx0 + 1) as f32 / (fy1 - fy0 + 1) as f32;
        let side_aspect = (sx1 - sx0 + 1) as f32 / (sy1 - sy0 + 1) as f32;
        assert!(side_aspect > 1.5 * af, "{color}: side {side_aspect} front {af}");
        // Centred, touching neither edge.
        assert!(sx0 > 0 && sx1 < 95 && fx0 > 0 && fx1 < 95);
        // The texture gives colour: the lit car is not grey.
        let lit: Vec<[f32; 4]> = side.data.iter().copied().filter(|p| p[3] > 0.99).collect();
        let chroma =
            lit.iter().map(|p| p[0].max(p[1]).max(p[2]) - p[0].min(p[1]).min(p[2])).sum::<f32>() / lit.len() as f32;
        assert!(chroma > 0.05, "{color}: mean chroma {chroma}");
    }
    assert_eq!(total_tris, 1104 + 814 + 946 + 989, "triangle counts of SOURCES.md");
}

#[test]
fn effects_declared_off_cost_nothing() {
    let (_, mesh) = car(3, 2);
    let scene = PreparedMesh::new(mesh).unwrap();
    let cam = Camera::paper(30.0, 48);
    let px = 48 * 48;
    let off = render(&scene, &cam, &plain()).stats;
    assert_eq!(off.primary_rays, px);
    assert_eq!((off.shadow_rays, off.specular_evals, off.ambient_evals), (0, 0, 0));
    assert!(off.diffuse_evals > 0);
    let all = render(&scene, &cam, &SceneConfig { supersample: 3, ..SceneConfig::default() }).stats;
    assert_eq!(all.primary_rays, 9 * px);
    assert!(all.shadow_rays > 0 && all.specular_evals > 0 && all.ambient_evals > 0);
    // Specular declared on, but a scene of diffuse materials: still no specular work.
    let (_, mut matte) = car(3, 2);
    matte.materials.iter_mut().for_each(|m| m.specular = None);
    let matte = PreparedMesh::new(matte).unwrap();
    let s = render(&matte, &cam, &SceneConfig { specular: true, shadows: false, ..plain() }).stats;
    assert_eq!(s.specular_evals, 0);
    // No lights, no light work.
    let dark = render(&scene, &cam, &SceneConfig { lights: vec![], shadows: true, ..plain() }).stats;
    assert_eq!((dark.shadow_rays, dark.diffuse_evals), (0, 0));
}

#[test]
fn each_effect_changes_the_image_as_it_should() {
    let (_, mesh) = car(3, 4);
    let scene = PreparedMesh::new(mesh).unwrap();
    let cam = Camera::on_ring(40.0, 20.0, 3.0, 22.0, 64, 64);
    let base = render(&scene, &cam, &plain()).image;
    let lum = |p: &[f32; 4]| p[0] + p[1] + p[2];
    let compare = |other: &Image| {
        let (mut up, mut down) = (0, 0);
        for (a, b) in base.data.iter().zip(&other.data) {
            let d = lum(b) - lum(a);
            up += usize::from(d > 1e-4);
            down += usize::from(d < -1e-4);
        }
        (up, down)
    };
    let shadows = render(&scene, &cam, &SceneConfig { shadows: true, ..plain() }).image;
    let (up, down) = compare(&shadows);
    assert!(down > 0 && up == 0, "shadows only darken: up {up} down {down}");
    let spec = render(&scene, &cam, &SceneConfig { specular: true, ..plain() }).image;
    let (up, down) = compare(&spec);
    assert!(up > 0 && down == 0, "specular only brightens: up {up} down {down}");
    let amb = render(&scene, &cam, &SceneConfig { ambient: Some(0.1), ..plain() }).image;
    let (up, down) = compare(&amb);
    assert!(up > 0 && down == 0, "ambient only brightens: up {up} down {down}");
    // Supersampling: fractional alpha appears only along the silhouette.
    let ss = render(&scene, &cam, &SceneConfig { supersample: 4, ..plain() }).image;
    let partial = ss.data.iter().filter(|p| p[3] > 0.0 && p[3] < 1.0).count();
    assert!(partial > 20 && base.data.iter().all(|p| p[3] == 0.0 || p[3] == 1.0));
    assert!(partial < ss.data.iter().filter(|p| p[3] == 1.0).count());
}

/// Rendering the cropped camera (eq. 4) gives exactly the crop of the full
/// render: the rays land on the same scene points.
#[test]
fn cropped_camera_renders_the_crop() {
    let (_, mesh) = car(2, 1);
    let scene = PreparedMesh::new(mesh).unwrap();
    let full_cam = Camera::paper(120.0, 128);
    let full = render(&scene, &full_cam, &plain()).image.crop(15);
    let direct = render(&scene, &full_cam.cropped(15), &plain()).image;
    assert_eq!((direct.width, direct.height), (98, 98));
    let max = full
        .data
        .iter()
        .zip(&direct.data)
        .map(|(a, b)| (0..4).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max))
        .fold(0.0, f32::max);
    assert!(max < 1e-3, "max difference {max}");
}

#[test]
fn bad_meshes_get_clear_errors() {
    let d = tmp("bad");
    let missing = load_mesh(&d.join("nope.glb"), Front::PlusZ).unwrap_err().to_string();
    assert!(missing.contains("nope.glb"), "{missing}");
    std::fs::write(d.join("empty.obj"), "").unwrap();
    assert!(load_mesh(&d.join("empty.obj"), Front::PlusZ).unwrap_err().to_string().contains("empty"));
    let glb = std::fs::read(kenney().join("vehicle-truck-red.glb")).unwrap();
    std::fs::write(d.join("trunc.glb"), &glb[..glb.len() / 3]).unwrap();
    let e = load_mesh(&d.join("trunc.glb"), Front::PlusZ).unwrap_err().to_string();
    assert!(e.contains("trunc.glb"), "{e}");
    std::fs::write(d.join("corrupt.glb"), b"glTF\x02\x00\x00\x00garbage").unwrap();
    assert!(load_mesh(&d.join("corrupt.glb"), Front::PlusZ).unwrap_err().to_string().contains("corrupt.glb"));
    std::fs::write(d.join("nan.obj"), "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n").unwrap();
    let e = load_mesh(&d.join("nan.obj"), Front::PlusZ).unwrap_err().to_string();
    assert!(e.contains("nan.obj") && e.contains("not finite"), "{e}");
    std::fs::write(d.join("range.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let e = load_mesh(&d.join("range.obj"), Front::PlusZ).unwrap_err().to_string();
    assert!(e.contains("range.obj"), "{e}");
    // Only degenerate triangles (three equal vertices; three on a line): an error, not an empty picture.
    std::fs::write(d.join("flat.obj"), "v 1 1 1\nv 1 1 1\nv 1 1 1\nv 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 4 5 6\n")
        .unwrap();
    let e = load_mesh(&d.join("flat.obj"), Front::PlusZ).unwrap_err().to_string();
    assert!(e.contains("flat.obj") && e.contains("degenerate"), "{e}");
    std::fs::write(d.join("x.stl"), "solid").unwrap();
    assert!(load_mesh(&d.join("x.stl"), Front::PlusZ).unwrap_err().to_string().contains("unsupported"));
    // A GLB whose texture is missing falls back to the base colour, with a warning.
    std::fs::write(d.join("notex.glb"), &glb).unwrap();
    let imported = load_mesh(&d.join("notex.glb"), Front::PlusZ).unwrap();
    assert!(imported.mesh.textures.is_empty());
    assert!(
        imported.warnings.iter().any(|w| w.contains("colormap.png") && w.contains("base colour")),
        "{:?}",
        imported.warnings
    );
    // OBJ with vertex colours and an MTL whose texture is unreadable.
    std::fs::write(d.join("c.mtl"), "newmtl paint\nKd 1 1 1\nmap_Kd broken.png\n").unwrap();
    std::fs::write(d.join("broken.png"), b"not an image").unwrap();
    std::fs::write(
        d.join("c.obj"),
        "mtllib c.mtl\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nusemtl paint\nf 1 2 3\n",
    )
    .unwrap();
    let imported = load_mesh(&d.join("c.obj"), Front::PlusZ).unwrap();
    assert!(imported.warnings.iter().any(|w| w.contains("broken.png")), "{:?}", imported.warnings);
    let colors = imported.mesh.colors.unwrap();
    assert_eq!(colors[0], Vec3::X);
    std::fs::remove_dir_all(&d).unwrap();
}

/// The dataset renders only the pixels its crop keeps (`render_region`):
/// each must be exactly the whole render's pixel, shadows and specular on,
/// 2×2 supersampled, and a sketch (which renders whole and is cut); only
/// the kept pixels' primary rays are traced.
#[test]
fn a_cropped_region_renders_exactly_the_whole_renders_pixels() {
    use scene::dataset::cars::{dataset_scene, dataset_sketch};
    use scene::render::{render_region, PixelRect};
    let scene = PreparedMesh::new(car(5, 1).1).unwrap();
    let cam = Camera::paper(40.0, 64);
    let lit = SceneConfig { supersample: 2, ..SceneConfig::default() };
    let sketch = SceneConfig { sketch: Some(dataset_sketch(0)), ..dataset_scene() };
    for cfg in [dataset_scene(), lit, sketch] {
        let whole = render(&scene, &cam, &cfg);
        let part = render_region(&scene, &cam, &cfg, PixelRect::cropped(&cam, 10));
        let cut = whole.image.crop(10);
        assert_eq!((part.image.width, part.image.height), (44, 44));
        let bits = |img: &Image| img.data.iter().flatten().map(|v| v.to_bits()).collect::<Vec<u32>>();
        assert_eq!(bits(&part.image), bits(&cut), "sketch: {}", cfg.sketch.is_some());
        assert!(cut.data.iter().any(|p| p[3] > 0.5), "the crop shows no car: the test would prove little");
        if cfg.sketch.is_none() {
            let n = cfg.supersample.max(1) as u64;
            assert_eq!(part.stats.primary_rays, 44 * 44 * n * n);
        }
    }
}

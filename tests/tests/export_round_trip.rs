//! `svrf::export` end to end: the shipped prior turns a car it never saw
//! into a field, the field's surface is exported, read back through the
//! `gltf` crate (with its validation) and through our importer, and our
//! renderer's silhouettes of the exported file match the field's own
//! opacity at the six ring angles.

use geometry::metrics::{psnr, silhouette_iou};
use geometry::rig::{Rig, EVAL_ANGLES};
use nerf::prior::fitted::PriorFit;
use nerf::prior::train::load_prior;
use nerf::render::Render;
use scene::config::SceneConfig;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::import::load_mesh_as_is;
use scene::procedural;
use scene::render::{render, PreparedMesh};
use std::path::Path;
use svrf::export::write::{glb, obj, ply};
use svrf::export::{extract, ExportConfig, ExportError, Threshold};

/// The default prior applied to the first car after its train cars.
fn prior_fit() -> PriorFit {
    let (model, meta) = load_prior(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/prior.safetensors")).unwrap();
    let mesh = procedural::car(meta.dataset_seed, meta.cars.len()).1;
    let scene = PreparedMesh::new(mesh).unwrap();
    let rig = Rig::default();
    let image = render_view(&rig, &scene, 0.0, &dataset_scene(), String::new()).0.image.unwrap();
    PriorFit::new(model, meta, image, 0.0, &rig).unwrap()
}

#[test]
fn an_exported_mesh_renders_with_the_fields_silhouettes_and_reads_back_valid() {
    autodiff::set_threads_to_cores();
    let fit = prior_fit();
    let cfg = ExportConfig { resolution: 96, ..ExportConfig::default() };
    let mesh = extract(&fit, &cfg, "car").unwrap();
    let iou = mesh.extras["calibration_iou"].as_f64().unwrap();
    let tau = mesh.extras["threshold_sigma"].as_f64().unwrap();
    println!("τ = {tau:.3}, calibration IoU {iou:.3}, {} triangles", mesh.triangles.len());
    assert!(mesh.triangles.len() > 1000, "{} triangles", mesh.triangles.len());
    let d = std::env::temp_dir().join(format!("svrf-export-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let path = d.join("car.glb");
    std::fs::write(&path, glb(&mesh)).unwrap();
    // The gltf crate's own reader validates the document.
    let bytes = std::fs::read(&path).unwrap();
    let doc = gltf::Gltf::from_slice(&bytes).expect("a valid glTF binary");
    let prim = doc.document.meshes().next().unwrap().primitives().next().unwrap();
    assert!(prim.get(&gltf::Semantic::Colors(0)).is_some() && prim.get(&gltf::Semantic::Normals).is_some());

    // Our renderer, on the file as it is, with the field's own cameras.
    let back = load_mesh_as_is(&path).unwrap().mesh;
    assert_eq!(back.positions.len(), mesh.positions.len());
    let scene = PreparedMesh::new(back).unwrap();
    let rig = Rig::default();
    // The same surface in one colour, the vertex colours' mean: what the colours must beat.
    let mut flat = mesh.clone();
    let n = flat.colours.len() as f32;
    let mean = flat.colours.iter().fold([0.0f32; 3], |a, c| [a[0] + c[0] / n, a[1] + c[1] / n, a[2] + c[2] / n]);
    flat.colours.iter_mut().for_each(|c| *c = mean);
    let flat = PreparedMesh::new(flat.to_scene_mesh()).unwrap();
    let (mut ious, mut psnrs, mut flat_psnrs) = (Vec::new(), Vec::new(), Vec::new());
    for deg in EVAL_ANGLES {
        let camera = rig.camera(deg);
        let field = fit.render(&camera).image;
        let file = render(&scene, &camera, &SceneConfig::unlit()).image;
        ious.push(silhouette_iou(&file, &field));
        psnrs.push(psnr(&file, &field));
        flat_psnrs.push(psnr(&render(&flat, &camera, &SceneConfig::unlit()).image, &field));
    }
    let mean_of = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (mean_psnr, flat_psnr) = (mean_of(&psnrs), mean_of(&flat_psnrs));
    println!("unlit render of the file vs the field: PSNR {psnrs:.2?} (mean {mean_psnr:.2} dB; one colour: {flat_psnr:.2} dB)");
    assert!(
        mean_psnr >= 22.0 && mean_psnr >= flat_psnr + 1.0,
        "colours: {mean_psnr:.2} dB, one colour {flat_psnr:.2} dB"
    );
    let mean_iou = ious.iter().sum::<f64>() / ious.len() as f64;
    println!("silhouette IoU, exported file vs field: {ious:.3?} (mean {mean_iou:.3})");
    assert!(mean_iou >= 0.9, "mean silhouette IoU {mean_iou:.3}: {ious:.3?}");
    assert!(ious.iter().all(|&v| v >= 0.8), "{ious:.3?}");

    // OBJ reads back through our importer with every vertex; PLY's header counts them.
    std::fs::write(d.join("car.obj"), obj(&mesh)).unwrap();
    let o = load_mesh_as_is(&d.join("car.obj")).unwrap().mesh;
    assert_eq!((o.positions.len(), o.triangles.len()), (mesh.positions.len(), mesh.triangles.len()));
    let p = ply(&mesh, true);
    let head = String::from_utf8_lossy(&p[..p.windows(10).position(|w| w == b"end_header").unwrap()]).into_owned();
    assert!(head.contains(&format!("element vertex {}", mesh.positions.len())) && !head.contains("element face"));
    // 27 bytes a point: six floats and three colour bytes.
    assert_eq!(p.len() - head.len() - "end_header\n".len(), 27 * mesh.positions.len());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_threshold_above_every_density_is_a_clear_error() {
    autodiff::set_threads_to_cores();
    let fit = prior_fit();
    let cfg = ExportConfig { resolution: 16, threshold: Threshold::Sigma(1e9), ..ExportConfig::default() };
    match extract(&fit, &cfg, "car") {
        Err(e @ ExportError::NoSurface { .. }) => assert!(e.to_string().contains("no surface at σ = 1000000000")),
        other => panic!("expected NoSurface, got {:?}", other.map(|m| m.triangles.len())),
    }
    let bad = ExportConfig { resolution: 16, threshold: Threshold::Sigma(f32::NAN), ..ExportConfig::default() };
    assert!(extract(&fit, &bad, "car").unwrap_err().to_string().contains("--threshold"));
}

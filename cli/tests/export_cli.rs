//! `svrf export` end to end: a plain fit and a prior fit out as GLB, PLY
//! (mesh and points) and OBJ, previewed by `svrf render-mesh --no-normalize`,
//! and its errors.

use crate::common;

use crate::common::{fails, ok, s, svrf};
use std::path::Path;

fn models() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../models"))
}

#[test]
fn fits_export_to_every_format_and_the_file_previews_as_it_is() {
    let d = common::tmp("export", "flow");
    let (_, _, canon) = common::two_car_dataset(&d);
    let prior_fit = d.join("prior-fit");
    let prior = models().join("prior.safetensors");
    ok(&svrf(&["fit", "--prior", s(&prior), "--image", s(&canon), "--out", s(&prior_fit)]));
    let glb = d.join("car.glb");
    let text = ok(&svrf(&["export", "--checkpoint", s(&prior_fit), "--resolution", "48", "--out", s(&glb)]));
    assert!(text.contains("auto, silhouette IoU") && text.contains("triangles"), "{text}");
    assert_eq!(&std::fs::read(&glb).unwrap()[..4], b"glTF");
    let ply = d.join("points.ply");
    let text =
        ok(&svrf(&["export", "--checkpoint", s(&prior_fit), "--resolution", "32", "--points", "--out", s(&ply)]));
    assert!(text.contains("points"), "{text}");
    assert!(std::fs::read(&ply).unwrap().starts_with(b"ply\nformat binary_little_endian 1.0\n"));
    let preview = d.join("preview.png");
    ok(&svrf(&["render-mesh", s(&glb), "--no-normalize", "--unlit", "--size", "32", "--out", s(&preview)]));
    let img = geometry::image::Image::load(&preview).unwrap();
    assert_eq!((img.width, img.height), (6 * 32, 32));
    assert!(img.data.iter().filter(|p| p[0] + p[1] + p[2] > 0.1).count() > 6 * 50, "the preview is empty");

    // kill -9 at several moments of an export over an existing file: the file is always the old
    // whole mesh or a new whole one, and the next export leaves no temporary file behind.
    let before = std::fs::read(&glb).unwrap();
    for delay_ms in [5, 20, 60, 150, 400] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_svrf"))
            .args(["export", "--checkpoint", s(&prior_fit), "--resolution", "64", "--out", s(&glb)])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = child.kill(); // SIGKILL; the export may have finished already
        child.wait().unwrap();
        let now = std::fs::read(&glb).unwrap();
        assert!(
            now == before || scene::import::load_mesh_as_is(&glb).is_ok(),
            "killed at {delay_ms} ms: a partial GLB"
        );
    }
    ok(&svrf(&["export", "--checkpoint", s(&prior_fit), "--resolution", "48", "--out", s(&glb)]));
    let temps: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(temps.is_empty(), "temporary files left: {:?}", temps.iter().map(|e| e.file_name()).collect::<Vec<_>>());

    // A plain per-scene fit exports too (the density its renders integrate), as OBJ.
    let fit = d.join("fit");
    ok(&svrf(&["fit", "--image", s(&canon), "--steps", "60", "--symmetry", "--out", s(&fit)]));
    let obj = d.join("fit.obj");
    ok(&svrf(&["export", "--checkpoint", s(&fit), "--resolution", "32", "--out", s(&obj)]));
    let text = std::fs::read_to_string(&obj).unwrap();
    assert!(text.starts_with("# svrf export") && text.contains("\nf "), "{}", &text[..200.min(text.len())]);

    // Errors: no surface at the threshold, a point cloud in a mesh format, no checkpoint.
    let out = d.join("x.glb");
    fails(&svrf(&["export", "--checkpoint", s(&prior_fit), "--threshold", "1e9", "--out", s(&out)]), "no surface at σ");
    fails(&svrf(&["export", "--checkpoint", s(&prior_fit), "--points", "--out", s(&out)]), "--points writes a PLY");
    fails(&svrf(&["export", "--checkpoint", s(&d.join("nothing")), "--out", s(&out)]), "nothing");
    fails(&svrf(&["export", "--checkpoint", s(&prior_fit), "--resolution", "4", "--out", s(&out)]), "--resolution");
    assert!(!out.exists(), "a failed export wrote a file");
    std::fs::remove_dir_all(&d).unwrap();
}

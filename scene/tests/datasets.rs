//! Datasets on disk: the SRN reader on the real SSDNeRF camera path, the
//! generator's NeRF-synthetic output read back, and bad files.

use geometry::rig::Rig;
use glam::Vec3;
use scene::dataset::cars::{generate, DatasetConfig, Split};
use scene::dataset::{nerf_synthetic, srn};
use std::path::{Path, PathBuf};

fn srn_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/real/ssdnerf_srn_camera_spiral_cars")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("svrf-datasets-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn srn_reader_on_the_ssdnerf_spiral() {
    let (intr, views) = srn::read(&srn_dir(), false).unwrap();
    assert_eq!((intr.focal, intr.cx, intr.cy, intr.width, intr.height), (131.25, 64.0, 64.0, 128, 128));
    approx::assert_relative_eq!(
        intr.fov_x().to_degrees(),
        2.0 * (64.0f32 / 131.25).atan().to_degrees(),
        max_relative = 1e-6
    );
    assert_eq!(views.len(), 251);
    for v in &views {
        let cam = v.camera();
        cam.validate().unwrap();
        let pos = cam.position();
        approx::assert_relative_eq!(pos.length(), 1.3, max_relative = 1e-4);
        // SRN's upper hemisphere (z ≥ 0, z-up) is our y ≥ 0.
        assert!(pos.y >= -1e-4, "{}: {pos}", v.name);
        // Our camera looks down its −z axis, at the origin.
        let look = -cam.c2w.z_axis.truncate();
        assert!(look.dot(-pos.normalize()) > 0.9999, "{}", v.name);
        // The image centre ray passes through the origin.
        let r = cam.ray(64.0, 64.0);
        assert!(r.at(pos.length()).length() < 1e-3);
    }
    // Images are required when asked for: this path has none.
    let e = srn::read(&srn_dir(), true).unwrap_err().to_string();
    assert!(e.contains("rgb") && e.contains("000000.png"), "{e}");
}

#[test]
fn srn_bad_files() {
    let d = tmp("srn");
    std::fs::create_dir_all(d.join("pose")).unwrap();
    std::fs::write(d.join("intrinsics.txt"), "abc\n").unwrap();
    assert!(srn::read(&d, false).unwrap_err().to_string().contains("intrinsics.txt"));
    std::fs::write(d.join("intrinsics.txt"), "100 32 32 0.\n0. 0. 0.\n1.\n64 64\n").unwrap();
    std::fs::write(d.join("pose/000.txt"), "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0\n").unwrap();
    assert!(srn::read(&d, false).unwrap_err().to_string().contains("expected 16 numbers"));
    std::fs::write(d.join("pose/000.txt"), "1 0 0 0 0 1 0 0 0 0 1 nan 0 0 0 1\n").unwrap();
    let e = srn::read(&d, false).unwrap_err().to_string();
    assert!(e.contains("000.txt") && e.contains("non-finite"), "{e}");
    std::fs::write(d.join("pose/000.txt"), "2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n").unwrap();
    assert!(srn::read(&d, false).unwrap_err().to_string().contains("not orthonormal"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn generated_dataset_reads_back_with_matching_cameras() {
    let d = tmp("gen");
    let cfg = DatasetConfig {
        cars: 3,
        views: 2,
        held_out: 1,
        rig: Rig { render_size: 64, crop: 8, out_size: 16 },
        ..DatasetConfig::default()
    };
    let calls = std::cell::Cell::new(0);
    let summary = generate(&d, &cfg, |done, total| {
        assert_eq!(total, 3);
        calls.set(done);
    })
    .unwrap();
    assert_eq!(calls.get(), 3);
    // 3 cars × (2 views + canonical), then the held-out car's 6 eval and 24 width views.
    assert_eq!(summary.images, 3 * (2 + 1) + 6 + 24);
    let split = Split::load(&d).unwrap();
    assert_eq!((split.train.len(), split.held_out.len()), (2, 1));
    for name in split.train.iter().chain(&split.held_out) {
        let views = nerf_synthetic::read(&d.join(name), true).unwrap();
        assert_eq!(views.len(), 2);
        let img = views[0].image.as_ref().unwrap();
        assert_eq!((img.width, img.height), (16, 16));
        assert!(img.data.iter().any(|p| p[3] > 0.5), "{name}: the car is visible");
        let canon = nerf_synthetic::read(&d.join(name).join("canonical"), true).unwrap();
        let c = canon[0].camera();
        let want = cfg.rig.camera(0.0);
        assert!((c.position() - want.position()).length() < 1e-5);
        approx::assert_relative_eq!(c.fov_x, want.fov_x, max_relative = 1e-6);
        // θ = 0 sits on +z.
        assert!((c.position().normalize() - Vec3::Z).length() < 1e-5);
    }
    let eval = nerf_synthetic::read(&d.join(&split.held_out[0]).join("eval"), true).unwrap();
    assert_eq!(eval.len(), 6);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn malformed_transforms_and_images_are_clear_errors() {
    let d = tmp("bad");
    std::fs::write(d.join("transforms.json"), "{\"camera_angle_x\": 0.5, \"frames\": [").unwrap();
    let e = nerf_synthetic::read(&d, false).unwrap_err().to_string();
    assert!(e.contains("transforms.json") && e.contains("malformed"), "{e}");
    let frame = |m: &str| {
        format!("{{\"camera_angle_x\": 0.5, \"frames\": [{{\"file_path\": \"./a\", \"transform_matrix\": {m}}}]}}")
    };
    std::fs::write(d.join("transforms.json"), frame("[[1,0,0,0],[0,1,0,0],[0,0,1,1e999],[0,0,0,1]]")).unwrap();
    assert!(nerf_synthetic::read(&d, false).is_err());
    std::fs::write(d.join("transforms.json"), frame("[[0,0,0,0],[0,0,0,0],[0,0,0,0],[0,0,0,1]]")).unwrap();
    let e = nerf_synthetic::read(&d, false).unwrap_err().to_string();
    assert!(e.contains("frame 0") && e.contains("orthonormal"), "{e}");
    std::fs::write(d.join("transforms.json"), frame("[[1,0,0,0],[0,1,0,0],[0,0,1,3],[0,0,0,1]]")).unwrap();
    // Missing image file.
    let e = nerf_synthetic::read(&d, true).unwrap_err().to_string();
    assert!(e.contains("a.png"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

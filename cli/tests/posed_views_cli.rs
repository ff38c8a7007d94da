//! `svrf fit --views` on a dataset that is not ours in shape: the
//! NeRF-synthetic layout (cameras on a hemisphere at radius 4, an object
//! spanning ±1.5, RGBA frames), made by our renderer (`dataset::hemisphere`).
//! Near and far come from each camera and the scene bound derived from the
//! poses; the full-length measurement (docs/guide/posed-datasets.md) is `scripts/views-fit.sh`.

use crate::common;

use crate::common::{fails, ok, s, svrf};
use geometry::image::Image;
use geometry::metrics::psnr;
use scene::dataset::hemisphere::{write, HemisphereConfig};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    common::tmp("views", name)
}

#[test]
fn a_nerf_synthetic_scene_fits_and_its_held_out_view_matches() {
    let data = tmp("hemisphere");
    let cfg = HemisphereConfig::default();
    let views = write(&data, &cfg).unwrap();
    let out = tmp("fit");
    // 500 steps, not the default 2000, and the occupancy grid, to keep the test short
    // (docs/guide/posed-datasets.md gives the default's run). Measured on a 2-core Zen 1 VM
    // after 500 steps: 21.79 dB, IoU 0.959 held out (every sample: 21.83 dB, IoU 0.958;
    // 800 steps cleared 22.5 dB).
    let text = ok(&svrf(&[
        "fit",
        "--views",
        s(&data),
        "--hold-out",
        "20",
        "--downscale",
        "4",
        "--background",
        "white",
        "--occupancy-grid",
        "--steps",
        "500",
        "--out",
        s(&out),
    ]));
    assert!(text.contains("scene bound: radius 1.81"), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    let radius = report["bound"]["radius"].as_f64().unwrap();
    assert!((1.7..1.95).contains(&radius), "derived bound {radius} (the sphere through the image corners: 1.81)");
    // What a model that learned nothing scores: a blank white image against the held-out truth.
    let truth = views[20].image.as_ref().unwrap().resize_area(100, 100).over([1.0; 3]);
    let mut blank = Image::new(100, 100);
    blank.data.iter_mut().for_each(|p| *p = [1.0; 4]);
    let floor = psnr(&blank, &truth);
    let got = report["check_view_psnr"].as_f64().unwrap();
    let iou = report["check_view_iou"].as_f64().unwrap();
    assert!(got >= 21.0 && got > floor + 8.0, "held-out PSNR {got:.2} dB (blank white: {floor:.2} dB)");
    assert!(iou >= 0.9, "held-out silhouette IoU {iou:.3}");

    // The bound is the user's to set, and is checked.
    let e = svrf(&["fit", "--views", s(&data), "--bound", "5", "--steps", "1", "--out", s(&tmp("inside"))]);
    fails(&e, "lies inside the scene bound");
    fails(&svrf(&["fit", "--views", s(&data), "--bound=-1", "--steps", "1", "--out", s(&tmp("neg"))]), "> 0");
    // A resumed fit keeps its bound.
    fails(
        &svrf(&["fit", "--views", s(&data), "--resume", s(&out), "--bound", "1.0", "--out", s(&out)]),
        "resume without --bound",
    );
}

#[test]
fn bound_belongs_to_posed_views() {
    let img = tmp("lone").join("lone.png");
    Image::new(8, 8).save_png(&img).unwrap();
    fails(&svrf(&["fit", "--image", s(&img), "--bound", "1", "--out", s(&tmp("lone"))]), "--bound is the scene bound");
}

//! `svrf render-mesh --sketch` and `svrf dataset --sketch`: line drawings
//! from the command line, and their bad options.

use crate::common;

use crate::common::{fails, ok, s, svrf};
use geometry::image::Image;

#[test]
fn render_mesh_draws_a_sketch_and_dataset_writes_one_beside_the_canonical_view() {
    let d = common::tmp("sketch", "render");
    let png = d.join("sketch.png");
    ok(&svrf(&[
        "render-mesh",
        "procedural:2",
        "--sketch",
        "--fills",
        "--wobble",
        "1",
        "--size",
        "64",
        "--angles",
        "0,90",
        "--out",
        s(&png),
    ]));
    let img = Image::load(&png).unwrap();
    assert_eq!((img.width, img.height), (128, 64));
    assert!(img.data.iter().all(|p| p[3] == 1.0), "an opaque page");
    let ink = img.data.iter().filter(|p| p[0] < 0.3 && p[1] < 0.3 && p[2] < 0.3).count();
    assert!(ink > 100 && ink < 128 * 64 / 3, "{ink} inked pixels");
    fails(&svrf(&["render-mesh", "procedural:2", "--sketch", "--stroke", "0", "--out", s(&png)]), "stroke_px must be");
    fails(&svrf(&["render-mesh", "procedural:2", "--stroke", "2", "--out", s(&png)]), "--sketch");

    let data = d.join("data");
    ok(&svrf(&["dataset", "--cars", "2", "--views", "1", "--held-out", "1", "--sketch", "--out", s(&data)]));
    let car = scene::procedural::car(0, 0).1.name;
    let sketch = scene::dataset::cars::canonical_sketch(&data, &car).unwrap();
    assert_eq!((sketch.width, sketch.height), (128, 128), "drawn at 4× the dataset's 32 px");
    assert!(data.join(&car).join("canonical/canonical.png").exists());
}

/// The shipped sketch prior.
fn sketch_prior() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/prior-sketch.safetensors")
}

/// A white page with `ink` where `inside(x, y)`.
fn page(inside: impl Fn(f32, f32) -> bool) -> Image {
    let mut img = Image::new(300, 200);
    for (k, p) in img.data.iter_mut().enumerate() {
        let (x, y) = ((k % 300) as f32, (k / 300) as f32);
        *p = if inside(x, y) { [0.05, 0.05, 0.05, 1.0] } else { [1.0; 4] };
    }
    img
}

/// `svrf fit --prior <sketch prior> --image drawing.png`:
/// a quick drawing gives a fit folder and a car narrower from the front; a
/// photo option is refused, and so are the three bad pages, each naming it.
#[test]
fn fit_reads_a_drawing_and_refuses_bad_pages() {
    let d = common::tmp("sketch", "fit");
    let drawing = d.join("drawing.png");
    scene::doodle::Doodle::random(3).draw(3).save_png(&drawing).unwrap();
    let prior = sketch_prior();
    let out = d.join("fit");
    let text = ok(&svrf(&["fit", "--prior", s(&prior), "--image", s(&drawing), "--out", s(&out)]));
    assert!(text.contains("feed-forward"), "{text}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("fit.json")).unwrap()).unwrap();
    let ratio = report["width_ratio"].as_f64().unwrap();
    assert!(ratio < 0.8, "front/side width {ratio}");
    for f in ["checkpoint.safetensors", "views.png", "turntable.gif", "drawing_input.png", "silhouette.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // The fit folder renders like any other.
    ok(&svrf(&["render", "--checkpoint", s(&out), "--angles", "0,90", "--out", s(&d.join("r.png"))]));
    fails(
        &svrf(&["fit", "--prior", s(&prior), "--image", s(&drawing), "--box", "0,0,9,9", "--out", s(&out)]),
        "sketch prior",
    );

    let bad = [
        ("empty.png", page(|_, _| false), "nothing is drawn"),
        ("open.png", page(|x, y| (y - 0.4 * x - 30.0).abs() < 2.0 && x > 20.0 && x < 280.0), "enclose no region"),
        (
            "hatched.png",
            // Cross-hatching inside a box: three quarters ink.
            page(|x, y| {
                let hatch = (x + y) % 4.0 < 2.0 || (x - y + 400.0) % 4.0 < 2.0;
                x > 40.0
                    && x < 260.0
                    && y > 40.0
                    && y < 160.0
                    && (hatch || !(43.0..=257.0).contains(&x) || !(43.0..=157.0).contains(&y))
            }),
            "leave nothing to fill",
        ),
    ];
    for (name, img, needle) in bad {
        let path = d.join(name);
        img.save_png(&path).unwrap();
        let r = svrf(&["fit", "--prior", s(&prior), "--image", s(&path), "--out", s(&d.join("bad"))]);
        fails(&r, needle);
        fails(&r, name);
    }
    fails(&svrf(&["fit", "--prior", s(&prior), "--image", s(&d.join("missing.png")), "--out", s(&out)]), "missing.png");
    std::fs::remove_dir_all(&d).ok();
}

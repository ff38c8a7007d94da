//! `svrf fit --image` on a photo with a busy background: the object is
//! found automatically, from `--box` or from `--mask`, the mask used is
//! written at the photo's size, and bad hints are refused by name.

use crate::common;

use crate::common::{fails, ok, s, svrf};
use geometry::image::Image;
use std::path::Path;

/// A 120×90 photo: a two-tone car-like box on diagonal stripes.
fn photo(path: &Path) {
    let (w, h) = (120u32, 90u32);
    let mut img = Image::new(w, h);
    for (k, p) in img.data.iter_mut().enumerate() {
        let (x, y) = (k as u32 % w, k as u32 / w);
        let body = (25..95).contains(&x) && (40..62).contains(&y);
        let cabin = (45..80).contains(&x) && (28..40).contains(&y);
        *p = if body {
            [0.75, 0.1, 0.1, 1.0]
        } else if cabin {
            [0.15, 0.2, 0.3, 1.0]
        } else if ((x + y) / 8).is_multiple_of(2) {
            [0.9, 0.85, 0.5, 1.0]
        } else {
            [0.3, 0.6, 0.35, 1.0]
        };
    }
    img.save_png(path).unwrap();
}

#[test]
fn a_photo_on_stripes_is_segmented_and_bad_hints_are_refused() {
    let d = common::tmp("photo", "flow");
    let image = d.join("photo.png");
    photo(&image);
    let prior = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/prior.safetensors"));
    let out = d.join("auto");
    let text = ok(&svrf(&["fit", "--prior", s(prior), "--image", s(&image), "--out", s(&out)]));
    assert!(text.contains("GrabCut from the border"), "{text}");
    let mask = Image::load(&out.join("input_mask.png")).unwrap();
    assert_eq!((mask.width, mask.height), (120, 90));
    // The car's 70×22 + 35×12 = 1960 pixels, found to within a tenth.
    let on = mask.data.iter().filter(|p| p[0] > 0.5).count() as f64;
    assert!((on - 1960.0).abs() < 196.0, "{on} mask pixels");
    let boxed = d.join("box");
    let text =
        ok(&svrf(&["fit", "--prior", s(prior), "--image", s(&image), "--box", "15,20,105,70", "--out", s(&boxed)]));
    assert!(text.contains("inside the box"), "{text}");
    // The user's own mask, and its errors.
    let m = d.join("mask.png");
    mask.save_png(&m).unwrap();
    let own = d.join("own");
    assert!(ok(&svrf(&["fit", "--prior", s(prior), "--image", s(&image), "--mask", s(&m), "--out", s(&own)]))
        .contains("mask.png"));
    let empty = d.join("empty.png");
    let mut black = Image::new(120, 90);
    black.data.iter_mut().for_each(|p| *p = [0.0, 0.0, 0.0, 1.0]);
    black.save_png(&empty).unwrap();
    let x = d.join("x");
    fails(
        &svrf(&["fit", "--prior", s(prior), "--image", s(&image), "--mask", s(&empty), "--out", s(&x)]),
        "the mask is empty",
    );
    let small = d.join("small.png");
    Image::new(10, 10).save_png(&small).unwrap();
    fails(&svrf(&["fit", "--prior", s(prior), "--image", s(&image), "--mask", s(&small), "--out", s(&x)]), "small.png");
    fails(
        &svrf(&["fit", "--prior", s(prior), "--image", s(&image), "--box", "10,10,200,50", "--out", s(&x)]),
        "is not inside the 120×90 image",
    );
    std::fs::remove_dir_all(&d).unwrap();
}

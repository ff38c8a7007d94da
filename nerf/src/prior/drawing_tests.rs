//! The drawing reader on pages drawn here: outlines, fills, uneven light,
//! and the three bad pages.

use super::*;

/// A `w`×`h` page of colour `paper` (times a left-to-right light falloff of `shade`).
fn page(w: u32, h: u32, paper: [f32; 3], shade: f32) -> Image {
    let mut img = Image::new(w, h);
    for (k, p) in img.data.iter_mut().enumerate() {
        let light = 1.0 - shade * (k as u32 % w) as f32 / w as f32;
        *p = [paper[0] * light, paper[1] * light, paper[2] * light, 1.0];
    }
    img
}

/// Paints `colour` (times the page's light) where `inside(x, y)`.
fn paint(img: &mut Image, colour: [f32; 3], inside: impl Fn(f32, f32) -> bool) {
    let w = img.width;
    for (k, p) in img.data.iter_mut().enumerate() {
        let (x, y) = ((k as u32 % w) as f32 + 0.5, (k as u32 / w) as f32 + 0.5);
        if inside(x, y) {
            let light = p[0].max(p[1]).max(p[2]);
            *p = [colour[0] * light, colour[1] * light, colour[2] * light, 1.0];
        }
    }
}

/// A box outline `[x0, y0, x1, y1]` with strokes `t` wide.
fn outline(b: [f32; 4], t: f32) -> impl Fn(f32, f32) -> bool {
    move |x, y| {
        let inside = |m: f32| x >= b[0] - m && x < b[2] + m && y >= b[1] - m && y < b[3] + m;
        inside(t / 2.0) && !inside(-t / 2.0)
    }
}

fn path() -> &'static Path {
    Path::new("drawing.png")
}

#[test]
fn a_box_outline_is_read_as_its_filled_box() {
    let mut img = page(400, 300, [1.0; 3], 0.0);
    paint(&mut img, [0.0; 3], outline([80.0, 100.0, 320.0, 200.0], 4.0));
    let d = Drawing::of(&img, path()).unwrap();
    assert_eq!((d.width, d.height), (256, 192), "long side at the work size");
    let [x0, y0, x1, y1] = d.bbox;
    let s = 256.0 / 400.0;
    for (got, want) in [(x0, 80.0), (y0, 100.0), (x1, 320.0), (y1, 200.0)] {
        assert!((got as f32 - want * s).abs() <= 3.0, "bbox {:?}", d.bbox);
    }
    let area = d.silhouette.iter().filter(|&&v| v).count() as f32;
    let want = (244.0 * s) * (104.0 * s); // the outline's outer half is the car's too
    assert!((area / want - 1.0).abs() < 0.06, "silhouette {area} px, box {want}");
    assert!(!d.coloured);
    assert!(d.fill.iter().all(Option::is_none), "a 4-px outline (2.6 px at work size) is strokes only");
}

/// A photographed page: paper-coloured, its light falling to 55 % across,
/// with a red body and black wheels: the same silhouette, and coloured.
#[test]
fn uneven_light_and_paper_colour_leave_the_silhouette_and_find_the_fills() {
    let body = [60.0, 80.0, 340.0, 180.0];
    let mut img = page(400, 260, [0.93, 0.88, 0.78], 0.45);
    paint(&mut img, [0.85, 0.1, 0.1], |x, y| x >= body[0] && x < body[2] && y >= body[1] && y < body[3]);
    paint(&mut img, [0.0; 3], outline(body, 5.0));
    for cx in [120.0, 280.0] {
        paint(&mut img, [0.05; 3], move |x, y| (x - cx).hypot(y - 180.0) < 28.0);
    }
    let d = Drawing::of(&img, path()).unwrap();
    assert!(d.coloured, "a red body is a colour fill");
    let s = 256.0 / 400.0;
    let area = d.silhouette.iter().filter(|&&v| v).count() as f32;
    let want = 280.0 * 100.0 * s * s;
    assert!(area > want && area < want * 1.3, "body plus the wheels' lower halves: {area} vs {want}");
    assert!(d.bbox[3] as f32 > (180.0 + 24.0) * s, "the wheels reach below the body");
    // No paper far from the car is taken for a mark, dark side included.
    let stray = (0..d.width * d.height).filter(|&k| d.silhouette[k] && (k / d.width) < 40).count();
    assert_eq!(stray, 0);
    let img = d.input(32, Placement::AsDrawn, Colours::Fills);
    let mid = img.at(16, 14);
    assert!(mid[0] > 0.6 && mid[1] < 0.3, "the body stays red for the prior: {mid:?}");
    let grey = d.input(32, Placement::AsDrawn, Colours::Neutral).at(16, 14);
    assert!((grey[0] - NEUTRAL).abs() < 0.05 && (grey[0] - grey[1]).abs() < 1e-6, "neutral: {grey:?}");
    assert_eq!(img.at(1, 1), [1.0, 1.0, 1.0, 1.0], "the page is white");
}

#[test]
fn a_fit_placement_puts_the_silhouette_in_the_frame() {
    let mut img = page(600, 600, [1.0; 3], 0.0);
    paint(&mut img, [0.0; 3], outline([20.0, 20.0, 140.0, 80.0], 3.0));
    let d = Drawing::of(&img, path()).unwrap();
    let frame = Frame { height: 0.25, bottom: 0.7, centre_x: 0.5 };
    let (sil, _) = d.targets(64, Placement::Fit(frame));
    let rows: Vec<u32> = (0..64).filter(|&y| (0..64).any(|x| sil.at(x, y)[3] > 0.5)).collect();
    let cols: Vec<u32> = (0..64).filter(|&x| (0..64).any(|y| sil.at(x, y)[3] > 0.5)).collect();
    let height = rows.len() as f32 / 64.0;
    assert!((height - 0.25).abs() < 0.04, "height {height}");
    assert!(((rows.last().unwrap() + 1) as f32 / 64.0 - 0.7).abs() < 0.04, "bottom {rows:?}");
    let centre = (cols[0] + cols.last().unwrap() + 1) as f32 / 2.0 / 64.0;
    assert!((centre - 0.5).abs() < 0.03, "centre {centre}");
    // Twice as wide as tall at a height of 0.25: 0.5 of the frame wide.
    assert!((cols.len() as f32 / 64.0 - 0.5).abs() < 0.05);
}

#[test]
fn an_empty_page_an_open_line_and_hatching_are_errors_naming_the_file() {
    let blank = page(300, 200, [0.9, 0.88, 0.8], 0.3);
    let e = Drawing::of(&blank, path()).unwrap_err().to_string();
    assert!(e.starts_with("drawing.png: nothing is drawn"), "{e}");
    let mut line = blank.clone();
    paint(&mut line, [0.0; 3], |x, y| (y - 0.3 * x - 40.0).abs() < 2.0 && x > 30.0 && x < 270.0);
    let e = Drawing::of(&line, path()).unwrap_err().to_string();
    assert!(e.contains("enclose no region"), "{e}");
    let mut hatch = blank.clone();
    paint(&mut hatch, [0.0; 3], outline([50.0, 50.0, 250.0, 150.0], 3.0));
    paint(&mut hatch, [0.0; 3], |x, y| x > 50.0 && x < 250.0 && y > 50.0 && y < 150.0 && (x + y) % 5.0 < 3.0);
    let e = Drawing::of(&hatch, path()).unwrap_err().to_string();
    assert!(e.contains("leave nothing to fill"), "{e}");
}

/// The renderer's own sketches read back as their render's silhouette.
#[test]
fn a_renderer_sketch_reads_as_its_render_silhouette() {
    use scene::config::SceneConfig;
    use scene::render::{render, PreparedMesh};
    use scene::{procedural, sketch::SketchStyle};
    let scene = PreparedMesh::new(procedural::car(0, 3).1).unwrap();
    let rig = geometry::rig::Rig { render_size: 160, crop: 10, out_size: 128 };
    let plain = render(&scene, &rig.render_camera(0.0), &SceneConfig::default()).image.crop(10).resize_area(128, 128);
    let look =
        SceneConfig { sketch: Some(SketchStyle { stroke_px: 1.5, ..Default::default() }), ..SceneConfig::default() };
    let drawn = render(&scene, &rig.render_camera(0.0), &look).image.crop(10).resize_area(128, 128);
    let d = Drawing::of(&drawn, path()).unwrap();
    let (sil, _) = d.targets(32, Placement::AsDrawn);
    let truth = plain.resize_area(32, 32);
    let iou = geometry::metrics::silhouette_iou(&sil, &truth);
    assert!(iou > 0.9, "IoU {iou:.3}");
}

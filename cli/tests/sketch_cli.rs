//! `svrf render-mesh --sketch` and `svrf dataset --sketch` (issue 15, items
//! 1–2): line drawings from the command line, and their bad options.

mod common;

use common::{fails, ok, s, svrf};
use nerf::image::Image;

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
    let car = nerf::scene::procedural::car(0, 0).1.name;
    let sketch = nerf::dataset::cars::canonical_sketch(&data, &car).unwrap();
    assert_eq!((sketch.width, sketch.height), (32, 32));
    assert!(data.join(&car).join("canonical/canonical.png").exists());
}

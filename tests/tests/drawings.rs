//! Drawings our renderer did not make (`scene::doodle`: polygons,
//! circles for wheels, random proportions, stroke widths, paper and light)
//! through the shipped sketch prior: every one must give a car narrower
//! from the front than from the side. A prior that ignored its input, or a
//! per-scene fit (as wide at 90° as at 0°: ratio ≈ 1), would miss.

use nerf::prior::drawing::Drawing;
use scene::doodle::Doodle;
use std::path::{Path, PathBuf};
use svrf::fit::drawing::{drawing_fit, width_ratio};

/// Our bar: the width ratio (narrowest ÷ widest over the ring) below this.
const NARROW: f64 = 0.8;
/// ...and above this: a flat card with the drawing painted on (a billboard, which learned no
/// depth) is a line from the front, ratio ≈ 0.05; our cars' truth is 0.44–0.50.
const BODY: f64 = 0.3;
const DRAWINGS: u64 = 12;

fn prior() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/prior-sketch.safetensors")
}

#[test]
fn every_quick_drawing_gives_a_car_narrower_from_the_front() {
    autodiff::set_threads_to_cores();
    let mut ratios = Vec::new();
    for seed in 0..DRAWINGS {
        let look = Doodle::random(seed);
        let page = look.draw(seed);
        let name = format!("doodle-{seed}.png");
        let drawing = Drawing::of(&page, Path::new(&name)).unwrap_or_else(|e| panic!("{look:?}: {e}"));
        let (fit, _, input) = drawing_fit(&prior(), &drawing, 0.0, None).unwrap();
        let r = width_ratio(&fit);
        let side = geometry::metrics::silhouette_iou(
            &nerf::render::Render::render(&fit, &fit.input.camera).image,
            &input.silhouette,
        );
        println!("{name}: {}×{} stroke {:.1} px, fill {:?}, shade {:.2}, aspect {:.2}: width ratio {r:.2}, side IoU {side:.3}", look.width, look.height, look.stroke_px, look.fill, look.shade, look.aspect);
        assert!(side > 0.7, "{name}: the side view should follow the drawing's silhouette (IoU {side:.3})");
        ratios.push(r);
    }
    let narrow = ratios.iter().filter(|&&r| r > BODY && r < NARROW).count();
    assert_eq!(narrow, ratios.len(), "width ratios {ratios:.2?}");
}

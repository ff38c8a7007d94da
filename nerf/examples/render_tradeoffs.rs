//! What each renderer effect costs in time and what it changes in the
//! image (see `scene::tradeoffs`); `svrf sweep` gathers the same table.
//!
//!     cargo run --release -p nerf --features examples --example render_tradeoffs [-- --styles]
//!
//! `--styles` measures the drawing styles against the plain render instead.

use scene::procedural::car;
use scene::render::PreparedMesh;
use scene::tradeoffs::{markdown, measure, settings, style_settings, styles_markdown};

fn main() {
    autodiff::set_threads(std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2));
    let scenes: Vec<PreparedMesh> = (0..7).map(|i| PreparedMesh::new(car(0, i).1).unwrap()).collect();
    let angles = [0.0, 60.0, 135.0, 250.0];
    if std::env::args().any(|a| a == "--styles") {
        print!("{}", styles_markdown(&measure(&scenes, &angles, &style_settings())));
    } else {
        print!("{}", markdown(&measure(&scenes, &angles, &settings())));
    }
}

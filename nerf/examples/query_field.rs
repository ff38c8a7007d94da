//! Prints a fitted field's density and colour at a few points: the numbers
//! `scripts/load_field.py` (numpy + safetensors) must reproduce.
//!   cargo run --release -p nerf --features examples --example query_field -- DIR

use nerf::prior::fitted::load_renderer;

/// The points `scripts/load_field.py` evaluates by default.
const POINTS: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [0.1, 0.05, -0.2], [0.3, -0.1, 0.1], [-0.2, 0.1, 0.05]];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).ok_or("usage: query_field CHECKPOINT_DIR")?;
    let field = load_renderer(std::path::Path::new(&dir))?;
    let points = ndarray::Array2::from_shape_fn((POINTS.len(), 3), |(r, c)| POINTS[r][c]);
    let mut dirs = ndarray::Array2::zeros((POINTS.len(), 3));
    dirs.column_mut(2).fill(-1.0);
    let (sigma, rgb) = field.query(&points, &dirs);
    for ((p, s), c) in POINTS.iter().zip(&sigma).zip(&rgb) {
        println!("x = {p:?}: sigma {s:.6}, rgb [{:.6}, {:.6}, {:.6}]", c[0], c[1], c[2]);
    }
    Ok(())
}

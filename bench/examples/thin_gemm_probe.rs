//! Times one thread's products with the fast kernels (`gemm_thin` where it is
//! eligible) against the reference ones (matrixmultiply) on the `fast`
//! field's shapes, interleaved (the best of 30 each):
//! `cargo run --release -p bench --features examples --example thin_gemm_probe`.
use autodiff::ops::matmul::matmul2;
use ndarray::{s, Array2, ArrayView2};
use std::time::Instant;

fn best_of(a: ArrayView2<f32>, b: ArrayView2<f32>) -> [f64; 2] {
    let mut best = [f64::MAX; 2];
    for _ in 0..30 {
        for (slot, reference) in [false, true].into_iter().enumerate() {
            autodiff::kernels::set_reference(reference);
            let t = Instant::now();
            std::hint::black_box(matmul2(a, b));
            best[slot] = best[slot].min(t.elapsed().as_secs_f64());
        }
    }
    best
}

fn main() {
    rayon::ThreadPoolBuilder::new().num_threads(1).build_global().unwrap();
    let rows = 65536;
    let x = Array2::from_shape_fn((rows, 64), |(i, j)| ((i * 7 + j * 3) % 11) as f32 * 0.1 - 0.5);
    let w = Array2::from_shape_fn((64, 64), |(i, j)| ((i + j * 5) % 13) as f32 * 0.05 - 0.3);
    let g = Array2::from_shape_fn((rows, 64), |(i, j)| ((i * 3 + j) % 17) as f32 * 0.01 - 0.08);
    // The field's two heads: density (64 → 1) and colour (64 → 3).
    let (w1, g1) = (w.slice(s![.., ..1]), g.slice(s![.., ..1]).to_owned());
    let (w3, g3) = (w.slice(s![.., ..3]), g.slice(s![.., ..3]).to_owned());
    for (label, a, b) in [
        ("x·W", x.view(), w.view()),
        ("∂z·Wᵀ", g.view(), w.t()),
        ("xᵀ·∂z (∂W)", x.t(), g.view()),
        ("x·w 64→1", x.view(), w1),
        ("∂z·wᵀ 1→64", g1.view(), w1.t()),
        ("xᵀ·∂z 64×1", x.t(), g1.view()),
        ("x·W 64→3", x.view(), w3),
        ("∂z·Wᵀ 3→64", g3.view(), w3.t()),
        ("xᵀ·∂z 64×3", x.t(), g3.view()),
    ] {
        let flop = 2.0 * a.nrows() as f64 * a.ncols() as f64 * b.ncols() as f64;
        let [thin, mm] = best_of(a, b);
        println!(
            "{label:13} thin {:6.2} ms ({:5.1} GFLOP/s)  matrixmultiply {:6.2} ms  thin/mm {:.2}",
            thin * 1e3,
            flop / thin * 1e-9,
            mm * 1e3,
            thin / mm
        );
    }
}

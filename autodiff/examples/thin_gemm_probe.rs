//! Times one thread's products with the fast kernels (`gemm_thin` where it is
//! eligible) against the reference ones (matrixmultiply) on the `fast`
//! field's shapes, interleaved (the best of 30 each):
//! `cargo run --release -p autodiff --example thin_gemm_probe`.
use autodiff::ops::matmul::matmul2;
use ndarray::{Array2, ArrayView2};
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
    let flop = 2.0 * rows as f64 * 64.0 * 64.0;
    for (label, a, b) in [("x·W", x.view(), w.view()), ("∂z·Wᵀ", g.view(), w.t()), ("xᵀ·∂z (∂W)", x.t(), g.view())]
    {
        let [thin, mm] = best_of(a, b);
        println!(
            "{label:12} thin {:6.2} ms ({:5.1} GFLOP/s)  matrixmultiply {:6.2} ms  thin/mm {:.2}",
            thin * 1e3,
            flop / thin * 1e-9,
            mm * 1e3,
            thin / mm
        );
    }
}

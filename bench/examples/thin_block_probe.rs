//! In-cache speed of the thin kernel on the fused trunk's shapes, one
//! thread: ∂W over one span of 1024 rows (in L2), and the 64-wide
//! products of a 64-row block (in L1), A stored by rows (`x·W`) or by
//! columns (∂W's layout), the best of 9 runs each:
//! `taskset -c 1 target/release/examples/thin_block_probe`.
use std::time::Instant;

fn time(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::MAX;
    for _ in 0..9 {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() / reps as f64);
    }
    best
}

/// `C = A·B` (β = 0) through the thin kernel; B and C have 64 contiguous columns.
#[allow(clippy::too_many_arguments)]
fn product(m: usize, k: usize, a: &[f32], rsa: isize, csa: isize, b: &[f32], c: &mut [f32]) {
    assert!(autodiff::gemm_thin::eligible(m, 64, k, 1.0, rsa, 1, 1), "the thin path takes ({m}, {k}) · ({k}, 64)");
    // SAFETY: the slices hold the shapes and strides given, and C aliases neither A nor B.
    unsafe {
        autodiff::gemm_thin::sgemm_thin(m, k, 64, a.as_ptr(), rsa, csa, b.as_ptr(), 64, 1, 0.0, c.as_mut_ptr(), 64)
    };
    std::hint::black_box(&c);
}

fn main() {
    // ∂W over one span of 1024 rows, in L2.
    let k = 1024;
    let xs: Vec<f32> = (0..k * 64).map(|i| (i % 11) as f32 * 0.1 - 0.5).collect();
    let gs: Vec<f32> = (0..k * 64).map(|i| (i % 7) as f32 * 0.1 - 0.3).collect();
    let mut dw = vec![0.0f32; 64 * 64];
    for _ in 0..3 {
        let t = time(2000, || product(64, k, &xs, 1, 64, &gs, &mut dw));
        let t51 = time(2000, || product(51, k, &xs, 1, 64, &gs, &mut dw));
        println!(
            "dW span 1024 (64x64) {:6.1} GF/s  (51x64) {:6.1}",
            2.0 * 64.0 * 64.0 * k as f64 / t / 1e9,
            2.0 * 51.0 * 64.0 * k as f64 / t51 / 1e9
        );
    }
    // The 64-wide products of a 64-row block, in L1.
    let rows = 64usize;
    let x: Vec<f32> = (0..rows * 64).map(|i| (i % 11) as f32 * 0.1 - 0.5).collect();
    let w: Vec<f32> = (0..64 * 64).map(|i| (i % 13) as f32 * 0.05 - 0.3).collect();
    let mut c = vec![0.0f32; rows * 64];
    let flop = 2.0 * rows as f64 * 64.0 * 64.0;
    let reps = 20000;
    for _ in 0..3 {
        let by_rows = time(reps, || product(rows, 64, &x, 64, 1, &w, &mut c));
        let by_cols = time(reps, || product(rows, 64, &x, 1, rows as isize, &w, &mut c));
        let (mut dw, grad) = (vec![0.0f32; 64 * 64], c.clone());
        let dwt = time(reps, || product(64, rows, &x, 1, 64, &grad, &mut dw));
        let by_cols_g = time(reps, || product(rows, 64, &x, 1, rows as isize, &grad, &mut c));
        println!(
            "A by rows {:6.1} GF/s   A by columns {:6.1} GF/s   dW {:6.1}  by columns, B = c {:6.1}",
            flop / by_rows / 1e9,
            flop / by_cols / 1e9,
            flop / dwt / 1e9,
            flop / by_cols_g / 1e9
        );
    }
}

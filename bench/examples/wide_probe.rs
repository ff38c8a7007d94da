//! Times one thread's dense-layer products of wider fields than `fast`'s
//! (`balanced`'s 128, the `paper` field's 256 and its 283 → 128 view
//! layer) with the thin kernel called directly, whether or not
//! `gemm_thin::eligible` would take them, against matrixmultiply,
//! interleaved, best of 10, on 32,768 rows. Each argument is a layer `KxN`
//! (inputs × outputs); the rows are its forward `x·W`, its `∂z·Wᵀ` and its
//! `∂W = xᵀ·∂z`:
//! `cargo run --release -p bench --features examples --example wide_probe [-- 283x128 ...]`.
use ndarray::{Array2, ArrayView2};
use std::time::Instant;

unsafe fn thin(a: ArrayView2<f32>, b: ArrayView2<f32>, c: &mut Array2<f32>) {
    let (m, k) = a.dim();
    let n = b.ncols();
    autodiff::gemm_thin::sgemm_thin(
        m,
        k,
        n,
        a.as_ptr(),
        a.strides()[0],
        a.strides()[1],
        b.as_ptr(),
        b.strides()[0],
        b.strides()[1],
        0.0,
        c.as_mut_ptr(),
        n as isize,
    );
}

unsafe fn mm(a: ArrayView2<f32>, b: ArrayView2<f32>, c: &mut Array2<f32>) {
    let (m, k) = a.dim();
    let n = b.ncols();
    matrixmultiply::sgemm(
        m,
        k,
        n,
        1.0,
        a.as_ptr(),
        a.strides()[0],
        a.strides()[1],
        b.as_ptr(),
        b.strides()[0],
        b.strides()[1],
        0.0,
        c.as_mut_ptr(),
        n as isize,
        1,
    );
}

fn main() {
    rayon::ThreadPoolBuilder::new().num_threads(1).build_global().unwrap();
    let rows = 32768;
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() {
        args = ["64x64", "128x128", "283x128", "256x64", "256x256"].map(String::from).to_vec();
    }
    let shapes: Vec<(usize, usize)> = args
        .iter()
        .map(|a| {
            let (k, n) = a.split_once('x').expect("KxN");
            (k.parse().expect("k"), n.parse().expect("n"))
        })
        .collect();
    for (kin, width) in shapes {
        let x = Array2::from_shape_fn((rows, kin), |(i, j)| ((i * 7 + j * 3) % 11) as f32 * 0.1 - 0.5);
        let w = Array2::from_shape_fn((kin, width), |(i, j)| ((i + j * 5) % 13) as f32 * 0.05 - 0.3);
        let g = Array2::from_shape_fn((rows, width), |(i, j)| ((i * 3 + j) % 17) as f32 * 0.01 - 0.08);
        for (label, a, b) in [("x·W", x.view(), w.view()), ("∂z·Wᵀ", g.view(), w.t()), ("xᵀ·∂z", x.t(), g.view())]
        {
            let mut c1 = Array2::<f32>::zeros((a.nrows(), b.ncols()));
            let mut c2 = c1.clone();
            let mut best = [f64::MAX; 2];
            for _ in 0..10 {
                let t = Instant::now();
                unsafe { thin(a, b, &mut c1) };
                best[0] = best[0].min(t.elapsed().as_secs_f64());
                let t = Instant::now();
                unsafe { mm(a, b, &mut c2) };
                best[1] = best[1].min(t.elapsed().as_secs_f64());
            }
            let err = (&c1 - &c2).iter().fold(0f32, |m, v| m.max(v.abs()));
            let flop = 2.0 * (a.nrows() * a.ncols() * b.ncols()) as f64;
            println!(
                "{kin}x{width} {label:7} thin {:6.2} ms ({:5.1} GF/s)  mm {:6.2} ms ({:5.1} GF/s)  thin/mm {:.2}  max|diff| {err:.1e}",
                best[0] * 1e3, flop / best[0] * 1e-9, best[1] * 1e3, flop / best[1] * 1e-9, best[0] / best[1]
            );
        }
    }
}

//! W3's convolution products (6 → 64, 64 → 128, 128 → 256, 4×4 stride 2 on
//! 16 samples) as `conv2d` runs them (`matmul2`, split over the threads):
//! the forward `Wm·cols`, `∂W = ∂Y·colsᵀ` and `∂cols = Wmᵀ·∂Y`, each with the
//! fast kernels and with matrixmultiply alone (`kernels::set_reference`),
//! interleaved call by call, 60 calls each; one JSON line a product (ms):
//! `cargo run --release -p bench --features examples --example conv_products_ab`.
use autodiff::ops::conv::{im2col, ConvGeom};
use autodiff::ops::matmul::matmul2;
use ndarray::{Array2, ArrayD, ArrayView2, IxDyn};
use std::time::Instant;

fn main() {
    autodiff::set_threads(std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2));
    let threads = rayon::current_num_threads();
    for (c, h, o) in [(6, 32, 64), (64, 16, 128), (128, 8, 256)] {
        let g = ConvGeom { n: 16, c, h, w: h, kh: 4, kw: 4, stride: 2, pad: 1 };
        let x = ArrayD::<f32>::from_elem(IxDyn(&[16, c, h, h]), 0.5);
        let cols = im2col(&x, g);
        let wm = Array2::<f32>::from_elem((o, g.rows()), 0.01);
        let gm = Array2::<f32>::from_elem((o, g.n * g.pixels()), 0.01);
        let products: [(&str, ArrayView2<f32>, ArrayView2<f32>); 3] =
            [("forward", wm.view(), cols.view()), ("dW", gm.view(), cols.t()), ("dcols", wm.t(), gm.view())];
        for (name, a, b) in products {
            let mut t = [vec![], vec![]];
            for _ in 0..60 {
                for (v, ts) in t.iter_mut().enumerate() {
                    autodiff::kernels::set_reference(v == 1);
                    let s = Instant::now();
                    std::hint::black_box(matmul2(a, b));
                    ts.push(s.elapsed().as_secs_f64() * 1e3);
                }
            }
            autodiff::kernels::set_reference(false);
            for ts in t.iter_mut() {
                ts.sort_by(|a, b| a.partial_cmp(b).unwrap());
            }
            println!(
                "{{\"product\":\"{name} conv {c}->{o}\",\"threads\":{threads},\"fast_min_ms\":{:.3},\"fast_median_ms\":{:.3},\"mm_min_ms\":{:.3},\"mm_median_ms\":{:.3}}}",
                t[0][0], t[0][30], t[1][0], t[1][30]
            );
        }
    }
}

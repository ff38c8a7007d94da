//! Times the packed path (`gemm_thin::sgemm_packed`) against matrixmultiply
//! on one thread, interleaved call by call, on W4's product, a square one,
//! W3's convolution products (each whole, as in `conv2d`) and a W1 ∂W,
//! with the thin path's time too where it would take the product; one JSON
//! line a product (ms, best and median of the calls):
//! `cargo run --release -p bench --features examples --example packed_probe [calls] [name filter]`.
use ndarray::{Array2, ShapeBuilder};
use std::time::Instant;

fn operand(r: usize, c: usize, transposed: bool) -> Array2<f32> {
    let shape = if transposed { (r, c).f() } else { (r, c).into_shape_with_order() };
    let mut x = 0.37f32;
    Array2::from_shape_simple_fn(shape, || {
        x = (x * 3.7 + 0.11).fract();
        x - 0.5
    })
}

fn main() {
    // (name, m, k, n, A transposed, B transposed)
    let shapes = [
        ("W4 sgemm 65536x256x256", 65536, 256, 256, false, false),
        ("square 1024x1024x1024", 1024, 1024, 1024, false, false),
        ("W3 conv0 forward 64x96x4096", 64, 96, 4096, false, false),
        ("W3 conv0 dcols 96x64x4096", 96, 64, 4096, true, false),
        ("W3 conv1 forward 128x1024x1024", 128, 1024, 1024, false, false),
        ("W3 conv1 dW 128x1024x1024", 128, 1024, 1024, false, true),
        ("W3 conv1 dcols 1024x128x1024", 1024, 128, 1024, true, false),
        ("W3 conv2 forward 256x2048x256", 256, 2048, 256, false, false),
        ("W3 conv2 dW 256x256x2048", 256, 256, 2048, false, true),
        ("W3 conv2 dcols 2048x256x256", 2048, 256, 256, true, false),
        ("W1 dW 256x8192x256", 256, 8192, 256, true, false),
    ];

    if !autodiff::gemm_thin::packed_eligible(1, 1, 1, 1.0, 0.0, 1) {
        eprintln!("packed_probe: no AVX-512 or AVX2 + FMA on this CPU, so the packed path is never taken");
        return;
    }
    let calls: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(40);
    // An optional second argument keeps the products whose names contain it.
    let only = std::env::args().nth(2).unwrap_or_default();
    for (name, m, k, n, ta, tb) in shapes.into_iter().filter(|s| s.0.contains(&only)) {
        let (a, b) = (operand(m, k, ta), operand(k, n, tb));
        let (sa, sb) = (a.strides().to_vec(), b.strides().to_vec());
        let thin = autodiff::gemm_thin::eligible(m, n, k, 1.0, sa[0], sb[1], 1);
        let mut c = [Array2::<f32>::zeros((m, n)), Array2::<f32>::zeros((m, n)), Array2::<f32>::zeros((m, n))];
        let mut t = [vec![], vec![], vec![]];
        for _ in 0..calls {
            for (v, ts) in t.iter_mut().enumerate() {
                let cp = c[v].as_mut_ptr();
                let s = Instant::now();
                unsafe {
                    if v == 2 {
                        if thin {
                            autodiff::gemm_thin::sgemm_thin(
                                m,
                                k,
                                n,
                                a.as_ptr(),
                                sa[0],
                                sa[1],
                                b.as_ptr(),
                                sb[0],
                                sb[1],
                                0.0,
                                cp,
                                n as isize,
                            );
                        }
                    } else if v == 0 {
                        autodiff::gemm_thin::sgemm_packed(
                            m,
                            k,
                            n,
                            a.as_ptr(),
                            sa[0],
                            sa[1],
                            b.as_ptr(),
                            sb[0],
                            sb[1],
                            0.0,
                            cp,
                            n as isize,
                        );
                    } else {
                        matrixmultiply::sgemm(
                            m,
                            k,
                            n,
                            1.0,
                            a.as_ptr(),
                            sa[0],
                            sa[1],
                            b.as_ptr(),
                            sb[0],
                            sb[1],
                            0.0,
                            cp,
                            n as isize,
                            1,
                        );
                    }
                }
                ts.push(s.elapsed().as_secs_f64() * 1e3);
            }
        }
        let same = c[0].iter().zip(&c[1]).all(|(x, y)| x.to_bits() == y.to_bits());
        for ts in t.iter_mut() {
            ts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        }
        let gflop = 2.0 * (m * k * n) as f64 / 1e9;
        println!(
            "{{\"product\":\"{name}\",\"packed_min_ms\":{:.3},\"packed_median_ms\":{:.3},\"mm_min_ms\":{:.3},\"mm_median_ms\":{:.3},\"packed_gflops\":{:.1},\"mm_gflops\":{:.1},\"thin_min_ms\":{},\"same_bits\":{same}}}",
            t[0][0], t[0][calls / 2], t[1][0], t[1][calls / 2], gflop / t[0][calls / 2] * 1e3, gflop / t[1][calls / 2] * 1e3,
            if thin { format!("{:.3}", t[2][0]) } else { "null".into() }
        );
    }
}

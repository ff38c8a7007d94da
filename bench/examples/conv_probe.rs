//! Times the parts of W3's three convolutions (6→64, 64→128, 128→256, 4×4
//! stride 2 on 16 samples), on one thread (or `SVRF_THREADS`), best of 15: im2col, the three
//! products as `conv2d` runs them (forward, ∂W, ∂cols), col2im, and the same
//! products turned around (`patches · Wᵀ`, which the thin kernels can take):
//! `cargo run --release -p bench --features examples --example conv_probe`.
use autodiff::ops::conv::{col2im, im2col, ConvGeom};
use autodiff::ops::matmul::matmul2;
use ndarray::{Array2, ArrayD, IxDyn};
use std::time::Instant;

fn best<T>(mut f: impl FnMut() -> T) -> f64 {
    let mut b = f64::MAX;
    for _ in 0..15 {
        let t = Instant::now();
        std::hint::black_box(f());
        b = b.min(t.elapsed().as_secs_f64() * 1e3);
    }
    b
}

/// col2im's gather against its scatter-add, alternated call by call, each
/// call just after the product that makes its input (as in a step): one
/// JSON line with each form's fastest and median of 40 calls, in ms.
fn col2im_ab(wm: &Array2<f32>, gm: &Array2<f32>, g: ConvGeom) {
    use autodiff::kernels::{set_fast, Fast};
    let mut times = [vec![], vec![]];
    for i in 0..80 {
        let gather = (i + i / 2) % 2 == 0;
        set_fast(Fast::Col2imGather, gather);
        let dcols = matmul2(wm.t(), gm.view());
        let t = Instant::now();
        std::hint::black_box(col2im(dcols.view(), g));
        times[usize::from(!gather)].push(t.elapsed().as_secs_f64() * 1e3);
    }
    set_fast(Fast::Col2imGather, true);
    let [gather, scatter] = times.map(|mut t| {
        t.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        (t[0], t[t.len() / 2])
    });
    println!(
        "{{\"col2im\":\"c{} h{}\",\"gather_min_ms\":{:.3},\"gather_median_ms\":{:.3},\"scatter_min_ms\":{:.3},\"scatter_median_ms\":{:.3}}}",
        g.c, g.h, gather.0, gather.1, scatter.0, scatter.1
    );
}

fn main() {
    autodiff::set_threads(std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(1));
    let mut tot = [0.0; 10];
    for (c, h, o) in [(6, 32, 64), (64, 16, 128), (128, 8, 256)] {
        let g = ConvGeom { n: 16, c, h, w: h, kh: 4, kw: 4, stride: 2, pad: 1 };
        let x = ArrayD::<f32>::from_elem(IxDyn(&[16, c, h, h]), 0.5);
        let wm = Array2::<f32>::from_elem((o, g.rows()), 0.01);
        let cols = im2col(&x, g);
        let gm = Array2::<f32>::from_elem((o, g.n * g.pixels()), 0.01);
        let dcols = matmul2(wm.t(), gm.view());
        let pt = cols.t().as_standard_layout().into_owned();
        let wt = wm.t().as_standard_layout().into_owned();
        let gyt = gm.t().as_standard_layout().into_owned();
        let t = [
            best(|| im2col(&x, g)),
            best(|| matmul2(wm.view(), cols.view())),
            best(|| matmul2(gm.view(), cols.t())),
            best(|| matmul2(wm.t(), gm.view())),
            best(|| col2im(dcols.view(), g)),
            best(|| matmul2(cols.t(), wm.t().as_standard_layout().view())),
            best(|| cols.t().as_standard_layout().into_owned()),
            best(|| matmul2(pt.view(), wt.view())),
            best(|| matmul2(pt.t(), gyt.view())),
            best(|| matmul2(gyt.view(), wm.view())),
        ];
        let macs = (o * g.rows() * g.n * g.pixels()) as f64;
        col2im_ab(&wm, &gm, g);
        println!(
            "c{c} h{h} o{o}: im2col {:.2}  fwd {:.2} ({:.1} GF/s)  dW {:.2}  dcols {:.2}  col2im {:.2} | fwd^T {:.2}  transpose {:.2} | P·Wt {:.2} Pt·gYt {:.2} gYt·W {:.2}",
            t[0], t[1], 2.0 * macs / t[1] / 1e6, t[2], t[3], t[4], t[5], t[6], t[7], t[8], t[9]
        );
        for i in 0..10 {
            tot[i] += t[i];
        }
    }
    println!("total: {:?}", tot.map(|v| (v * 100.0).round() / 100.0));
}

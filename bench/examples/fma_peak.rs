//! This CPU's peak f32 multiply-add rate on one thread: chains of fused
//! multiply-adds with no loads, 24 independent accumulators (enough to
//! cover the latency of two FMA units), AVX-512 and AVX2, 5 runs each;
//! one JSON line (GFLOP/s). The ceiling the products are measured against:
//! `taskset -c 1 cargo run --release -p bench --features examples --example fma_peak`.
#[cfg(target_arch = "x86_64")]
mod chains {
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx512f")]
    pub unsafe fn avx512(steps: usize) -> f32 {
        let mut acc = [_mm512_setzero_ps(); 24];
        let (x, y) = (_mm512_set1_ps(1.000_000_1), _mm512_set1_ps(0.999_999_9));
        for _ in 0..steps {
            acc.iter_mut().for_each(|a| *a = _mm512_fmadd_ps(x, y, *a));
        }
        _mm512_reduce_add_ps(acc.iter().fold(_mm512_setzero_ps(), |s, &a| _mm512_add_ps(s, a)))
    }

    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn avx2(steps: usize) -> f32 {
        let mut acc = [_mm256_setzero_ps(); 12];
        let (x, y) = (_mm256_set1_ps(1.000_000_1), _mm256_set1_ps(0.999_999_9));
        for _ in 0..steps {
            acc.iter_mut().for_each(|a| *a = _mm256_fmadd_ps(x, y, *a));
        }
        let mut lanes = [0.0f32; 8];
        _mm256_storeu_ps(lanes.as_mut_ptr(), acc.iter().fold(_mm256_setzero_ps(), |s, &a| _mm256_add_ps(s, a)));
        lanes.iter().sum()
    }
}

#[cfg(target_arch = "x86_64")]
fn main() {
    use std::time::Instant;
    let steps = 20_000_000;
    let rate = |f: &dyn Fn() -> f32, flops: f64| {
        let t = Instant::now();
        std::hint::black_box(f());
        flops / t.elapsed().as_secs_f64() / 1e9
    };
    let (mut wide, mut narrow) = (vec![], vec![]);
    for _ in 0..5 {
        if std::arch::is_x86_feature_detected!("avx512f") {
            wide.push(rate(&|| unsafe { chains::avx512(steps) }, steps as f64 * 24.0 * 32.0));
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            narrow.push(rate(&|| unsafe { chains::avx2(steps) }, steps as f64 * 12.0 * 16.0));
        }
    }
    let list = |v: &[f64]| v.iter().map(|x| format!("{x:.1}")).collect::<Vec<_>>().join(",");
    println!("{{\"avx512_gflops\":[{}],\"avx2_gflops\":[{}]}}", list(&wide), list(&narrow));
}

#[cfg(not(target_arch = "x86_64"))]
fn main() {
    eprintln!("fma_peak: x86-64 only");
}

//! The four reference workloads of ../shared/peers/README.md, side by side
//! with the peers' numbers (docs/perf/README.md).
//!
//!     SVRF_THREADS=1 taskset -c 0   cargo bench -p bench --bench workloads
//!     SVRF_THREADS=2 taskset -c 0,1 cargo bench -p bench --bench workloads
//!
//! W1/W2 run nerf's shipping field and compositing (`bench::fields`), W3
//! gan's shipping discriminator (`bench::disc`), W4 autodiff's gemm. They
//! start from the shipping code's own seeded weights of the peers' shapes
//! (the timing does not depend on the values); `tests/tests/peer_fields_fixtures.rs`
//! and `tests/tests/peer_disc_fixtures.rs` check the same code against the peers'
//! exact weights and losses.

use bench::disc::DiscWorkload;
use bench::fields::{NerfShape, NerfWorkload};
use bench::peers::SgemmWorkload;
use criterion::{criterion_group, criterion_main, Criterion, SamplingMode, Throughput};
use std::time::Duration;

fn threads() -> usize {
    std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2)
}

fn benches(c: &mut Criterion) {
    let n = threads();
    autodiff::set_threads(n);
    let mut g = c.benchmark_group(format!("workloads/{n}t"));
    g.sampling_mode(SamplingMode::Flat).sample_size(10).warm_up_time(Duration::from_secs(1));

    let mut sgemm = SgemmWorkload::new(65536, 256, 256, 2);
    g.throughput(Throughput::Elements(sgemm.flops() as u64));
    g.measurement_time(Duration::from_secs(5));
    g.bench_function("W4 sgemm 65536x256x256", |b| b.iter(|| sgemm.step()));

    let mut disc = DiscWorkload::<f32>::from_seed(0);
    g.throughput(Throughput::Elements(DiscWorkload::<f32>::step_flops() as u64));
    g.bench_function("W3 disc 16x6x32x32", |b| b.iter(|| disc.step().expect("step")));
    g.bench_function("W3 disc 16x6x32x32, reference kernels", |b| {
        autodiff::kernels::set_reference(true);
        b.iter(|| disc.step().expect("step"));
        autodiff::kernels::set_reference(false);
    });

    let mut tiny = NerfWorkload::from_seed(NerfShape::tiny(), 0);
    g.throughput(Throughput::Elements(NerfShape::tiny().step_flops() as u64));
    g.bench_function("W2 nerf-tiny", |b| b.iter(|| tiny.step()));
    // The before: the reference kernels (`autodiff::kernels`).
    g.bench_function("W2 nerf-tiny, reference kernels", |b| {
        autodiff::kernels::set_reference(true);
        b.iter(|| tiny.step());
        autodiff::kernels::set_reference(false);
    });

    let mut coarse = NerfWorkload::from_seed(NerfShape::coarse(), 0);
    g.throughput(Throughput::Elements(NerfShape::coarse().step_flops() as u64));
    g.measurement_time(Duration::from_secs(20));
    g.bench_function("W1 nerf-coarse", |b| b.iter(|| coarse.step()));
    g.finish();
}

criterion_group!(workloads, benches);
criterion_main!(workloads);

//! The four reference workloads of ../shared/peers/README.md, side by side
//! with the peers' numbers (see the README's "Benchmarks" table).
//!
//!     SVRF_THREADS=1 taskset -c 0   cargo bench -p autodiff --bench workloads
//!     SVRF_THREADS=2 taskset -c 0,1 cargo bench -p autodiff --bench workloads
//!
//! The workloads start from our own seeded weights of the peers' shapes (the
//! timing does not depend on the values); `tests/peer_fixtures.rs` checks
//! the same code against the peers' exact weights and losses.

use autodiff::workloads::{DiscWorkload, NerfConfig, NerfWorkload, SgemmWorkload};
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

    let mut tiny = NerfWorkload::from_seed(NerfConfig::TINY, 0);
    g.throughput(Throughput::Elements(NerfConfig::TINY.step_flops() as u64));
    g.bench_function("W2 nerf-tiny", |b| b.iter(|| tiny.step()));

    let mut coarse = NerfWorkload::from_seed(NerfConfig::COARSE, 0);
    g.throughput(Throughput::Elements(NerfConfig::COARSE.step_flops() as u64));
    g.measurement_time(Duration::from_secs(20));
    g.bench_function("W1 nerf-coarse", |b| b.iter(|| coarse.step()));
    g.finish();
}

criterion_group!(workloads, benches);
criterion_main!(workloads);

//! Time per training step of the default pixel-aligned prior (4 cars × 256
//! rays × 32 samples, `PriorTrainConfig::default()`), on 8 generated cars:
//! the step `svrf prior train` repeats, and the cost of the prior tests.
//!
//!     SVRF_THREADS=2 taskset -c 0,1 cargo bench -p bench --bench prior_step

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};
use nerf::prior::data::{PriorData, Subset};
use nerf::prior::train::PriorTrainer;
use nerf::prior::{Conditioning, PriorConfig, PriorTrainConfig};
use scene::dataset::cars::{generate, DatasetConfig};
use std::time::Duration;

fn benches(c: &mut Criterion) {
    autodiff::set_threads(std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2));
    let dir = std::env::temp_dir().join(format!("svrf-bench-prior-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    generate(&dir, &DatasetConfig { cars: 9, held_out: 1, views: 6, seed: 0, ..DatasetConfig::default() }, |_, _| {})
        .unwrap();
    let data = PriorData::train_cars(&dir, Subset::default()).unwrap();
    let mut g = c.benchmark_group("prior step");
    g.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(10));
    for (name, reference) in [("pixel-aligned, 4 cars x 256 rays", false), ("the same, reference kernels", true)] {
        autodiff::kernels::set_reference(reference);
        let mut t =
            PriorTrainer::new(PriorConfig::fast(Conditioning::Pixel), PriorTrainConfig::default(), &data).unwrap();
        g.bench_function(name, |b| b.iter(|| t.step(&data).unwrap()));
    }
    autodiff::kernels::set_reference(false);
    g.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

criterion_group!(prior, benches);
criterion_main!(prior);

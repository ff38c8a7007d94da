//! W1 and W2 on nerf's shipping field and compositing, started from the
//! peers' exact weights and inputs, must reproduce the first three losses
//! JAX and PyTorch recorded (to about 1e-5 relative in f32). The fixtures
//! are read in place from ../shared/peers/fixtures.

use bench::fields::{NerfShape, NerfWorkload};
use bench::peers::reference_losses;

fn assert_losses(workload: &str, ours: &[f32]) {
    let theirs = reference_losses(workload).expect("reference losses");
    assert_eq!(theirs.len(), 3, "{workload}: losses.txt holds three losses");
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        let rel = ((*a as f64) - b).abs() / b.abs();
        println!("{workload} step {k}: ours {a:.9} peers {b:.9} rel {rel:.2e}");
        assert!(rel < 2e-5, "{workload} step {k}: ours {a} vs peers {b} (rel {rel:.2e})");
    }
}

#[test]
fn nerf_tiny_reproduces_peer_losses() {
    autodiff::set_threads_to_cores();
    let mut w = NerfWorkload::from_fixtures(NerfShape::tiny(), "nerf-tiny").expect("fixtures");
    let losses: Vec<f32> = (0..3).map(|_| w.step()).collect();
    assert_losses("nerf-tiny", &losses);
}

#[test]
fn nerf_coarse_reproduces_peer_losses() {
    autodiff::set_threads_to_cores();
    let mut w = NerfWorkload::from_fixtures(NerfShape::coarse(), "nerf-coarse").expect("fixtures");
    let losses: Vec<f32> = (0..3).map(|_| w.step()).collect();
    assert_losses("nerf-coarse", &losses);
}

#[test]
fn parameter_counts_and_flops_match_the_peers() {
    let count = |s: NerfShape| s.layers().iter().map(|(_, _, i, o)| i * o + o).sum::<usize>();
    assert_eq!(count(NerfShape::coarse()), 595_844);
    assert_eq!(count(NerfShape::tiny()), 23_844);
    approx::assert_relative_eq!(NerfShape::coarse().step_flops(), 233.34e9, max_relative = 1e-4);
    approx::assert_relative_eq!(NerfShape::tiny().step_flops(), 4.618e9, max_relative = 1e-3);
    let w = NerfWorkload::from_seed(NerfShape::tiny(), 0);
    assert_eq!(w.params.num_trainable(), 23_844, "the field registers exactly the peers' layers");
}

#[test]
fn seeded_tiny_workload_trains() {
    let mut w = NerfWorkload::from_seed(NerfShape { rays: 64, ..NerfShape::tiny() }, 3);
    let first = w.step();
    let mut last = first;
    for _ in 0..30 {
        last = w.step();
    }
    assert!(last.is_finite() && last < 0.7 * first, "{first} → {last}");
}

//! W1 and W2 on nerf's shipping field and compositing, started from the
//! peers' exact weights and inputs, must reproduce the first three losses
//! JAX and PyTorch recorded (to about 1e-5 relative in f32). The fixtures
//! are read in place from ../shared/peers/fixtures.

use autodiff::workloads::reference_losses;
use nerf::workload::{NerfShape, NerfWorkload};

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

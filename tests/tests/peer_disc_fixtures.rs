//! W3 on gan's shipping discriminator, started from the peers' exact
//! weights and inputs (../shared/peers/fixtures/disc), against the losses
//! JAX and PyTorch recorded.

use bench::disc::DiscWorkload;
use bench::peers::reference_losses;

/// The discriminator's step 1 is intrinsically sensitive to f32 rounding:
/// ~70 conv weights have |∂L/∂w| < 1e-6, where Adam's update
/// lr·g/(|g| + 1e-8) depends on digits of g that f32 summation over 1024
/// terms does not hold, and the logit sums 4096 such moves. So the f32
/// losses of steps 1–2 are checked against the exact (f64) trajectory from
/// the same fixtures: ours must sit no further from it than the peers'
/// f32 losses do (×2, plus 5e-6 relative), and the first loss, before any
/// update, must agree with the peers to 1e-6.
#[test]
fn disc_reproduces_peer_losses() {
    let mut w = DiscWorkload::<f32>::from_fixtures().expect("fixtures");
    let ours: Vec<f64> = (0..3).map(|_| w.step().expect("step") as f64).collect();
    let mut w64 = DiscWorkload::<f64>::from_fixtures().expect("fixtures");
    let exact: Vec<f64> = (0..3).map(|_| w64.step().expect("step")).collect();
    let peers = reference_losses("disc").expect("reference losses");
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    for k in 0..3 {
        println!(
            "disc step {k}: ours {:.9} peers {:.9} exact(f64) {:.9}; ours-vs-peers {:.2e}, ours-vs-exact {:.2e}, peers-vs-exact {:.2e}",
            ours[k], peers[k], exact[k], rel(ours[k], peers[k]), rel(ours[k], exact[k]), rel(peers[k], exact[k])
        );
    }
    assert!(rel(ours[0], peers[0]) < 1e-6, "first loss differs: {} vs {}", ours[0], peers[0]);
    assert!(rel(exact[0], peers[0]) < 1e-6);
    for k in 1..3 {
        let bound = 2.0 * rel(peers[k], exact[k]) + 5e-6;
        assert!(rel(ours[k], exact[k]) < bound, "step {k}: ours {} exact {} peers {}", ours[k], exact[k], peers[k]);
        assert!(rel(ours[k], peers[k]) < 1e-4, "step {k}: ours {} vs peers {}", ours[k], peers[k]);
    }
}

#[test]
fn seeded_step_gives_finite_input_gradient() {
    let mut w = DiscWorkload::<f32>::from_seed(1);
    let l0 = w.step().unwrap();
    let g = w.input_grad.clone().unwrap();
    assert_eq!(g.shape(), &[16, 6, 32, 32]);
    assert!(g.iter().all(|v| v.is_finite()) && g.iter().any(|v| *v != 0.0));
    let l1 = w.step().unwrap();
    assert!(l1 < l0, "{l0} → {l1}");
    assert_eq!(w.params.num_trainable(), 666_817);
    approx::assert_relative_eq!(DiscWorkload::<f32>::step_flops(), 1.762e9, max_relative = 1e-3);
}

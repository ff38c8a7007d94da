use super::*;
use crate::config::AdvConfig;
use crate::loss::mean_sigmoid;
use crate::pairing::to_nchw;
use geometry::rig::Rig;
use nerf::config::Preset;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::PreparedMesh;

fn render(i: usize, a: f32) -> Image {
    let rig = Rig::default();
    let s = PreparedMesh::new(car(5, i).1).unwrap();
    render_view(&rig, &s, a, &dataset_scene(), String::new()).0.image.unwrap()
}

fn reals() -> Vec<RealView> {
    (1..4)
        .flat_map(|i| {
            [30.0, 120.0].map(|a| RealView { image: render(i, a), canonical: render(i, 0.0), car: i, theta_deg: a })
        })
        .collect()
}

/// A small fast-preset generator so the tests stay quick.
fn small_fit() -> FitConfig {
    let mut fit = FitConfig::preset(Preset::Fast);
    fit.train.steps = 20;
    fit.model.coarse_samples = 24;
    fit
}

fn params_of(tr: &AdversarialTrainer) -> Vec<(String, Vec<f32>)> {
    [&tr.model.params, &tr.d_params]
        .into_iter()
        .flat_map(|s| s.ids().map(|id| (s.name(id).to_string(), s.value(id).iter().copied().collect())))
        .collect()
}

/// A few iterations run, every loss is finite, and the discriminator
/// learns to tell reals from the generator's views.
#[test]
fn adversarial_iterations_train_both_networks() {
    autodiff::set_threads_to_cores();
    let (reals, canonical) = (reals(), render(0, 0.0));
    let adv = AdvConfig { batch: 2, ..AdvConfig::default() };
    let mut tr = AdversarialTrainer::new(small_fit(), adv).unwrap();
    let mut d_losses = Vec::new();
    for k in 0..14 {
        let s = tr.step(&canonical, &reals).unwrap();
        assert!(s.pixel.is_finite() && s.generator.is_finite());
        // Every iteration times its G step; only those with a D step spend time there.
        assert!(s.times.g_forward > 0.0 && s.times.g_backward > 0.0, "{:?}", s.times);
        if k > 0 {
            assert!(s.times.d_steps > 0.0, "{:?}", s.times);
            assert!(s.discriminator.is_finite() && (0.0..=1.0).contains(&s.d_real));
            d_losses.push(s.discriminator);
        } else {
            assert!(s.discriminator.is_nan(), "the first iteration has no views for D yet");
            assert!(s.times.d_steps < s.times.g_forward, "no D step, {:?}", s.times);
        }
    }
    let first: f32 = d_losses[..3].iter().sum::<f32>() / 3.0;
    let last: f32 = d_losses[d_losses.len() - 3..].iter().sum::<f32>() / 3.0;
    assert!(last < first, "discriminator loss {first} → {last}");
    assert!(tr.fakes.as_ref().unwrap().views.shape() == [2, 3, 32, 32]);
}

#[test]
fn needs_real_views_and_valid_settings() {
    autodiff::set_threads_to_cores();
    let mut tr = AdversarialTrainer::new(small_fit(), AdvConfig::default()).unwrap();
    let e = tr.step(&Image::new(32, 32), &[]).unwrap_err().to_string();
    assert!(e.contains("real views"), "{e}");
    for bad in [
        AdvConfig { batch: 0, ..AdvConfig::default() },
        AdvConfig { adv_weight: f64::NAN, ..AdvConfig::default() },
        AdvConfig { d_steps: 0, ..AdvConfig::default() },
        AdvConfig { r1_gamma: -1.0, ..AdvConfig::default() },
        AdvConfig { pose_margin_deg: 90.0, ..AdvConfig::default() },
    ] {
        let e = AdversarialTrainer::new(small_fit(), bad).err().expect("rejected").to_string();
        assert!(e.starts_with("invalid adversarial settings"), "{e}");
    }
}

/// Stopping after k steps, saving, loading and going on gives the very
/// weights (bit for bit) of the uninterrupted run: G, D, both Adams, the
/// pending fakes and the random stream all round-trip.
#[test]
fn checkpoint_resume_is_bit_identical() {
    autodiff::set_threads_to_cores();
    let (reals, canonical) = (reals(), render(0, 0.0));
    let adv = AdvConfig { batch: 2, r1_gamma: 1.0, d_steps: 2, ..AdvConfig::default() };
    let mut straight = AdversarialTrainer::new(small_fit(), adv.clone()).unwrap();
    for _ in 0..5 {
        straight.step(&canonical, &reals).unwrap();
    }
    let dir = std::env::temp_dir().join(format!("svrf-adv-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut first = AdversarialTrainer::new(small_fit(), adv).unwrap();
    for _ in 0..3 {
        first.step(&canonical, &reals).unwrap();
    }
    first.save(&dir).unwrap();
    drop(first);
    let mut resumed = AdversarialTrainer::load(&dir).unwrap();
    assert_eq!(resumed.step, 3);
    for _ in 0..2 {
        resumed.step(&canonical, &reals).unwrap();
    }
    assert_eq!(params_of(&resumed), params_of(&straight));
    // It is also a generator checkpoint that `svrf render` can read.
    let model = nerf::checkpoint::load_model(&dir, Some(Preset::Fast)).unwrap();
    assert!(model.params.ids().all(|id| !model.params.name(id).starts_with("disc.")));
    // A pixel-fit checkpoint is not taken for an adversarial one.
    nerf::train::Trainer::new(small_fit()).save(&dir).unwrap();
    let e = AdversarialTrainer::load(&dir).err().expect("rejected").to_string();
    assert!(e.contains("not an adversarial checkpoint"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A diverged generator (a NaN weight) stops the run with the step named,
/// before any update is applied to the generator.
#[test]
fn non_finite_values_stop_the_run_naming_the_step() {
    autodiff::set_threads_to_cores();
    let (reals, canonical) = (reals(), render(0, 0.0));
    let mut tr = AdversarialTrainer::new(small_fit(), AdvConfig { batch: 1, ..AdvConfig::default() }).unwrap();
    tr.step(&canonical, &reals).unwrap();
    tr.step(&canonical, &reals).unwrap();
    let id = tr.model.params.ids().find(|&id| tr.model.params.name(id).starts_with("coarse.")).unwrap();
    tr.model.params.value_mut(id)[[0, 0]] = f32::NAN;
    let e = tr.step(&canonical, &reals).unwrap_err();
    assert!(matches!(e, TrainError::NonFinite { step: 2, who: "generator" }), "{e}");
    assert!(e.to_string().contains("at step 2"), "{e}");
    assert_eq!(tr.step, 2, "the failed step is not counted");
}

/// Poses stay on the ring, away from the supervised ones by the margin,
/// and cover both arcs.
#[test]
fn adversarial_poses_avoid_the_supervised_views() {
    autodiff::set_threads_to_cores();
    for (symmetry, margin) in [(true, 0.0), (true, 20.0), (false, 30.0)] {
        let adv = AdvConfig { symmetry, pose_margin_deg: margin, ..AdvConfig::default() };
        let mut tr = AdversarialTrainer::new(small_fit(), adv).unwrap();
        let poses: Vec<f32> = (0..4000).map(|_| tr.adversarial_pose()).collect();
        for &p in &poses {
            assert!((margin..=360.0 - margin).contains(&p), "{p}");
            if symmetry {
                assert!((p - 180.0).abs() >= margin, "{p} too near 180° (margin {margin})");
            }
        }
        let upper = poses.iter().filter(|&&p| p > 180.0).count() as f32 / poses.len() as f32;
        assert!((upper - 0.5).abs() < 0.05, "half the poses on each side, got {upper}");
    }
}

#[test]
fn warmup_ramps_lambda_linearly() {
    autodiff::set_threads_to_cores();
    let c = AdvConfig { adv_weight: 0.1, adv_warmup: 10, ..AdvConfig::default() };
    approx::assert_relative_eq!(c.weight_at(0), 0.01, max_relative = 1e-12);
    approx::assert_relative_eq!(c.weight_at(4), 0.05, max_relative = 1e-12);
    approx::assert_relative_eq!(c.weight_at(50), 0.1, max_relative = 1e-12);
    let none = AdvConfig { adv_warmup: 0, ..AdvConfig::default() };
    assert_eq!(none.weight_at(0), none.adv_weight);
}

/// Backpropagating the views one image at a time (the memory-bounded path
/// the `paper` generator needs at batch 16) trains like the one-tape path:
/// same losses step after step, to rounding.
#[test]
fn per_image_backprop_matches_the_batched_tape() {
    autodiff::set_threads_to_cores();
    let (reals, canonical) = (reals(), render(0, 0.0));
    let run = |per_image: bool| {
        let adv = AdvConfig { batch: 3, per_image_backprop: Some(per_image), ..AdvConfig::default() };
        let mut tr = AdversarialTrainer::new(small_fit(), adv).unwrap();
        (0..4).map(|_| tr.step(&canonical, &reals).unwrap()).collect::<Vec<_>>()
    };
    let (a, b) = (run(false), run(true));
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        for (name, p, q) in [("pixel", x.pixel, y.pixel), ("generator", x.generator, y.generator)] {
            assert!((p - q).abs() <= 1e-3 * p.abs().max(1e-3), "step {k} {name}: {p} vs {q}");
        }
        if k > 0 {
            assert!((x.discriminator - y.discriminator).abs() <= 1e-3 * x.discriminator.abs(), "step {k} D");
        }
    }
    assert!(AdversarialTrainer::new(small_fit(), AdvConfig::default()).unwrap().batch_activation_bytes() <= 8e9);
    let paper = AdversarialTrainer::new(FitConfig::preset(Preset::Paper), AdvConfig::default()).unwrap();
    assert!(paper.batch_activation_bytes() > 8e9, "the paper generator at batch 16 goes image by image");
}

/// G learns from D. From one saved state (6 iterations, so D has learnt
/// something), two copies take one G step each, with λ = 0.5 and λ = 0:
/// their generator weights differ, and under the shared, unchanged D the
/// λ > 0 generator's views (same poses, same samples) are judged more real.
/// Fails if the adversarial gradient never reaches G or points the wrong way.
#[test]
fn the_adversarial_gradient_changes_the_generator() {
    autodiff::set_threads_to_cores();
    let (reals, canonical) = (reals(), render(0, 0.0));
    let adv = AdvConfig { batch: 4, adv_warmup: 0, ..AdvConfig::default() };
    let mut tr = AdversarialTrainer::new(small_fit(), adv).unwrap();
    for _ in 0..6 {
        tr.step(&canonical, &reals).unwrap();
    }
    let dir = std::env::temp_dir().join(format!("svrf-g-learns-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    tr.save(&dir).unwrap();
    let thetas = [40.0, 100.0, 220.0, 300.0];
    let after_one_g_step = |lambda: f64| {
        let mut tr = AdversarialTrainer::load(&dir).unwrap();
        tr.cfg.adv_weight = lambda;
        tr.prepare_supervised(&canonical).unwrap();
        tr.g_step(&mut crate::train::PhaseTimes::default()).unwrap();
        let mut t = Tape::new();
        let views: Vec<Var> =
            thetas.iter().map(|&a| tr.render_view(&mut t, a, &mut ChaCha8Rng::seed_from_u64(9))).collect();
        let v = t.concat(&views, 0);
        let c = t.constant(stack(&vec![to_nchw(&canonical); thetas.len()]));
        let z = tr.disc.forward_posed(&mut t, &mut tr.d_params, v, c, Some(&thetas), true).unwrap();
        let d_fake = mean_sigmoid(t.value(z));
        (params_of(&tr).into_iter().filter(|(n, _)| !n.starts_with("disc")).collect::<Vec<_>>(), d_fake)
    };
    let ((g_with, fooled), (g_without, plain)) = (after_one_g_step(0.5), after_one_g_step(0.0));
    std::fs::remove_dir_all(&dir).ok();
    assert_ne!(g_with, g_without, "λ > 0 left the generator's weights as λ = 0 did");
    eprintln!("mean D(fake) after one G step: λ = 0.5 → {fooled:.5}, λ = 0 → {plain:.5}");
    assert!(fooled > plain, "G stepped against D is not judged more real: {fooled} vs {plain}");
}

/// With 2×2 rays a pixel, a generated view is the 64-px render (same
/// weights, same samples) averaged over 2×2 blocks, in [−1, 1].
#[test]
fn supersampled_fakes_average_the_finer_render() {
    autodiff::set_threads_to_cores();
    let two = AdvConfig { fake_supersample: 2, ..AdvConfig::default() };
    let fine = AdvConfig { rig: Rig::with_out_size(64), ..AdvConfig::default() };
    let (a, b) =
        (AdversarialTrainer::new(small_fit(), two).unwrap(), AdversarialTrainer::new(small_fit(), fine).unwrap());
    let (mut ta, mut tb) = (Tape::new(), Tape::new());
    let va = a.render_view(&mut ta, 70.0, &mut ChaCha8Rng::seed_from_u64(3));
    let vb = b.render_view(&mut tb, 70.0, &mut ChaCha8Rng::seed_from_u64(3));
    let (va, vb) = (ta.value(va), tb.value(vb));
    assert_eq!((va.shape(), vb.shape()), (&[1, 3, 32, 32][..], &[1, 3, 64, 64][..]));
    let mut worst = 0f32;
    for c in 0..3 {
        for y in 0..32 {
            for x in 0..32 {
                let m = (0..4).map(|k| vb[[0, c, 2 * y + k / 2, 2 * x + k % 2]]).sum::<f32>() / 4.0;
                worst = worst.max((m - va[[0, c, y, x]]).abs());
            }
        }
    }
    assert!(worst < 1e-5, "block average differs by {worst}");
    assert!(va.iter().any(|&v| v > -0.999), "an all-black view proves little");
}

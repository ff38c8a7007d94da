//! Pins what the redesign must not change: the same seed gives
//! the same pixel fit and adversarial checkpoints bit for bit.
//!
//! The pins ([`PINS`]) were first taken before the refactor (commit 64a4b0a, 2026-12-14,
//! this repo's 2-core x86_64 CI machine) by running this very test with
//! `SVRF_PRINT_PINS=1`. The bits depend on the instruction set the CPU has
//! ([`gemm_kernel`]): each set of pins lists the kernels it holds for, and is
//! checked bit for bit there. Since 2026-12-23 AVX-512 and AVX2 + FMA share
//! one set (`autodiff::gemm_thin` takes the same products on both, with the
//! same sums). On any other kernel the pixel run's weight sums must agree
//! with the pins to 1e-4 (relative; matrixmultiply's AVX2 kernel landed
//! 2.4e-5 away) and the adversarial run's first losses, before any update,
//! to 1e-5 (five D steps amplify rounding far beyond any useful tolerance).

use gan::config::AdvConfig;
use gan::reals::RealView;
use gan::train::AdversarialTrainer;
use geometry::image::Image;
use geometry::rig::Rig;
use nerf::config::{FitConfig, Preset};
use nerf::train::Trainer;
use nerf::views::supervised_views;
use scene::dataset::cars::{fig3_dataset_scene, render_view};
use scene::procedural::car;
use scene::render::PreparedMesh;

/// The sgemm kernel matrixmultiply 0.3 selects at run time on this CPU
/// (the order of its own detection in `sgemm_kernel.rs`).
fn gemm_kernel() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return "avx512f";
        }
        if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2") {
            return "fma+avx2";
        }
        if std::arch::is_x86_feature_detected!("avx") {
            return "avx";
        }
    }
    "other"
}

/// The pins of the kernels in `kernels`: checkpoint fingerprints and per-step loss bits.
struct Pins {
    kernels: &'static [&'static str],
    pixel: (u64, f64, f64),
    pixel_losses: [u32; 20],
    adversarial: (u64, f64, f64),
    adversarial_losses: [u32; 20],
    resume_losses: [u32; 5],
    resume_param_sum: f64,
}

/// The pins of the CPU's kernel, if we have them.
fn pins_for_this_cpu() -> Option<&'static Pins> {
    PINS.iter().find(|p| p.kernels.contains(&gemm_kernel()))
}

fn render(seed: u64, i: usize, a: f32) -> Image {
    let s = PreparedMesh::new(car(seed, i).1).unwrap();
    render_view(&Rig::default(), &s, a, &fig3_dataset_scene(), String::new()).0.image.unwrap()
}

/// FNV-1a over the bits of every tensor, in name order, plus Σw and Σ|w| in f64.
fn fingerprint(named: Vec<(String, Vec<f32>)>) -> (u64, f64, f64) {
    let mut named = named;
    named.sort_by(|a, b| a.0.cmp(&b.0));
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let (mut sum, mut abs) = (0.0f64, 0.0f64);
    for (name, v) in &named {
        for b in name.bytes().chain(v.iter().flat_map(|x| x.to_bits().to_le_bytes())) {
            h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
        sum += v.iter().map(|&x| x as f64).sum::<f64>();
        abs += v.iter().map(|&x| x.abs() as f64).sum::<f64>();
    }
    (h, sum, abs)
}

/// Which of a kernel's pins a run is checked against.
#[derive(Clone, Copy)]
enum Run {
    Pixel,
    Adversarial,
}

fn check(run: Run, got: (u64, f64, f64), losses: &[f32]) {
    let what = match run {
        Run::Pixel => "pixel",
        Run::Adversarial => "adversarial",
    };
    if std::env::var_os("SVRF_PRINT_PINS").is_some() {
        let bits: Vec<String> = losses.iter().map(|l| format!("0x{:08x}", l.to_bits())).collect();
        println!(
            "{what}: kernel {} hash 0x{:016x} sum {:e} abs {:e} losses [{}]",
            gemm_kernel(),
            got.0,
            got.1,
            got.2,
            bits.join(", ")
        );
    }
    let bits: Vec<u32> = losses.iter().map(|l| l.to_bits()).collect();
    if let Some(pins) = pins_for_this_cpu() {
        let (want, want_losses) = match run {
            Run::Pixel => (pins.pixel, &pins.pixel_losses),
            Run::Adversarial => (pins.adversarial, &pins.adversarial_losses),
        };
        assert_eq!(
            got.0,
            want.0,
            "{what}: weights differ from the pinned run (bits, kernel {}); sums {} / {} vs {} / {}",
            gemm_kernel(),
            got.1,
            got.2,
            want.1,
            want.2
        );
        assert_eq!(&bits[..], &want_losses[..], "{what}: per-step losses differ from the pinned run");
        return;
    }
    let reference = &PINS[0];
    match run {
        Run::Pixel => {
            for (g, w) in [(got.1, reference.pixel.1), (got.2, reference.pixel.2)] {
                assert!((g - w).abs() <= 1e-4 * w.abs(), "{what}: {g} vs pinned {w} (kernel {})", gemm_kernel());
            }
        }
        Run::Adversarial => {
            // Step 1's pixel and generator losses come before any update.
            for (i, (&g, &w)) in losses.iter().zip(&reference.adversarial_losses).take(2).enumerate() {
                let w = f32::from_bits(w);
                assert!(
                    (g - w).abs() <= 1e-5 * w.abs(),
                    "{what}: loss {i} {g} vs pinned {w} (kernel {})",
                    gemm_kernel()
                );
            }
            assert!(losses.iter().skip(4).all(|l| l.is_finite()), "{what}: non-finite losses {losses:?}");
        }
    }
}

fn checkpoint_fingerprint(dir: &std::path::Path) -> (u64, f64, f64) {
    let f = autodiff::io::TensorFile::<f32>::load(&dir.join("checkpoint.safetensors")).unwrap();
    // The fakes' poses joined the format after the pins (for the pose-aware D).
    let mut named: Vec<(String, Vec<f32>)> = f
        .tensors
        .iter()
        .filter(|(n, _)| n != "fakes/thetas")
        .map(|(n, t)| (n.clone(), t.iter().copied().collect()))
        .collect();
    for k in ["step", "adam_t", "adam_d_t", "rng_word_pos"] {
        if let Some(v) = f.metadata.get(k) {
            named.push((format!("meta/{k}={v}"), Vec::new()));
        }
    }
    fingerprint(named)
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("svrf-pinned-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// 20 pixel steps of the `fast` preset on the canonical and mirrored views.
#[test]
fn twenty_pixel_steps_match_the_pinned_run() {
    autodiff::set_threads_to_cores();
    let _kernels = svrf_tests::default_kernels();
    let canonical = render(0, 2, 0.0);
    let views = supervised_views(&Rig::default(), &canonical, 0.0, true, None).unwrap();
    let mut cfg = FitConfig::preset(Preset::Fast);
    cfg.train.steps = 20;
    let mut tr = Trainer::new(cfg);
    let mut losses = Vec::new();
    for _ in 0..20 {
        losses.push(tr.step(&views).unwrap().loss);
    }
    let dir = tmp("pixel");
    tr.save(&dir).unwrap();
    if let Some(keep) = std::env::var_os("SVRF_KEEP_PINNED_CHECKPOINT") {
        std::fs::copy(dir.join("checkpoint.safetensors"), keep).unwrap();
    }
    check(Run::Pixel, checkpoint_fingerprint(&dir), &losses);
}

/// 5 adversarial iterations (batch 2, R1 on, symmetry on) from scratch.
#[test]
fn five_adversarial_steps_match_the_pinned_run() {
    autodiff::set_threads_to_cores();
    let _kernels = svrf_tests::default_kernels();
    let reals: Vec<RealView> = (3..5)
        .flat_map(|i| {
            [40.0, 130.0].map(|a| RealView {
                image: render(0, i, a),
                canonical: render(0, i, 0.0),
                car: i,
                theta_deg: a,
            })
        })
        .collect();
    let canonical = render(0, 2, 0.0);
    let mut fit = FitConfig::preset(Preset::Fast);
    fit.train.steps = 5;
    // The settings of the pinned run: the discriminator fixes (exact R1, matching-aware
    // pairing, one D batch) became the defaults after the pins; the old path they
    // replaced stays selectable and bit-exact.
    let adv = AdvConfig {
        batch: 2,
        r1: gan::config::R1::FiniteDifference,
        pairing: gan::config::Pairing::OwnCar,
        joint_d_batch: false,
        whole_supervised_views: true,
        ..AdvConfig::default()
    };
    let mut tr = AdversarialTrainer::new(fit, adv).unwrap();
    let mut losses = Vec::new();
    for _ in 0..5 {
        let s = tr.step(&canonical, &reals).unwrap();
        losses.extend([s.pixel, s.generator, s.discriminator, s.r1]);
    }
    let dir = tmp("adversarial");
    tr.save(&dir).unwrap();
    check(Run::Adversarial, checkpoint_fingerprint(&dir), &losses);
}

// Taken at commit 64a4b0a (before the redesign), kernel avx512f, 2 threads;
// re-pinned on 2026-12-15 (per-ray near/far): the last sample's δ
// of a `open_far` fit now runs from *each ray's* last sample to its own far
// bound, where before every ray used ray 0's. With ray 0's δ put back, the
// per-ray code reproduced the 64a4b0a pins bit for bit (checked by hand),
// so this is the only change. Renders (unjittered) are unchanged.
// Re-pinned again on 2026-12-15: a fit step now draws only its
// rays' indices (`rand::seq::index::sample`) instead of shuffling every
// pixel index, so the draws' stream changed. With the old full shuffle
// (`views::shuffled_batch`) in its place, the previous pins held bit for
// bit (checked), so this is the only change.
// And once more the same day (rounding only): products with at
// most 128 columns go through `autodiff::gemm_thin` (A never packed), and
// the f32 positional encoding takes one f64 `sin_cos` per coordinate and
// the double-angle recurrence (`autodiff::kernels`). The pixel losses move
// by at most 1.3e-6 (relative) from the pins of the index draw; the
// adversarial ones by at most 0.19 % (a generator loss, where five D steps
// amplify the rounding). Under `kernels::set_reference(true)` the
// arithmetic is the old one (the shipped priors' replay shows it exactly).
// From 2026-12-17 to 2026-12-23 AVX2 had pins of its own: its thin
// kernel took only products with k ≤ 1024, so ∂W over a batch went through
// matrixmultiply, which sums in another order (the adversarial weight sum
// came out 0.07 % away from the AVX-512 pins; 18 % before the AVX2 thin
// kernel). Now the AVX2 kernel takes long products too, in the same spans
// and blocks as AVX-512's, and a 2-core AMD EPYC (Zen 3) reproduced every
// AVX-512 pin below bit for bit, pixel, adversarial and resumed runs.
/// The pins, one entry per set of kernels; the first is the reference for
/// kernels we have no pins for.
const PINS: [Pins; 1] = [Pins {
    kernels: &["avx512f", "fma+avx2"],
    pixel: (0x19f3_ed4f_8496_76d9, -9.299398971839823e0, 1.7468483004185932e3),
    pixel_losses: [
        0x3d12f033, 0x3cd585ec, 0x3ce4e2bd, 0x3cd04624, 0x3cbd7074, 0x3cb32e0f, 0x3cb092cd, 0x3ca7b891, 0x3c9bc9a4,
        0x3cac6277, 0x3ca60b84, 0x3c8dd7a3, 0x3ca7935d, 0x3c982b46, 0x3c9688ff, 0x3c99151f, 0x3c9a85a7, 0x3c9a0b06,
        0x3c985059, 0x3c9b701d,
    ],
    // (pixel, generator, discriminator, R1) per iteration; the first has no D step (NaN).
    adversarial: (0xbf4f_913e_fa62_9828, 1.9726593839494392e3, 2.3618725458294802e5),
    adversarial_losses: [
        0x3d11614a, 0x3e6d15a0, 0x7fc00000, 0x7fc00000, 0x3ce0d987, 0x3ea37338, 0x4003f4d7, 0x40ff1dac, 0x3cd7a430,
        0x3ee5b11a, 0x3fe00094, 0x40567a30, 0x3cda57fd, 0x3f20e27f, 0x3fe7f3e6, 0x3e822e26, 0x3cd6c7cd, 0x3f6ca5f4,
        0x3fa2c595, 0x3fa87e54,
    ],
    // Re-pinned with the index draw, like the pixel pins.
    resume_losses: [0x3c969225, 0x3c91913e, 0x3ca46acf, 0x3c94bd93, 0x3c976587],
    resume_param_sum: -1.0504481308931645e1,
}];

/// The 20-step checkpoint above, written by the code before the redesign
/// (`SVRF_KEEP_PINNED_CHECKPOINT`), still loads, renders and resumes.
const PRE_REDESIGN_CHECKPOINT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/pre-redesign-fit");
/// Σ colour+alpha and Σ depth of its 45° render (from the old code), and
/// the losses and Σw of 5 resumed steps are in [`PINS`].
const PINNED_RENDER_45: (f64, f64) = (7.290176475411281e2, 9.327288111709058e2);

#[test]
fn the_pre_redesign_checkpoint_loads_renders_and_resumes() {
    autodiff::set_threads_to_cores();
    let _kernels = svrf_tests::default_kernels();
    let dir = std::path::Path::new(PRE_REDESIGN_CHECKPOINT);
    let model = nerf::checkpoint::load_model(dir, Some(Preset::Fast)).unwrap();
    let r = model.render(&Rig::default().camera(45.0));
    let colour: f64 = r.image.data.iter().flat_map(|p| p.iter()).map(|&v| v as f64).sum();
    let depth: f64 = r.depth.iter().map(|&v| v as f64).sum();
    // A blank model renders colour sum 0; this one shows the car.
    for (got, want) in [(colour, PINNED_RENDER_45.0), (depth, PINNED_RENDER_45.1)] {
        assert!((got - want).abs() <= 1e-5 * want.abs(), "{got} vs pinned {want}");
    }
    let canonical = render(0, 2, 0.0);
    let views = supervised_views(&Rig::default(), &canonical, 0.0, true, None).unwrap();
    let mut tr = Trainer::load(dir).unwrap();
    assert_eq!(tr.step, 20);
    tr.cfg.steps = 25;
    let mut losses = Vec::new();
    while tr.step < 25 {
        losses.push(tr.step(&views).unwrap().loss);
    }
    let sum: f64 =
        tr.model.params.ids().map(|id| tr.model.params.value(id).iter().map(|&v| v as f64).sum::<f64>()).sum();
    if std::env::var_os("SVRF_PRINT_PINS").is_some() {
        let bits: Vec<String> = losses.iter().map(|l| format!("0x{:08x}", l.to_bits())).collect();
        println!("resume: losses [{}] sum {sum:e}", bits.join(", "));
    }
    if let Some(pins) = pins_for_this_cpu() {
        assert_eq!(losses.iter().map(|l| l.to_bits()).collect::<Vec<_>>(), pins.resume_losses);
        assert_eq!(sum, pins.resume_param_sum);
    } else {
        let want = PINS[0].resume_param_sum;
        assert!((sum - want).abs() <= 1e-6 * want.abs(), "{sum} vs pinned {want}");
    }
}

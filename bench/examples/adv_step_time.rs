//! Times a few adversarial iterations at batch 16 (a quick look before the
//! criterion bench): `cargo run --release -p bench --features examples --example adv_step_time -- fast 5`.
//! A third argument names a fast kernel (`packed`, `finish`, …:
//! `autodiff::kernels::Fast`) to leave out every other step, in pairs whose
//! order alternates (both arms give the same bits); each line says its arm.
use gan::config::AdvConfig;
use gan::reals::RealView;
use gan::train::AdversarialTrainer;
use geometry::rig::Rig;
use nerf::config::{FitConfig, Preset};
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::PreparedMesh;

fn main() {
    // Two worker threads and glibc keeping freed buffers, as `svrf` runs (without the
    // latter every step maps its activations afresh: docs/design/kernels.md, "The heap").
    autodiff::set_threads(std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2));
    let args: Vec<String> = std::env::args().collect();
    let preset = args.get(1).map(String::as_str).unwrap_or("fast");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let ab: Option<autodiff::kernels::Fast> = args.get(3).map(|k| k.parse().unwrap());
    let rig = Rig::default();
    let render = |i: usize, a: f32| {
        let s = PreparedMesh::new(car(0, i).1).unwrap();
        render_view(&rig, &s, a, &dataset_scene(), String::new()).0.image.unwrap()
    };
    let reals: Vec<RealView> = (1..4)
        .flat_map(|i| {
            [40.0, 200.0].map(|a| RealView { image: render(i, a), canonical: render(i, 0.0), car: i, theta_deg: a })
        })
        .collect();
    let canonical = render(0, 0.0);
    let mut tr =
        AdversarialTrainer::new(FitConfig::preset(preset.parse::<Preset>().unwrap()), AdvConfig::default()).unwrap();
    for k in 0..n {
        let on = ab.is_none() || (k + k / 2) % 2 == 0;
        if let Some(kernel) = ab {
            autodiff::kernels::set_fast(kernel, on);
        }
        let t = std::time::Instant::now();
        let s = tr.step(&canonical, &reals).unwrap();
        let p = s.times;
        println!(
            "step {k}{}: {:.3} s (D steps {:.3}, G forward {:.3}, G backward {:.3})  pixel {:.4} G {:.3} D {:.3}",
            if on { "" } else { " (left out)" },
            t.elapsed().as_secs_f64(),
            p.d_steps,
            p.g_forward,
            p.g_backward,
            s.pixel,
            s.generator,
            s.discriminator
        );
    }
}

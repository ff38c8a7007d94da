//! W3's (`disc`), W1's (`nerf-coarse`), the `fast` fit's (`fit-fast`) or
//! the `paper` fit's (`fit-paper`)
//! training step with one fast kernel and without it, alternated step by
//! step in one run (`autodiff::kernels::set_fast`): `packed` (our packed
//! products against matrixmultiply), `col2im` (col2im's gather against its
//! scatter-add), `heads` (the field's heads in the trunk's node against
//! a `linear` node a head), `finish` (thin products that finish their
//! sums as they store, against the product and then a pass), `dead`,
//! `composite`, `cat` or `rowpass` (`autodiff::kernels::Fast` says what
//! each is and what it falls back to).
//! Both arms give the same bits, so the run trains as either would alone,
//! and the two share the host's noise. Prints one JSON line: each arm's
//! median and fastest step (ms) and the run's first three losses.
//!
//!     SVRF_THREADS=2 taskset -c 0,1 target/release/examples/kernel_step_ab packed disc 100
//!
//! (Named `packed_step_ab`, without the kernel argument, until 2026-12-22.)
use autodiff::kernels::{set_fast, Fast};
use bench::disc::DiscWorkload;
use bench::fields::{NerfShape, NerfWorkload};
use std::time::Instant;

/// A fit of one 32×32 car view with `preset`'s field, 1024 rays a step.
fn car_fit(preset: nerf::config::Preset) -> (nerf::train::Trainer, Vec<nerf::views::TrainView>) {
    use nerf::config::FitConfig;
    use scene::dataset::cars::{dataset_scene, render_view};
    let scene = scene::render::PreparedMesh::new(scene::procedural::car(0, 0).1).expect("car 0");
    let rig = geometry::rig::Rig::default();
    let img = render_view(&rig, &scene, 0.0, &dataset_scene(), String::new()).0.image.expect("an image");
    let views = vec![nerf::views::TrainView::new(&rig.camera(0.0), &img, None).expect("a view")];
    let mut cfg = FitConfig::preset(preset);
    cfg.train.rays_per_step = 1024;
    (nerf::train::Trainer::new(cfg), views)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kernel: Fast = args.get(1).map(String::as_str).unwrap_or("packed").parse().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2);
    });
    let name = args.get(2).map(String::as_str).unwrap_or("disc");
    let pairs: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(50);
    let threads: usize = std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2);
    autodiff::set_threads(threads);
    let mut step: Box<dyn FnMut() -> f64> = match name {
        "disc" => {
            let mut w = DiscWorkload::<f32>::from_seed(0);
            Box::new(move || w.step().expect("the discriminator step") as f64)
        }
        "nerf-coarse" => {
            let mut w = NerfWorkload::from_seed(NerfShape::coarse(), 0);
            Box::new(move || w.step() as f64)
        }
        "fit-fast" | "fit-paper" => {
            // `nerf --bench fit_step`'s `fast` row: 1024 rays of one 32×32
            // car view; or the same with the `paper` preset's fields.
            let preset = if name == "fit-fast" { nerf::config::Preset::Fast } else { nerf::config::Preset::Paper };
            let (mut tr, views) = car_fit(preset);
            let profile = std::env::var_os("SVRF_PROFILE_OPS").is_some();
            tr.set_op_profiling(profile);
            let mut steps = 0;
            Box::new(move || {
                let loss = tr.step(&views).expect("the fit step").loss as f64;
                steps += 1;
                if profile && steps % 20 == 0 {
                    eprintln!("after {steps} steps:\n{}", tr.op_profile().expect("profiling is on"));
                }
                loss
            })
        }
        other => {
            eprintln!("unknown workload {other:?}: disc, nerf-coarse, fit-fast, fit-paper");
            std::process::exit(2);
        }
    };
    let losses = [step(), step(), step()];
    step(); // warm-up
    let mut times = [vec![], vec![]];
    for i in 0..2 * pairs {
        // Which arm goes first alternates too, pair by pair.
        let on = (i + i / 2) % 2 == 0;
        set_fast(kernel, on);
        let t = Instant::now();
        step();
        times[usize::from(!on)].push(t.elapsed().as_secs_f64() * 1e3);
    }
    set_fast(kernel, true);
    let [on, off] = times.map(|mut t| {
        t.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        (t[t.len() / 2], t[0])
    });
    println!(
        "{{\"kernel\":\"{kernel:?}\",\"workload\":\"{name}\",\"threads\":{threads},\"pairs\":{pairs},\"on_median_ms\":{:.2},\"on_min_ms\":{:.2},\"off_median_ms\":{:.2},\"off_min_ms\":{:.2},\"first3_losses\":{losses:?}}}",
        on.0, on.1, off.0, off.1
    );
}

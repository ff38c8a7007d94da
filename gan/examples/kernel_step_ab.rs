//! W3's (`disc`) or W1's (`nerf-coarse`) training step with one fast
//! kernel and without it, alternated step by step in one run
//! (`autodiff::kernels::set_fast`): `packed` (our packed products against
//! matrixmultiply) or `col2im` (col2im's gather against its scatter-add).
//! Both arms give the same bits, so the run trains as either would alone,
//! and the two share the host's noise. Prints one JSON line: each arm's
//! median and fastest step (ms) and the run's first three losses.
//!
//!     SVRF_THREADS=2 taskset -c 0,1 target/release/examples/kernel_step_ab packed disc 100
//!
//! (Named `packed_step_ab`, without the kernel argument, until 2026-12-22.)
use autodiff::kernels::{set_fast, Fast};
use gan::workload::DiscWorkload;
use nerf::workload::{NerfShape, NerfWorkload};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kernel = match args.get(1).map(String::as_str).unwrap_or("packed") {
        "packed" => Fast::Packed,
        "col2im" => Fast::Col2imGather,
        other => {
            eprintln!("unknown kernel {other:?}: packed, col2im");
            std::process::exit(2);
        }
    };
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
        other => {
            eprintln!("unknown workload {other:?}: disc, nerf-coarse");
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

//! W3's (`disc`) or W1's (`nerf-coarse`) training step with the packed
//! path and without it (matrixmultiply), alternated step by step in one
//! run (`autodiff::kernels::set_packed`). Both give the same bits, so the
//! run trains as either would alone, and the two arms share the host's
//! noise. Prints one JSON line: each arm's median and fastest step (ms)
//! and the run's first three losses.
//!
//!     SVRF_THREADS=2 taskset -c 0,1 target/release/examples/packed_step_ab disc 100
use gan::workload::DiscWorkload;
use nerf::workload::{NerfShape, NerfWorkload};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("disc");
    let pairs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(50);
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
        let packed = (i + i / 2) % 2 == 0;
        autodiff::kernels::set_packed(packed);
        let t = Instant::now();
        step();
        times[usize::from(!packed)].push(t.elapsed().as_secs_f64() * 1e3);
    }
    autodiff::kernels::set_packed(true);
    let [p, m] = times.map(|mut t| {
        t.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        (t[t.len() / 2], t[0])
    });
    println!(
        "{{\"workload\":\"{name}\",\"threads\":{threads},\"pairs\":{pairs},\"packed_median_ms\":{:.2},\"packed_min_ms\":{:.2},\"mm_median_ms\":{:.2},\"mm_min_ms\":{:.2},\"first3_losses\":{losses:?}}}",
        p.0, p.1, m.0, m.1
    );
}

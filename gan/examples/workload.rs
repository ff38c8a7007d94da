//! Runs one reference workload the way the peers' driver does (first steps,
//! one warm-up, then timed steps) and prints one line of JSON, so its peak
//! memory can be read with `/usr/bin/time -v`:
//!
//!     SVRF_THREADS=2 taskset -c 0,1 /usr/bin/time -v \
//!         target/release/examples/workload nerf-coarse 10

use autodiff::workloads::SgemmWorkload;
use gan::workload::DiscWorkload;
use nerf::workload::{NerfShape, NerfWorkload};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("nerf-tiny");
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let threads: usize = std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2);
    autodiff::set_threads(threads);
    let mut step: Box<dyn FnMut() -> f64> = match name {
        "nerf-coarse" => {
            let mut w = NerfWorkload::from_seed(NerfShape::coarse(), 0);
            Box::new(move || w.step() as f64)
        }
        "nerf-tiny" => {
            let mut w = NerfWorkload::from_seed(NerfShape::tiny(), 0);
            Box::new(move || w.step() as f64)
        }
        "disc" => {
            let mut w = DiscWorkload::<f32>::from_seed(0);
            Box::new(move || w.step().expect("step") as f64)
        }
        "sgemm" => {
            let mut w = SgemmWorkload::new(65536, 256, 256, 2);
            Box::new(move || {
                w.step();
                0.0
            })
        }
        other => {
            eprintln!("unknown workload {other:?}: nerf-coarse, nerf-tiny, disc, sgemm");
            std::process::exit(2);
        }
    };
    let t0 = Instant::now();
    let first = step();
    let first_s = t0.elapsed().as_secs_f64();
    let losses = [first, step(), step()];
    step(); // warm-up
    let mut times: Vec<f64> = (0..steps)
        .map(|_| {
            let t = Instant::now();
            step();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    let median = if times.len() % 2 == 1 {
        times[times.len() / 2]
    } else {
        0.5 * (times[times.len() / 2 - 1] + times[times.len() / 2])
    };
    println!(
        "{{\"workload\":\"{name}\",\"threads\":{threads},\"first_step_s\":{first_s:.3},\"median_ms\":{median:.1},\"min_ms\":{:.1},\"max_ms\":{:.1},\"steps\":{steps},\"first3_losses\":{losses:?}}}",
        times[0],
        times[times.len() - 1]
    );
}

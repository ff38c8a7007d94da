//! Runs one reference workload the way the peers' driver does (first steps,
//! one warm-up, then timed steps) and prints one line of JSON, so its peak
//! memory can be read with `/usr/bin/time -v`:
//!
//!     SVRF_THREADS=2 taskset -c 0,1 /usr/bin/time -v \
//!         target/release/examples/workload nerf-coarse 10
//!
//! With `SVRF_PROFILE_OPS=1` it also prints, on stderr, where the timed
//! steps' time went op by op (`autodiff::profile`).

use autodiff::profile::OpProfile;
use bench::disc::DiscWorkload;
use bench::fields::{NerfShape, NerfWorkload};
use bench::peers::SgemmWorkload;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("nerf-tiny");
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let threads: usize = std::env::var("SVRF_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2);
    autodiff::set_threads(threads);
    let mut w: Box<dyn Workload> = match name {
        "nerf-coarse" => Box::new(NerfWorkload::from_seed(NerfShape::coarse(), 0)),
        "nerf-tiny" => Box::new(NerfWorkload::from_seed(NerfShape::tiny(), 0)),
        "disc" => Box::new(DiscWorkload::<f32>::from_seed(0)),
        "sgemm" => Box::new(SgemmWorkload::new(65536, 256, 256, 2)),
        other => {
            eprintln!("unknown workload {other:?}: nerf-coarse, nerf-tiny, disc, sgemm");
            std::process::exit(2);
        }
    };
    let mut step = || w.step();
    let t0 = Instant::now();
    let first = step();
    let first_s = t0.elapsed().as_secs_f64();
    let losses = [first, step(), step()];
    step(); // warm-up
    w.set_op_profiling(std::env::var_os("SVRF_PROFILE_OPS").is_some());
    let mut step = || w.step();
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
    if let Some(p) = w.op_profile() {
        eprintln!("time per op over the {steps} timed steps:\n{p}");
    }
}

/// What the driver needs of a workload.
trait Workload {
    /// One step; the loss before the update (0 for sgemm).
    fn step(&mut self) -> f64;
    fn set_op_profiling(&mut self, _on: bool) {}
    fn op_profile(&self) -> Option<&OpProfile> {
        None
    }
}

impl Workload for NerfWorkload {
    fn step(&mut self) -> f64 {
        NerfWorkload::step(self) as f64
    }
    fn set_op_profiling(&mut self, on: bool) {
        NerfWorkload::set_op_profiling(self, on)
    }
    fn op_profile(&self) -> Option<&OpProfile> {
        NerfWorkload::op_profile(self)
    }
}

impl Workload for DiscWorkload<f32> {
    fn step(&mut self) -> f64 {
        DiscWorkload::step(self).expect("step") as f64
    }
    fn set_op_profiling(&mut self, on: bool) {
        DiscWorkload::set_op_profiling(self, on)
    }
    fn op_profile(&self) -> Option<&OpProfile> {
        DiscWorkload::op_profile(self)
    }
}

impl Workload for SgemmWorkload {
    fn step(&mut self) -> f64 {
        SgemmWorkload::step(self);
        0.0
    }
}

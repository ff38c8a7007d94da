//! The README's "Where the rest of the `paper` step goes" (2026-12-24,
//! last) and the standing section's sentence on it, against their file:
//! our per-op timers over 20 steps, and the workers' idle time from `perf`.

use super::readme_standing::{f, json, says};
use super::readme_volume_op::flat_readme;
use serde_json::Value;

const FILE: &str = "docs/bench/paper-step-idle-zen3-20261224.json";

fn section() -> String {
    super::readme_standing::section("### Where the rest of the `paper` step goes")
}

/// The share (%) of the op named `name` in the per-op profile.
fn op_share(ops: &[Value], name: &str) -> f64 {
    f(&ops.iter().find(|o| o["op"] == name).unwrap_or_else(|| panic!("{name}"))["share_pct"])
}

#[test]
fn the_op_shares_are_the_file() {
    let text = section();
    let d = json(FILE);
    assert_eq!(d["commit"], "b6e1878");
    let ops = d["op_profile"]["ops"].as_array().unwrap();
    assert_eq!(d["op_profile"]["steps"], 20);
    let total: f64 = ops.iter().map(|o| f(&o["share_pct"])).sum();
    assert!((total - 100.0).abs() < 0.5, "the shares are the whole profile: {total}");
    let (linear, cat) = (op_share(ops, "linear"), op_share(ops, "linear_cat"));
    let dense = linear + cat;
    assert!(dense > 95.0, "the dense layers are the step: {dense}");
    says(
        &text,
        &format!(
            "the dense layers took {dense:.1} % of the ops' time, `linear` {linear:.1} % and `linear_cat` {cat:.1} %"
        ),
    );
    says(
        &text,
        &format!(
            "The encoding took {:.1} %, the tape's sums of gradients {:.1} % and volume rendering {:.1} %",
            op_share(ops, "positional_encoding"),
            op_share(ops, "(accumulate)"),
            op_share(ops, "volume_render")
        ),
    );
    says(&flat_readme(), &format!("The dense layers take {dense:.1} % of the ops' time"));
}

#[test]
fn the_idle_time_is_the_file() {
    let text = section();
    let r = &json(FILE)["idle"]["result"];
    let running: Vec<f64> = r["workers_running_share"].as_array().unwrap().iter().map(f).collect();
    says(
        &text,
        &format!("the two workers ran {:.1} % and {:.1} % of the time", running[0] * 100.0, running[1] * 100.0),
    );
    let idle = f(&r["idle_share_of_both_workers"]) * 100.0;
    // The gaps and the samples count the same time: the running shares and the idle share add up.
    let from_running = 100.0 - (running[0] + running[1]) * 50.0;
    assert!((idle - from_running).abs() < 0.5, "idle {idle} against {from_running} from the running shares");
    says(&text, &format!("so {idle:.2} % of their time was idle"));
    says(&text, &format!("The main thread took {:.2} % of the samples", f(&r["other_threads_sample_share"]) * 100.0));
    let tile = f(&r["other_worker_ran_meanwhile_share"]["autodiff::gemm_thin::packed_avx2::tile"]) * 100.0;
    assert!(tile > 50.0, "a waiting worker waits for the other's packed product: {tile}");
    says(&text, &format!("other was in the packed tile {tile:.1} % of the time"));
    let by_length = r["idle_seconds_by_gap_length"].as_object().unwrap();
    let mid: f64 = ["< 10 ms", "< 30 ms", "< 100 ms"].iter().map(|k| f(&by_length[*k])).sum();
    let all: f64 = by_length.values().map(f).sum();
    assert!(mid > all / 2.0, "most of the idle time is in gaps of 3 to 100 ms: {mid} of {all}");
    says(&text, &format!("Perfect balance would take back at most those {idle:.2} % of the step"));
    let miss = super::readme_paper_rowpass::pinned_median_s() / 6.0;
    assert!(idle / 100.0 > miss - 1.0, "more than the miss");
    says(&text, &format!("That is more than the {miss:.2}× miss"));
    says(&flat_readme(), &format!("two workers sit idle {idle:.2} % of theirs"));
}

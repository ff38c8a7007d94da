//! The README's re-run of `svrf demo` on Zen 3 (2026-12-23) against its
//! result file: the run time, each run's canonical and novel PSNR and wall
//! time, the prior's two numbers and the drawing's.

use super::readme_numbers::{result, root};
use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn the_demo_rerun_matches_its_result_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let text = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let has = |s: String| assert!(text.contains(&s), "README lacks {s:?}");
    let d = result("demo-zen3-20261223.json");
    assert_eq!(d["command"], "cargo run --release -p svrf-cli -- demo");
    let run = f(&d["run_s"]).round() as u64;
    assert!((f(&d["wall_clock_s"]) - f(&d["build_s"]) - f(&d["run_s"])).abs() < 0.01);
    let build = f(&d["build_s"]).round() as u64;
    has(format!("**{} min {} s** after a {} min {} s build", run / 60, run % 60, build / 60, build % 60));
    let car = &d["summary"]["cars"][0];
    let [a, control, b] = ["pixel", "control", "adversarial"].map(|k| &car[k]);
    let pair = |r: &Value| format!("{:.2} / {:.2} dB", f(&r["canonical_psnr"]), f(&r["novel_psnr"]));
    has(format!("(a) {}, (a′) {}, (b) {}", pair(a), pair(control), pair(b)));
    let secs = [a, control, b].map(|r| format!("{:.0} s", f(&r["seconds"])));
    has(format!("in {}, {} and {}.", secs[0], secs[1], secs[2]));
    let below = f(&control["novel_psnr"]) - f(&b["novel_psnr"]);
    has(format!("(b) is {below:.2} dB below its control"));
    for r in [a, control, b] {
        assert_eq!(f(&r["width_ratio"]), 1.0, "all three are 1.00 wide");
    }
    let m = &d["prior"]["methods"];
    let (ff, ft) = (&m["prior-global-feedforward"], &m["prior-finetune"]);
    has(format!(
        "{:.2} dB / IoU {:.3} feed-forward and {:.2} dB / {:.3} fine-tuned ({:.0} s)",
        f(&ff["novel_psnr"]),
        f(&ff["novel_iou"]),
        f(&ft["novel_psnr"]),
        f(&ft["novel_iou"]),
        f(&ft["seconds_per_car"])
    ));
    let drawing = &d["drawing"];
    has(format!(
        "The drawing takes {:.1} s, with a side IoU of {:.3}",
        f(&drawing["seconds"]),
        f(&drawing["silhouette_iou"])
    ));
}

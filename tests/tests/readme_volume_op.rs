//! The README's "Volume rendering as one op" (2026-12-24, later) against its
//! files: the per-op profiles, the A/B table, the adversarial A/B, the
//! criterion sets and the standing rows they give.

use super::readme_numbers::{median, root};
use super::readme_speed::{bench_lines, min_max};
use super::readme_standing::{f, json, says};
use serde_json::Value;

fn section() -> String {
    super::readme_standing::section("### Volume rendering as one op")
}

/// The README with its whitespace runs made single spaces.
pub(super) fn flat_readme() -> String {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    readme.split_whitespace().collect::<Vec<_>>().join(" ")
}

const CRITERION: &str = "docs/bench/volume-op-criterion-zen3-20261224.json";
/// The commit whose runs the standing table takes (chosen before they ran).
const FINAL: &str = "031c360";

/// Forward + backward ms of the ops `ops` in one profile ("before" or "after").
fn profile_ms(which: &str, ops: &[&str]) -> f64 {
    let p = json("docs/bench/volume-op-profile-zen3-20261224.json");
    let rows = p[which]["rows"].as_array().unwrap();
    ops.iter()
        .map(|op| {
            let r = rows.iter().find(|r| r["op"] == *op).unwrap_or_else(|| panic!("{which}: {op}"));
            f(&r["forward_ms"]) + f(&r["backward_ms"])
        })
        .sum()
}

const CHAIN: [&str; 9] =
    ["mul", "sum_axes", "neg", "exp", "exclusive_cumsum", "reshape", "expm1", "add", "rsub_scalar"];

#[test]
fn the_profiles_are_the_file() {
    let text = section();
    let p = json("docs/bench/volume-op-profile-zen3-20261224.json");
    let steps = 400.0;
    for which in ["before", "after"] {
        let mlp = p[which]["rows"].as_array().unwrap().iter().find(|r| r["op"] == "mlp").unwrap().clone();
        assert_eq!(f(&mlp["calls"]), steps, "{which}: one trunk node a step");
    }
    let chain = profile_ms("before", &CHAIN);
    says(&text, &format!("took {chain:.1} ms of the 400 steps, {:.2} ms a step", chain / steps));
    let op = profile_ms("after", &["volume_render"]);
    says(&text, &format!("`volume_render` took {op:.1} ms ({:.2} ms a step)", op / steps));
    let (acc_before, acc_after) = (profile_ms("before", &["(accumulate)"]), profile_ms("after", &["(accumulate)"]));
    says(&text, &format!("(`(accumulate)`) {acc_after:.1} ms instead of {acc_before:.1} ms"));
    let (before_s, after_s) = (f(&p["before"]["fit_seconds"]), f(&p["after"]["fit_seconds"]));
    says(&text, &format!("the fit {after_s:.1} s instead of {before_s:.1} s"));
    assert!(after_s < before_s && op < chain / 4.0, "the op is the faster");
    let standing = format!("took another {:.1} ms a step; as one op it takes {:.1} ms", chain / steps, op / steps);
    says(&flat_readme(), &standing);
}

fn ab_runs(workload: &str) -> Vec<Value> {
    bench_lines("volume-op-ab-zen3-20261224.jsonl").into_iter().filter(|l| l["workload"] == workload).collect()
}

#[test]
fn the_ab_table_is_the_file() {
    let text = section();
    let mut ratios = Vec::new();
    for (workload, name) in [("fit-fast", "`fast`"), ("fit-paper", "`paper`")] {
        let runs = ab_runs(workload);
        for r in &runs {
            assert_eq!(r["first3_losses"], runs[0]["first3_losses"], "every run starts with the same losses");
            assert_eq!(r["kernel"], "FusedComposite");
            let (on, off) = (f(&r["on_median_ms"]), f(&r["off_median_ms"]));
            let commit = r["commit"].as_str().unwrap();
            says(
                &text,
                &format!("| {name} | {commit} | {} | {off:.2} ms | {on:.2} ms | {:.2} |", r["pairs"], on / off),
            );
            if workload == "fit-fast" {
                ratios.push(on / off);
            }
        }
    }
    assert_eq!(ratios.len(), 6);
    let (lo, hi) = min_max(&ratios);
    says(&flat_readme(), &format!("and the step {lo:.2}–{hi:.2}× as long in six A/B runs"));
    let paper = f(&ab_runs("fit-paper")[0]["on_median_ms"]) / 1e3;
    says(&text, &format!("The `paper` step stays at {:.2}× its target here ({paper:.2} s a step", paper / 6.0));
}

#[test]
fn the_adversarial_ab_is_the_file() {
    let text = section();
    let lines = bench_lines("volume-op-ab-zen3-20261224.jsonl");
    let adv: Vec<&Value> = lines.iter().filter(|l| l.get("steps").is_some()).collect();
    assert_eq!(adv.len(), 2);
    let arm = |line: &Value, on: bool, key: &str| -> Vec<f64> {
        let steps = line["steps"].as_array().unwrap();
        steps.iter().filter(|s| f(&s["step"]) > 0.0 && s["fused_on"] == on).map(|s| f(&s[key])).collect()
    };
    let (a, b) = (adv[0], adv[1]);
    let m = |line: &Value, on: bool, key: &str| median(arm(line, on, key));
    says(
        &text,
        &format!(
            "took {:.3} against {:.3} s at {} and {:.3} against {:.3} s at {} (medians of {} and {} iterations)",
            m(a, true, "seconds"),
            m(a, false, "seconds"),
            a["commit"].as_str().unwrap(),
            m(b, true, "seconds"),
            m(b, false, "seconds"),
            b["commit"].as_str().unwrap(),
            arm(a, true, "seconds").len(),
            arm(a, false, "seconds").len()
        ),
    );
    says(
        &text,
        &format!(
            "G's backward gained most: {:.3} against {:.3} s, and {:.3} against {:.3} s",
            m(a, true, "g_backward_s"),
            m(a, false, "g_backward_s"),
            m(b, true, "g_backward_s"),
            m(b, false, "g_backward_s")
        ),
    );
}

/// The `fast` criterion run medians (ms) at `commit`, set by set.
fn fast_sets(commit: &str) -> Vec<Vec<f64>> {
    let c = json(CRITERION);
    let sets = c["fast_sets"].as_array().unwrap().iter().filter(|s| s["commit"] == commit);
    sets.map(|s| s["runs"].as_array().unwrap().iter().map(|r| f(&r["median_ms"])).collect()).collect()
}

/// The adversarial criterion run medians (s) at `commit`.
fn adversarial_runs(commit: &str) -> Vec<f64> {
    let c = json(CRITERION);
    let at = c["adversarial"].as_array().unwrap().iter().find(|a| a["commit"] == commit).unwrap().clone();
    at["runs"].as_array().unwrap().iter().map(|r| f(&r["median_s"])).collect()
}

/// The standing table's Zen 3 `fast` cell (ms) and adversarial cell (s).
pub(super) fn standing_zen3() -> (f64, f64) {
    (median(fast_sets(FINAL).concat()), median(adversarial_runs(FINAL)))
}

#[test]
fn the_criterion_runs_are_the_file() {
    let text = section();
    for commit in ["da39830", FINAL] {
        let sets = fast_sets(commit);
        assert_eq!(sets.len(), 3, "{commit}: three sets");
        for set in &sets {
            says(&text, &format!("{:.3}, {:.3} and {:.3} ms", set[0], set[1], set[2]));
        }
        let adv = adversarial_runs(commit);
        says(&text, &format!("{:.4}, {:.4} and {:.4} s at {commit}", adv[0], adv[1], adv[2]));
    }
    let early = median(fast_sets("da39830").concat());
    says(&text, &format!("(median of the nine {early:.3} ms)"));
    let (fast, adv) = standing_zen3();
    assert!(fast <= 40.0 && fast > 30.0, "met; the moonshot not");
    says(&text, &format!("The median of those nine is **{fast:.3} ms**"));
    says(&text, &format!("at {:.2}× it", fast / 40.0));
    assert!(adv <= 1.0);
    says(&text, &format!("The median at {FINAL} is **{adv:.3} s**"));
}

//! The README's "The `paper` field's wide layers" (2026-12-24)
//! against its files: the profile, the A/B table and its null run, the
//! dead-row count, criterion's runs and the CLI fits before and after.

use super::readme_numbers::median;
use super::readme_speed::{bench_lines, min_max};
use super::readme_standing::{f, json, says};
use super::readme_volume_op::flat_readme;
use serde_json::Value;

fn section() -> String {
    super::readme_standing::section("### The `paper` field's wide layers")
}

const AB: &str = "paper-step-wide-ab-zen3-20261224.jsonl";
const CRITERION: &str = "docs/bench/paper-step-criterion-zen3-20261224.json";

/// The median of criterion's three `paper` runs (s): the standing table's cell.
pub(super) fn criterion_median_s() -> f64 {
    median(json(CRITERION)["runs"].as_array().unwrap().iter().map(|r| f(&r["median_s"])).collect())
}

/// The A/B runs of the day's two changes (the null run left out).
fn change_runs() -> Vec<Value> {
    bench_lines(AB).into_iter().filter(|l| l["kernel"] != "FusedHeads").collect()
}

/// The lowest and highest with/without ratio of the two changes' A/B runs.
pub(super) fn ab_ratio_range() -> (f64, f64) {
    let ratios: Vec<f64> = change_runs().iter().map(|r| f(&r["on_median_ms"]) / f(&r["off_median_ms"])).collect();
    min_max(&ratios)
}

/// The long dead-row A/B (steps 5–64): its one line.
fn later() -> Value {
    bench_lines("paper-step-dead-long-ab-zen3-20261224.jsonl").remove(0)
}

/// The shipping arm's median step (s) over steps 5–64.
pub(super) fn later_on_median_s() -> f64 {
    f(&later()["on_median_ms"]) / 1e3
}

#[test]
fn the_later_ab_is_the_file() {
    let text = section();
    let l = later();
    assert_eq!(l["kernel"], "DeadRows");
    assert_eq!(l["pairs"], 30);
    let early = bench_lines(AB);
    assert_eq!(l["first3_losses"], early[0]["first3_losses"], "the same fit");
    let (on, off) = (f(&l["on_median_ms"]), f(&l["off_median_ms"]));
    says(&text, &format!("{off:.2} ms with every row, {on:.2} ms with the dead rows left out, {:.2}×", on / off));
    says(&text, &format!("(its fastest step: {:.2} s)", f(&l["on_min_ms"]) / 1e3));
    assert!(on <= 6000.0, "under the target past the first steps");
    let flat = flat_readme();
    says(
        &flat,
        &format!("Over steps 5–64 the step's median was {:.2} s, {:.2}× the same fit's steps", on / 1e3, on / off),
    );
}

#[test]
fn the_profile_is_the_file() {
    let text = section();
    let p = json("docs/bench/paper-profile-zen3-20261224.json");
    let rows = p["rows"].as_array().unwrap();
    let ms = |op: &str| {
        let r = rows.iter().find(|r| r["op"] == op).unwrap();
        f(&r["forward_ms"]) + f(&r["backward_ms"])
    };
    let total = f(&p["total_forward_ms"]) + f(&p["total_backward_ms"]);
    let steps = f(&p["steps"]);
    says(
        &text,
        &format!(
            "gave `linear` {:.1} % of the op time and `concat` {:.1} %",
            100.0 * ms("linear") / total,
            100.0 * ms("concat") / total
        ),
    );
    says(&text, &format!("{:.1} ms, {:.1} ms a step", ms("concat"), ms("concat") / steps));
}

#[test]
fn the_ab_table_and_the_null_run_are_the_file() {
    let text = section();
    let lines = bench_lines(AB);
    let earlier = bench_lines("volume-op-ab-zen3-20261224.jsonl");
    let paper = earlier.iter().find(|l| l["workload"] == "fit-paper").unwrap();
    let names = [
        ("DeadRows", "`dead` (DeadRows)"),
        ("SplitConcat", "`cat` (SplitConcat)"),
        ("FusedHeads", "`heads` (FusedHeads), a null run"),
    ];
    for l in &lines {
        assert_eq!(l["first3_losses"], paper["first3_losses"], "the same bits as the day's earlier paper runs");
        assert_eq!(l["commit"], "fdd3b1f");
        let name = names.iter().find(|(k, _)| l["kernel"] == *k).unwrap().1;
        let (on, off) = (f(&l["on_median_ms"]), f(&l["off_median_ms"]));
        says(&text, &format!("| {name} | {} | {off:.2} ms | {on:.2} ms | {:.2} |", l["pairs"], on / off));
    }
    let null = lines.iter().find(|l| l["kernel"] == "FusedHeads").unwrap();
    let (n_lo, n_hi) = min_max(&[f(&null["on_median_ms"]), f(&null["off_median_ms"])]);
    let (c_lo, c_hi) = min_max(&change_runs().iter().map(|l| f(&l["on_median_ms"])).collect::<Vec<_>>());
    says(&text, &format!("Its {:.2} is what", f(&null["on_median_ms"]) / f(&null["off_median_ms"])));
    says(
        &text,
        &format!(
            "Its steps took {:.2}–{:.2} s, where the same code's arms ran at {:.2}–{:.2} s",
            n_lo / 1e3,
            n_hi / 1e3,
            c_lo / 1e3,
            c_hi / 1e3
        ),
    );
    let (lo, hi) = ab_ratio_range();
    assert!(hi < 0.9 && lo > 0.5, "both changes gain");
    let flat = flat_readme();
    let ratio = |k: &str| {
        let l = change_runs().into_iter().find(|l| l["kernel"] == k).unwrap();
        f(&l["on_median_ms"]) / f(&l["off_median_ms"])
    };
    says(
        &flat,
        &format!(
            "took {:.2}× as long with the first and {:.2}× with the second",
            ratio("DeadRows"),
            ratio("SplitConcat")
        ),
    );
}

#[test]
fn the_dead_row_count_is_the_file() {
    let text = section();
    let d = json("docs/bench/paper-live-rows-zen3-20261224.json");
    let rows = f(&d["rows"]["fine"]);
    let parts: Vec<String> = d["by_step"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| format!("{:.1} % at step {}", 100.0 * (rows - f(&b["fine_live"])) / rows, b["step"]))
        .collect();
    let (last, first) = parts.split_last().unwrap();
    says(&text, &format!("{} and {last}", first.join(", ")));
    let dead: Vec<f64> =
        d["by_step"].as_array().unwrap()[1..].iter().map(|b| 100.0 * (rows - f(&b["fine_live"])) / rows).collect();
    let (lo, hi) = min_max(&dead);
    let flat = flat_readme();
    says(&flat, &format!("{lo:.1}–{hi:.1} % are dead in steps 2–8"));
}

#[test]
fn criterion_is_the_file() {
    let text = section();
    let runs: Vec<f64> = json(CRITERION)["runs"].as_array().unwrap().iter().map(|r| f(&r["median_s"])).collect();
    says(
        &text,
        &format!(
            "{:.3}, {:.3} and {:.3} s. Their median is **{:.3} s**",
            runs[0],
            runs[1],
            runs[2],
            criterion_median_s()
        ),
    );
    assert!(criterion_median_s() > 6.0, "the target is missed");
}

#[test]
fn the_cli_fits_are_the_file() {
    let text = section();
    let runs = bench_lines("paper-fit-before-after-zen3-20261224.jsonl");
    let secs = |build: &str| -> Vec<f64> {
        runs.iter().filter(|r| r["build"] == build).map(|r| f(&r["fit_seconds"])).collect()
    };
    let (b, a) = (secs("before"), secs("after"));
    assert!(runs.iter().all(|r| r["final_loss"] == runs[0]["final_loss"]), "the same loss");
    says(
        &text,
        &format!(
            "12 steps took {:.1} and {:.1} s before, and {:.1} and {:.1} s after, to the same loss",
            b[0], b[1], a[0], a[1]
        ),
    );
    says(&text, &format!("round that is {:.2}× and {:.2}× as long", a[0] / b[0], a[1] / b[1]));
    let d = json("docs/bench/paper-live-rows-zen3-20261224.json");
    let rows = f(&d["rows"]["fine"]);
    let dead: Vec<f64> = d["cli_fit"]["by_step"].as_array().unwrap()[2..]
        .iter()
        .map(|s| 100.0 * (rows - f(&s["fine_live"])) / rows)
        .collect();
    let (lo, hi) = min_max(&dead);
    says(&text, &format!("few rows: {lo:.1}–{hi:.1} % of the fine pass's in steps 3–8"));
}

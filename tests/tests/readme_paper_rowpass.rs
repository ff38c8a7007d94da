//! The README's "The `paper` step's row pass, and criterion's steps
//! pinned" (2026-12-24, later) against its files: the two profiles, the
//! A/B runs, criterion's runs under its own sampling and with the steps
//! pinned.

use super::readme_numbers::median;
use super::readme_speed::{bench_lines, min_max};
use super::readme_standing::{f, json, says};
use super::readme_volume_op::flat_readme;
use serde_json::Value;

fn section() -> String {
    super::readme_standing::section("### The `paper` step's row pass")
}

const PINNED: &str = "docs/bench/paper-step-criterion-steps2-11-zen3-20261224.json";

/// The median of criterion's three `paper` runs with its steps pinned (s):
/// the standing table's cell.
pub(super) fn pinned_median_s() -> f64 {
    median(json(PINNED)["runs"].as_array().unwrap().iter().map(|r| f(&r["median_s"])).collect())
}

/// A profile's share (%) of the symbol that contains `name`.
fn share(profile: &Value, name: &str) -> f64 {
    let rows = profile["rows"].as_array().unwrap();
    f(&rows.iter().find(|r| r["symbol"].as_str().unwrap().contains(name)).unwrap_or_else(|| panic!("{name}"))
        ["share_pct"])
}

#[test]
fn the_profiles_are_the_file() {
    let text = section();
    let p = json("docs/bench/paper-perf-rowpass-zen3-20261224.json");
    let (before, after) = (&p["before"], &p["after"]);
    assert_eq!((before["commit"].as_str(), after["commit"].as_str()), (Some("c79db07"), Some("c65687f")));
    let b = |n: &str| share(before, n);
    says(
        &text,
        &format!(
            "the packed tile took {:.2} % of the samples, the thin tile {:.2} % and packing A {:.2} %",
            b("packed_avx2::tile"),
            b("gemm_thin::avx2::tile"),
            b("pack_a")
        ),
    );
    says(
        &text,
        &format!(
            "`mask` {:.2} %, the dead-row scan (inlined into `from_iter`) {:.2} % and `column_sums` {:.2} %",
            b("linear::mask"),
            b("from_iter"),
            b("column_sums")
        ),
    );
    says(
        &text,
        &format!("`ndarray::stacking::concatenate` {:.2} % and `memmove` {:.2} %", b("concatenate"), b("memmove")),
    );
    let passes_before =
        ["linear::mask", "from_iter", "column_sums", "concatenate", "memmove"].iter().map(|n| b(n)).sum::<f64>();
    says(&text, &format!("Together that is {passes_before:.2} %."));
    let a = |n: &str| share(after, n);
    let passes_after = a("call_mut") + a("memmove");
    says(
        &text,
        &format!(
            "the pass (inlined into rayon's `call_mut`) {:.2} % and `memmove` {:.2} %, {passes_after:.2} % in all, against {passes_before:.2} %",
            a("call_mut"),
            a("memmove")
        ),
    );
    assert!(passes_after < passes_before, "the pass is cheaper work");
}

#[test]
fn the_ab_runs_are_the_file() {
    let text = section();
    let lines = bench_lines("paper-step-rowpass-ab-zen3-20261224.jsonl");
    let earlier = bench_lines("paper-step-wide-ab-zen3-20261224.jsonl");
    let mut ratios = vec![];
    for l in &lines {
        assert_eq!(l["first3_losses"], earlier[0]["first3_losses"], "the same fit");
        let kernel = match l["kernel"].as_str().unwrap() {
            "OneRowPass" => "`rowpass` (OneRowPass)",
            "FusedHeads" => "`heads` (FusedHeads), a null run",
            other => panic!("{other}"),
        };
        let (on, off) = (f(&l["on_median_ms"]), f(&l["off_median_ms"]));
        let commit = l["commit"].as_str().unwrap();
        says(&text, &format!("| {commit} | {kernel} | {} | {off:.2} ms | {on:.2} ms | {:.2} |", l["pairs"], on / off));
        if l["kernel"] == "OneRowPass" {
            ratios.push(on / off);
        }
    }
    let (lo, hi) = min_max(&ratios);
    assert!(lo > 0.9 && hi > 1.0, "within noise, as the README says: {lo}–{hi}");
    let with_pass: Vec<f64> = lines.iter().filter(|l| l["pairs"] == 30).map(|l| f(&l["on_median_ms"]) / 1e3).collect();
    let (w_lo, w_hi) = min_max(&with_pass);
    says(&text, &format!("and {w_lo:.2}–{w_hi:.2} s in this section's 30-pair arms with the pass on"));
    assert!(w_hi <= 6.0, "under the target past the first steps");
}

/// Criterion's estimate of step 1 decided the steps it timed: 2–11 over
/// 6 s, 2–21 under.
#[test]
fn criterions_own_sampling_is_the_file() {
    let text = section();
    let lines = bench_lines("paper-step-criterion-protocol-zen3-20261224.jsonl");
    let own: Vec<&Value> =
        lines.iter().filter(|l| l["protocol"].as_str().is_some_and(|p| p.starts_with("criterion"))).collect();
    assert_eq!(own.len(), 6);
    for l in &own {
        let (est, iters) = (f(&l["warm_up_estimate_s"]), l["iterations"].as_u64().unwrap());
        assert_eq!(iters, if est >= 6.0 { 10 } else { 20 }, "60 s over 10 samples");
        let steps = if iters == 10 { "2–11" } else { "2–21" };
        says(
            &text,
            &format!("| {} | {est:.3} s | {steps} | {:.3} s |", l["commit"].as_str().unwrap(), f(&l["median_s"])),
        );
    }
    let before: Vec<String> =
        own.iter().filter(|l| l["commit"] == "fdd3b1f").map(|l| format!("{:.3}", f(&l["median_s"]))).collect();
    says(&text, &format!("The before build's runs gave {}, {} and {} s", before[0], before[1], before[2]));
    let pinned: Vec<String> =
        lines.iter().filter(|l| l["commit"] == "bf58dea").map(|l| format!("{:.3}", f(&l["median_s"]))).collect();
    says(
        &text,
        &format!("at bf58dea, before the in-place blocks, gave {}, {} and {} s", pinned[0], pinned[1], pinned[2]),
    );
}

#[test]
fn the_pinned_criterion_runs_are_the_file() {
    let text = section();
    let runs: Vec<f64> = json(PINNED)["runs"].as_array().unwrap().iter().map(|r| f(&r["median_s"])).collect();
    assert!(json(PINNED)["runs"].as_array().unwrap().iter().all(|r| r["iterations"] == 10), "steps 2–11");
    let m = pinned_median_s();
    says(&text, &format!("{:.3}, {:.3} and {:.3} s. Their median is **{m:.3} s**", runs[0], runs[1], runs[2]));
    says(&text, &format!("in steps 2–11, by {:.2}× in this hour", m / 6.0));
    assert!(m > 6.0, "the target is missed");
    let flat = flat_readme();
    says(
        &flat,
        &format!("Criterion's steps 2–11, pinned since bf58dea, took {m:.3} s at c65687f, {:.2}× the target", m / 6.0),
    );
}

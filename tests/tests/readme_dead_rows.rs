//! The README's "Rows that carry no gradient, left out of the backward"
//! (2026-12-24) against its files: the dead-row counts, the A/B table, the
//! criterion sets and their median, the profile's shares and the
//! adversarial A/B.

use super::readme_numbers::{median, root};
use super::readme_speed::bench_lines;
use super::readme_standing::{f, json, says};
use serde_json::Value;

fn section() -> String {
    super::readme_standing::section("### Rows that carry no gradient, left out of the backward")
}

/// Each criterion set's three run medians (ms).
pub(super) fn criterion_medians() -> Vec<Vec<f64>> {
    let c = json("docs/bench/fast-step-dead-rows-zen3-20261224.json");
    c["sets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|set| set["runs"].as_array().unwrap().iter().map(|r| f(&r["median_ms"])).collect())
        .collect()
}

#[test]
fn the_counts_and_the_criterion_sets_are_the_files() {
    let text = section();
    let counts = json("docs/bench/dead-rows-count-20261223.json");
    let fit = &counts["fit_fast"];
    let last = fit["by_step"].as_array().unwrap().last().unwrap().clone();
    let (dead, rows) = (f(&last["dead_rows"]), f(&fit["rows_per_step"]));
    says(
        &text,
        &format!("found {} such rows of the step's {} at step {}", thousands(dead), thousands(rows), last["step"]),
    );
    says(&text, &format!("({:.0} %, from about step 50 on)", 100.0 * dead / rows));
    says(
        &text,
        &format!("and {} of its {} rays with no live sample", last["dead_blocks"], fit["blocks_of_64_per_step"]),
    );
    let sets = criterion_medians();
    assert_eq!(sets.len(), 3);
    for set in &sets {
        let [a, b, c] = [set[0], set[1], set[2]];
        says(&text, &format!("{a:.3}, {b:.3} and {c:.3} ms"));
    }
    let all = median(sets.concat());
    assert!(all > 40.0, "reported as not met");
    says(&text, &format!("The median of the nine is **{all:.3} ms**, against 58.104 ms before"));
    says(&text, &format!("**not met, by {:.0} %**", (all / 40.0 - 1.0) * 100.0));
    let quietest = sets.iter().map(|s| median(s.clone())).fold(f64::INFINITY, f64::min);
    says(&text, &format!("The quietest set's median is {quietest:.3} ms"));
    let before = json("docs/bench/fast-step-avx2-20261223.json");
    let before = median(before["runs"].as_array().unwrap().iter().map(|r| f(&r["median_ms"])).collect());
    assert_eq!(format!("{before:.3}"), "58.104");
}

/// "1,234" for 1234.
fn thousands(v: f64) -> String {
    let s = format!("{}", v as u64);
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[test]
fn the_ab_table_and_the_adversarial_runs_are_the_file() {
    let text = section();
    let lines = bench_lines("dead-rows-ab-zen3-20261224.jsonl");
    let runs: Vec<&Value> = lines.iter().filter(|l| l["kernel"] == "DeadRows").collect();
    let names = ["1", "2", "3", "a whole fit", "4", "5"];
    assert_eq!(runs.len(), names.len());
    let mut every = vec![];
    for (name, r) in names.iter().zip(&runs) {
        assert_eq!(r["first3_losses"], runs[0]["first3_losses"], "every run starts with the same losses");
        let (on, off) = (f(&r["on_median_ms"]), f(&r["off_median_ms"]));
        every.push(off);
        says(&text, &format!("| {name} | {} | {off:.2} ms | {on:.2} ms | {:.2} |", r["pairs"], on / off));
    }
    let (lo, hi) = every.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    says(&text, &format!("the arm over every row ran at {lo:.1}–{hi:.1} ms"));
    // The standing section's summary of the same runs.
    let ratios: Vec<f64> = runs.iter().map(|r| f(&r["on_median_ms"]) / f(&r["off_median_ms"])).collect();
    let (rlo, rhi) = ratios.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let readme = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let summary = format!("the step took {rlo:.2}–{rhi:.2}× as long in {} A/B runs", runs.len());
    assert!(readme.contains(&summary.replace("6 A/B", "six A/B")), "the standing section should say {summary:?}");
    let adv = lines.iter().find(|l| l.get("steps").is_some()).expect("the adversarial line");
    let steps: Vec<&Value> = adv["steps"].as_array().unwrap().iter().filter(|s| f(&s["step"]) > 0.0).collect();
    let arm = |on: bool, key: &str| -> Vec<f64> {
        steps.iter().filter(|s| s["dead_rows_on"] == on).map(|s| f(&s[key])).collect()
    };
    let (gb_on, gb_off) = (arm(true, "g_backward_s"), arm(false, "g_backward_s"));
    says(
        &text,
        &format!(
            "G's backward still took {:.3} s with the rows left out, against {:.3} s without (medians of {} and {} iterations)",
            median(gb_on.clone()),
            median(gb_off.clone()),
            gb_on.len(),
            gb_off.len()
        ),
    );
    let (on, off) = (arm(true, "seconds"), arm(false, "seconds"));
    says(&text, &format!("The iteration took {:.3} against {:.3} s", median(on.clone()), median(off.clone())));
    let all = [on, off].concat();
    let (lo, hi) = all.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    says(&text, &format!("on a host that ran it at {lo:.3}–{hi:.3} s"));
}

#[test]
fn the_profile_shares_are_the_file() {
    let text = section();
    let p = json("docs/bench/perf-fast-dead-rows-zen3-20261224.json");
    let share = |symbol: &str| {
        f(&p["top"].as_array().unwrap().iter().find(|t| t["symbol"] == symbol).expect("in the profile")["percent"])
    };
    let (tile, rows) = (share("autodiff::gemm_thin::avx2::tile"), share("autodiff::gemm_thin::avx2::row_block"));
    let (encode, sincos) = (share("autodiff::ops::encoding::encode::{{closure}}"), share("__sincos_fma"));
    says(
        &text,
        &format!(
            "the thin tile takes {tile:.2} % of the samples, its row loop {rows:.2} %, and the positional encoding {:.2} % ({encode:.2} % and `sincos` {sincos:.2} %)",
            encode + sincos
        ),
    );
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let readme = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let standing = format!("and the encoding ({:.2} % of the samples;", encode + sincos);
    assert!(readme.contains(&standing), "the standing section should say {standing:?}");
}

#[test]
fn the_paper_count_is_the_file() {
    let text = section();
    let c = json("docs/bench/dead-rows-paper-count-20261224.json");
    let steps: Vec<&Value> = c["by_step"].as_array().unwrap().iter().filter(|s| f(&s["step"]) >= 2.0).collect();
    let range = |key: &str, rows: f64| {
        let v: Vec<f64> = steps.iter().map(|s| 100.0 * f(&s[key]) / rows).collect();
        let (lo, hi) = v.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        format!("{lo:.1}–{hi:.1} %")
    };
    let (fine, coarse) = (f(&c["rows"]["fine"]), f(&c["rows"]["coarse"]));
    says(
        &text,
        &format!("{} of the fine field's 196,608 rows in steps 2–{}", range("fine_dead_rows", fine), steps.len() + 1),
    );
    says(&text, &format!("and {} of the coarse field's 65,536", range("coarse_dead_rows", coarse)));
    assert_eq!((fine, coarse), (196_608.0, 65_536.0));
}

#[test]
fn the_adversarial_criterion_runs_are_the_file() {
    let text = section();
    let c = json("docs/bench/adv-criterion-zen3-20261224.json");
    let m: Vec<String> = c["runs"].as_array().unwrap().iter().map(|r| format!("{:.4}", f(&r["median_s"]))).collect();
    says(&text, &format!("gave medians of {}, {} and {} s", m[0], m[1], m[2]));
    assert!(m.iter().all(|v| v.parse::<f64>().unwrap() > 1.079), "slower than 2026-12-23's 1.079 s");
}

//! The README's "heads in the trunk's node, six-row tiles, and finished
//! stores" section (2026-12-22) against its files: the two builds in
//! turn (two runs), the heads alone, criterion, the tile probes and the
//! profiles before and after.

use super::readme_numbers::{median, root};
use super::readme_speed::min_max;
use serde_json::Value;

fn lines(file: &str) -> Vec<Value> {
    let text = std::fs::read_to_string(root().join("docs/bench").join(file)).unwrap();
    text.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

fn json(file: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(root().join("docs/bench").join(file)).unwrap()).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// One run of the A/B script: each build's fit-step rounds (the mean of
/// the two arms' medians), the heads' runs, and W2's medians by build and threads.
struct Run {
    fit: [Vec<f64>; 2],
    heads: Vec<Value>,
    w2: Vec<(String, u64, f64)>,
    losses: Vec<Value>,
}

fn run(tag: &str) -> Run {
    let all = lines(&format!("fast-step-fused-20261222{tag}.jsonl"));
    assert_eq!(all[0]["meta"]["old"], "45effb5");
    assert_eq!(all[0]["meta"]["new"], "f56c59f");
    let mut r = Run { fit: [Vec::new(), Vec::new()], heads: Vec::new(), w2: Vec::new(), losses: Vec::new() };
    for l in &all[1..] {
        let (x, build) = (&l["run"], l["build"].as_str().unwrap());
        match (x["workload"].as_str().unwrap(), x["kernel"].as_str()) {
            ("fit-fast", Some("Packed")) => {
                r.fit[(build == "new") as usize].push((f(&x["on_median_ms"]) + f(&x["off_median_ms"])) / 2.0);
                r.losses.push(x["first3_losses"].clone());
            }
            ("fit-fast", Some("FusedHeads")) => {
                r.losses.push(x["first3_losses"].clone());
                r.heads.push(x.clone());
            }
            ("nerf-tiny", _) => r.w2.push((build.to_string(), x["threads"].as_u64().unwrap(), f(&x["median_ms"]))),
            other => panic!("unexpected line {other:?}"),
        }
    }
    r
}

#[test]
fn the_fused_section_matches_its_ab_runs() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let says = |text: String| assert!(flat.contains(&text), "README should say {text:?}");
    let has_row = |row: String| assert!(readme.contains(&row), "README should have the row {row:?}");
    let (a, b) = (run("a"), run("b"));
    let mut old_medians = Vec::new();
    for (tag, r) in [("a", &a), ("b", &b)] {
        assert_eq!(r.fit[0].len(), 6, "run {tag}: 6 rounds a build");
        assert!(r.losses.iter().all(|l| *l == r.losses[0]), "run {tag}: the same first losses in every run");
        let (old, new) = (median(r.fit[0].clone()), median(r.fit[1].clone()));
        has_row(format!("| `fast` fit step, two threads | {tag} | {old:.2} ms | {new:.2} ms | {:.2} |", new / old));
        assert!(r.fit[0].iter().zip(&r.fit[1]).all(|(o, n)| n < o), "run {tag}: the new build wins every round");
        old_medians.push(old);
        let arm = |key: &str| median(r.heads.iter().map(|h| f(&h[key])).collect());
        let (on, off) = (arm("on_median_ms"), arm("off_median_ms"));
        assert_eq!(r.heads.len(), 3, "run {tag}: 3 heads runs");
        says(format!("run {tag}, {on:.2} ms with them against {off:.2} ms without ({:.2})", on / off));
        assert!(on < off, "run {tag}: the fused heads are faster");
        for (threads, name) in [(1, "one thread"), (2, "two threads")] {
            let w2 = |build: &str| {
                median(r.w2.iter().filter(|(b, t, _)| b == build && *t == threads).map(|(_, _, v)| *v).collect())
            };
            let (old, new) = (w2("old"), w2("new"));
            has_row(format!("| W2 nerf-tiny, {name} | {tag} | {old:.1} ms | {new:.1} ms | {:.2} |", new / old));
        }
    }
    says(format!("the build before these changes took {:.2} and {:.2} ms a step", old_medians[0], old_medians[1]));
    let ((lo_old, hi_old), (lo_new, hi_new)) = (min_max(&a.fit[0]), min_max(&a.fit[1]));
    says(format!(
        "the old build's rounds spread from {lo_old:.2} to {hi_old:.2} ms, the new one's from {lo_new:.2} to {hi_new:.2} ms"
    ));
}

#[test]
fn the_fused_section_matches_its_probes_and_profiles() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let says = |text: String| assert!(flat.contains(&text), "README should say {text:?}");
    // The tile probes: six rows beat four on every product.
    let t = json("thin-tiles-six-rows-20261222.json");
    let list = |v: &Value| v.as_array().unwrap().iter().map(f).collect::<Vec<f64>>();
    says(format!("the FMA peak is {:.1} GFLOP/s", median(list(&t["fma_peak"]["avx512_gflops"]))));
    for (key, label, unit, digits, higher_is_better) in [
        ("x_w_block_in_l1", "`x·W`, a 64-row block in L1", "gflops", 1, true),
        ("dw_span_1024_in_l2", "∂W over one 1024-row span in L2", "gflops", 1, true),
        ("dw_65536_rows_from_memory", "∂W over 65,536 rows from memory", "ms", 2, false),
    ] {
        let (four, six) = (list(&t[key][format!("four_rows_{unit}")]), list(&t[key][format!("six_rows_{unit}")]));
        let range = |v: &[f64]| {
            let (lo, hi) = min_max(v);
            let u = if unit == "ms" { " ms" } else { " GFLOP/s" };
            format!("{lo:.digits$}–{hi:.digits$}{u}")
        };
        says(format!("| {label} | {} | {} |", range(&four), range(&six)));
        let (worst_six, best_four) =
            if higher_is_better { (min_max(&six).0, min_max(&four).1) } else { (-min_max(&six).1, -min_max(&four).0) };
        assert!(worst_six > best_four, "{key}: six rows beat four in every reading");
    }
    // Criterion: not met.
    let p = json("fast-step-fused-profile-20261222.json");
    assert_eq!(p["commit"], "f56c59f");
    let crit: Vec<f64> = p["criterion"]["runs"].as_array().unwrap().iter().map(|r| f(&r["median_ms"])).collect();
    let (lo, hi) = min_max(&crit);
    let m = median(crit.clone());
    says(format!("{m:.3} ms, the median of the 3 runs' medians ({lo:.3} to {hi:.3} ms)"));
    says(format!("{:.2}× the ≤ 40 ms target, {:.1} ms over", m / 40.0, m - 40.0));
    assert!(m > 40.0, "the target is not met");
    // The profiles after, and before.
    let share = |op: &str| {
        f(&p["op_profile"]["rows"].as_array().unwrap().iter().find(|r| r["op"] == op).unwrap()["share_percent"])
    };
    says(format!(
        "the trunk node now takes {:.1} % of the op time, and the encoding {:.1} %",
        share("mlp"),
        share("positional_encoding")
    ));
    let top = |symbol: &str| {
        let rows = p["perf"]["top_self"].as_array().unwrap();
        f(&rows.iter().find(|r| r["symbol"] == symbol).unwrap_or_else(|| panic!("{symbol}"))["self_percent"])
    };
    says(format!(
        "the thin tile takes {:.2} % of the samples. `gemm_thin::blocked` takes {:.2} %",
        top("autodiff::gemm_thin::avx512::tile"),
        top("autodiff::gemm_thin::blocked")
    ));
    says(format!("The encoding takes {:.2} %", top("autodiff::ops::encoding::encode::{{closure}}")));
    let before = &p["before"];
    let op = |k: &str| f(&before["op_profile_share_percent"][k]);
    says(format!(
        "the trunk node took {:.1} % of the op time, the heads' two `linear` nodes {:.1} %, and the tape's sum of their two ∂h {:.1} %",
        op("mlp"),
        op("linear"),
        op("(accumulate)")
    ));
    let perf = |k: &str| f(&before["perf_self_percent"][k]);
    says(format!(
        "the thin tile took {:.1} % of the samples, the trunk's ReLU mask pass {:.1} %, the bias sums {:.1} % and the forward epilogue {:.1} %",
        perf("autodiff::gemm_thin::avx512::tile"),
        perf("relu mask pass (FnMut::call_mut)"),
        perf("sum_axis"),
        perf("autodiff::ops::linear::epilogue")
    ));
    says(format!("{:.1} ms for the 65,536 × 1 column", f(&before["slice_forward_ms_per_call"]["value"])));
}

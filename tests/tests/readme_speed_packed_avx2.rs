//! The README's "Our packed products on AVX2" section (2026-12-23, later)
//! against its files: the probe of single products, the steps with the
//! packed path and the finished stores in and out, and the peer table.

use super::readme_numbers::{median, root};
use serde_json::Value;

fn lines(file: &str) -> Vec<Value> {
    std::fs::read_to_string(root().join("docs/bench").join(file))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).unwrap()
}

#[test]
fn the_packed_avx2_probe_rows_match_their_file() {
    let (readme, probe) = (readme(), lines("packed-avx2-probe-20261223.jsonl"));
    assert!(probe.iter().all(|l| l["same_bits"] == true), "the packed path gives matrixmultiply's bits");
    let products: Vec<&str> =
        probe.iter().filter(|l| l["round"] == 1).map(|l| l["product"].as_str().unwrap()).collect();
    assert_eq!(products.len(), 11, "eleven products a round");
    let mut ratios = vec![];
    for product in products {
        let of = |key: &str| -> f64 {
            let v: Vec<f64> = probe.iter().filter(|l| l["product"] == product).map(|l| f(&l[key])).collect();
            assert_eq!(v.len(), 3, "{product}: three rounds");
            median(v)
        };
        let (ours, mm) = (of("packed_median_ms"), of("mm_median_ms"));
        ratios.push(ours / mm);
        let row = format!("| {product} | {ours:.3} ms | {mm:.3} ms | {:.2} |", ours / mm);
        assert!(readme.contains(&row), "README should have the probe row {row:?}");
    }
    let faster = ratios.iter().filter(|&&r| r < 1.0).count();
    let says = format!("faster on {faster} of the 11 products");
    assert!(readme.split_whitespace().collect::<Vec<_>>().join(" ").contains(&says), "README should say {says:?}");
}

/// The first build's probe, the AVX2 store called out of line: 6 rounds.
#[test]
fn the_out_of_line_store_sentence_matches_its_probe() {
    let probe = lines("packed-avx2-probe-store-out-of-line-20261223.jsonl");
    let ratio = |product: &str| -> f64 {
        let of = |key: &str| -> f64 {
            let v: Vec<f64> = probe.iter().filter(|l| l["product"] == product).map(|l| f(&l[key])).collect();
            assert_eq!(v.len(), 6, "{product}: six rounds");
            median(v)
        };
        of("packed_median_ms") / of("mm_median_ms")
    };
    let (w4, square) = (ratio("W4 sgemm 65536x256x256"), ratio("square 1024x1024x1024"));
    let says = format!("W4's product took {w4:.2}× matrixmultiply's time, and the 1024³ product {square:.2}×");
    let flat = readme().split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(flat.contains(&says), "README should say {says:?}");
}

#[test]
fn the_packed_avx2_step_rows_match_their_ab_runs() {
    let (readme, runs) = (readme(), lines("packed-avx2-step-ab-20261223.jsonl"));
    assert!(runs[0]["meta"]["machine"].as_str().unwrap().contains("Zen 3"), "the file says its machine");
    let runs = &runs[1..];
    for (kernel, workload, label) in [
        ("Packed", "disc", "W3 disc"),
        ("Packed", "nerf-coarse", "W1 nerf-coarse"),
        ("Packed", "fit-paper", "`paper` fit step"),
        ("FinishedStores", "fit-paper", "`paper` fit step"),
    ] {
        let of: Vec<&Value> = runs.iter().filter(|l| l["kernel"] == kernel && l["workload"] == workload).collect();
        assert_eq!(of.len(), 2, "{kernel} {workload}: two rounds");
        assert!(of.iter().all(|l| l["first3_losses"] == of[0]["first3_losses"]), "{kernel} {workload}: deterministic");
        let (on, off) = (
            median(of.iter().map(|l| f(&l["on_median_ms"])).collect()),
            median(of.iter().map(|l| f(&l["off_median_ms"])).collect()),
        );
        let row = format!("| {label} | `{kernel}` | {off:.1} ms | {on:.1} ms | {:.2} |", on / off);
        assert!(readme.contains(&row), "README should have the step row {row:?}");
        if (kernel, workload) == ("Packed", "fit-paper") {
            let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
            let says = format!("takes {on:.1} ms with our packed products");
            assert!(flat.contains(&says), "README should say {says:?}");
            assert!(on > 6000.0, "the ≤ 6 s target is reported as not met");
            let says = format!("**not met** on this CPU: {:.2}× the target", on / 6000.0);
            assert!(flat.contains(&says), "README should say {says:?}");
            paper_profile_says(&flat, on);
        }
    }
}

#[test]
fn the_packed_avx2_peer_table_matches_its_raw_lines() {
    super::readme_numbers::assert_peer_rows(
        &readme(),
        "docs/bench/peers-packed-avx2-20261223.jsonl",
        &[("disc", "W3 disc"), ("sgemm", "W4 sgemm")],
    );
}

/// The `paper` step's profile, and what its shares mean at `step_ms` a step.
fn paper_profile_says(flat: &str, step_ms: f64) {
    let perf: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("docs/bench/perf-paper-avx2-20261223.json")).unwrap(),
    )
    .unwrap();
    let share = |symbols: &[&str]| -> f64 {
        let top = perf["top"].as_array().unwrap();
        top.iter().filter(|t| symbols.contains(&t["symbol"].as_str().unwrap())).map(|t| f(&t["percent"])).sum()
    };
    let packed_tile = share(&["autodiff::gemm_thin::packed_avx2::tile"]);
    let thin = share(&["autodiff::gemm_thin::avx2::tile"]);
    let (pa, pb) =
        (share(&["autodiff::gemm_thin::packed_avx2::pack_a"]), share(&["autodiff::gemm_thin::packed_avx2::pack_b"]));
    let block = share(&["<autodiff::gemm_thin::packed_avx2::Avx2 as autodiff::gemm_thin::packed::Kernel>::block"]);
    let pages = share(&["clear_page_erms"]);
    let passes = share(&["autodiff::ops::linear::mask", "autodiff::ops::linear::column_sums"]);
    let tile_s = packed_tile / 100.0 * step_ms / 1e3;
    for says in [
        format!("packed tile takes {packed_tile:.2} % of the samples and the thin tiles {thin:.2} %"),
        format!("Packing takes {:.2} % (A {pa:.2} %, B {pb:.2} %, the block loop {block:.2} %)", pa + pb + block),
        format!(
            "(`clear_page_erms`) take {pages:.2} %, and the wide layers' backward mask and column sums {passes:.2} %"
        ),
        format!("At {step_ms:.1} ms a step, the packed tile alone is {tile_s:.2} s"),
        format!(
            "would leave {:.2} s for everything else, which takes {:.2} s now",
            6.0 - tile_s,
            step_ms / 1e3 - tile_s
        ),
    ] {
        assert!(flat.contains(&says), "README should say {says:?}");
    }
}

fn json(file: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(root().join("docs/bench").join(file)).unwrap()).unwrap()
}

/// The paper step's page faults with 2 and 4 timed steps, and the look-ahead
/// that was tried and dropped, as their files have them.
#[test]
fn the_page_faults_and_the_dropped_look_ahead_match_their_files() {
    let flat = readme().split_whitespace().collect::<Vec<_>>().join(" ");
    let faults = json("paper-step-page-faults-20261223.json");
    let runs = faults["runs"].as_array().unwrap();
    let (few, more) = (f(&runs[0]["page_faults"]), f(&runs[1]["page_faults"]));
    let per_step = (more - few) / (f(&runs[1]["steps"]) - f(&runs[0]["steps"]));
    assert!(per_step < 100.0, "a steady step should map almost nothing new: {per_step} faults");
    let says = format!("took {few:.0} and {more:.0} page faults, {per_step:.0} a step");
    assert!(flat.contains(&says), "README should say {says:?}");

    let ahead = json("look-ahead-dropped-20261223.json");
    let perf = &ahead["paper_step_perf"];
    let (with, without) = (&perf["percent_with"], &perf["percent_without (docs/bench/perf-paper-avx2-20261223.json)"]);
    let (pa_with, block_with) = (f(&with["pack_a"]), f(&with["Kernel::block (holds the touches)"]));
    let (pa_without, block_without) = (f(&without["pack_a"]), f(&without["Kernel::block"]));
    assert!(pa_with < pa_without && pa_with + block_with >= pa_without + block_without, "the reading holds");
    let ab = &ahead["paper_step_ab"];
    let w4 = ahead["probe"]["next A block only"].as_array().unwrap()[0].as_array().unwrap()[3].as_f64().unwrap();
    let conv1: Vec<f64> = ahead["probe"]["next A and next B blocks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r[0].as_str().unwrap().contains("conv1"))
        .map(|r| f(&r[3]))
        .collect();
    let (lo, hi) = (conv1.iter().cloned().fold(f64::MAX, f64::min), conv1.iter().cloned().fold(0.0, f64::max));
    for says in [
        format!("`pack_a` fell from {pa_without:.2} % to {pa_with:.2} % of the samples"),
        format!("rose from {block_without:.2} % to {block_with:.2} %"),
        format!("({:.2} % without, {:.2} % with)", pa_without + block_without, pa_with + block_with),
        format!(
            "The step took {:.1} ms with it and {:.1} ms without",
            f(&ab["with_median_ms"]),
            f(&ab["without_median_ms"])
        ),
        format!("W4's product alone took {w4:.3}× as long"),
        format!("conv1 products {lo:.2}–{hi:.2}× slower"),
    ] {
        assert!(flat.contains(&says), "README should say {says:?}");
    }
}

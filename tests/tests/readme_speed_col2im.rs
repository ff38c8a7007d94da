//! The README's "col2im as a gather" section (2026-12-22) against its raw
//! lines: the three col2im calls, W3's step with and without the gather,
//! W3 against the peers, and the `fast` fit step on the same CPU.

use super::readme_numbers::{assert_peer_rows, median, root, run_values};
use super::readme_speed::min_max;
use serde_json::Value;

fn raw(file: &str) -> String {
    std::fs::read_to_string(root().join("docs/bench").join(file)).unwrap()
}

#[test]
fn the_col2im_section_matches_its_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let says = |text: String| assert!(flat.contains(&text), "README should say {text:?}");
    let has_row = |row: String| assert!(readme.contains(&row), "README should have the row {row:?}");
    let f = |v: &Value| v.as_f64().unwrap();
    let lines: Vec<Value> =
        raw("col2im-gather-20261222.jsonl").lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines[0]["meta"]["commit"], "46363b2", "the measured build");
    for (layer, label) in [
        ("c6 h32", "conv0's ∂x, 6 channels of 32 × 32"),
        ("c64 h16", "conv1's ∂x, 64 channels of 16 × 16"),
        ("c128 h8", "conv2's ∂x, 128 channels of 8 × 8"),
    ] {
        let runs: Vec<&Value> = lines.iter().filter(|r| r["col2im"] == layer).collect();
        assert_eq!(runs.len(), 3, "{layer}: 3 probe runs");
        let form = |key: &str| median(runs.iter().map(|r| f(&r[key])).collect());
        let (scatter, gather) = (form("scatter_median_ms"), form("gather_median_ms"));
        has_row(format!("| {label} | {scatter:.3} ms | {gather:.3} ms | {:.2} |", gather / scatter));
        assert!(gather < scatter, "{layer}: the gather is faster");
    }
    let steps: Vec<&Value> = lines.iter().filter(|r| r["kernel"] == "Col2imGather").collect();
    assert!(steps.iter().all(|r| r["first3_losses"] == steps[0]["first3_losses"]), "the same losses in every run");
    for (t, threads) in [(1, "one thread"), (2, "two threads")] {
        let at: Vec<&&Value> = steps.iter().filter(|r| r["threads"] == t && r["workload"] == "disc").collect();
        assert_eq!(at.len(), 3, "W3 at {t} threads: runs");
        let arm = |key: &str| median(at.iter().map(|r| f(&r[key])).collect());
        let (off, on) = (arm("off_median_ms"), arm("on_median_ms"));
        has_row(format!("| W3, {threads} | {off:.2} ms | {on:.2} ms | {:.2} |", on / off));
        assert!(at.iter().all(|r| f(&r["on_median_ms"]) < f(&r["off_median_ms"])), "W3 {t}t: every run");
    }
    // W3 against the peers: 6 passes, the best peer's median behind ours.
    let peers = "docs/bench/peers-w3-col2im-icelake-20261222.jsonl";
    assert_peer_rows(&readme, peers, &[("disc", "W3 disc")]);
    let one = |fw: (&str, &str)| run_values(peers, fw, "disc", 1, "median_ms");
    let (ours, jax) = (one(("svrf", "rust")), one(("jax", "jit")));
    assert_eq!(ours.len(), 6, "6 passes");
    let (lo, hi) = min_max(&ours);
    let mut fast_jax: Vec<f64> = jax.iter().copied().filter(|&v| v < lo).collect();
    fast_jax.sort_by(f64::total_cmp);
    assert_eq!(fast_jax.len(), 2, "two of JAX's passes beat all of ours");
    says(format!(
        "JAX ran at {:.1} and {:.1} ms, faster than any of ours ({lo:.1} to {hi:.1} ms)",
        fast_jax[0], fast_jax[1]
    ));
    says(format!("torch.compile's one-thread median was {:.1} ms", median(one(("torch", "compile")))));
    // The `fast` fit step.
    let fast: Value = serde_json::from_str(&raw("fast-step-icelake-20261222.json")).unwrap();
    let c = &fast["criterion"];
    says(format!("{:.3} ms ({:.3} to {:.3} ms)", f(&c["median_ms"]), f(&c["low_ms"]), f(&c["high_ms"])));
    says(format!("{:.2}× the ≤ 40 ms target", f(&c["median_ms"]) / 40.0));
    assert!(f(&c["median_ms"]) > 40.0, "the target is not met");
    let ab = fast["packed_ab"]["runs"].as_array().unwrap();
    let runs = |key: &str| format!("{:.2} and {:.2} ms", f(&ab[0][key]), f(&ab[1][key]));
    says(format!("were {} with the packed path, and {} without", runs("on_median_ms"), runs("off_median_ms")));
    for r in ab {
        let ratio = f(&r["on_median_ms"]) / f(&r["off_median_ms"]);
        assert!((0.97..1.03).contains(&ratio), "the packed path does not move the fast step ({ratio:.3})");
    }
    let share = |op: &str| {
        let rows = fast["op_profile"]["rows"].as_array().unwrap();
        f(&rows.iter().find(|r| r["op"] == op).unwrap()["share_percent"])
    };
    says(format!("the trunk (`mlp`) takes {:.1} % of the op time", share("mlp")));
    says(format!(
        "the two `linear` layers {:.1} % and the positional encoding {:.1} %",
        share("linear"),
        share("positional_encoding")
    ));
}

#[test]
fn the_col2im_sections_profiles_and_w2_match_their_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let says = |text: String| assert!(flat.contains(&text), "README should say {text:?}");
    let f = |v: &Value| v.as_f64().unwrap();
    let perf: Value = serde_json::from_str(&raw("perf-col2im-fast-icelake-20261222.json")).unwrap();
    let share = |run: &str, symbol: &str| {
        let rows = perf[run]["top_self"].as_array().unwrap();
        f(&rows.iter().find(|r| r["symbol"] == symbol).unwrap_or_else(|| panic!("{symbol} in {run}"))["self_percent"])
    };
    let w3 = |s: &str| share("w3_one_thread", s);
    says(format!(
        "the packed tile {:.2} % of the samples, `pack_a` {:.2} %, `memmove` {:.2} %, col2im's `gather_sum` {:.2} % and `pack_b` {:.2} %",
        w3("autodiff::gemm_thin::packed::tile"),
        w3("autodiff::gemm_thin::packed::pack_a"),
        w3("__memmove_evex_unaligned_erms"),
        w3("autodiff::ops::conv_gather::gather_sum"),
        w3("autodiff::gemm_thin::packed::pack_b"),
    ));
    assert!(w3("autodiff::ops::conv_gather::gather_sum") < 11.45, "col2im's share fell");
    let fast = |s: &str| share("fast_fit_two_threads", s);
    says(format!("the thin path's tile takes {:.2} % of the samples", fast("autodiff::gemm_thin::avx512::tile")));
    says(format!(
        "`gemm_thin::blocked` takes {:.2} % and the encoding {:.2} %",
        fast("autodiff::gemm_thin::blocked"),
        fast("autodiff::ops::encoding::encode::{{closure}}")
    ));
    let hot = perf["fast_fit_two_threads"]["hot_tile"].as_str().unwrap();
    assert!(hot.contains("8387 of the 8772"), "{hot}");
    says("Of those, 8387 in 8772 fall in its 4-row × 64-column form".into());
    let probe: Value = serde_json::from_str(&raw("fast-step-icelake-20261222.json")).unwrap();
    let rates: Vec<f64> =
        probe["thin_gemm_probe"]["rows"].as_array().unwrap().iter().map(|r| f(&r["thin_gflops"])).collect();
    let (lo, hi) = min_max(&rates);
    says(format!("runs them at {lo:.1} to {hi:.1} GFLOP/s on one thread over 65,536 rows"));
    // W2 on this CPU.
    let w2 = "docs/bench/peers-w2-icelake-20261222.jsonl";
    assert_peer_rows(&readme, w2, &[("nerf-tiny", "W2 nerf-tiny")]);
    let spread = |t: u64| min_max(&run_values(w2, ("svrf", "rust"), "nerf-tiny", t, "median_ms"));
    let ((a, b), (c, d)) = (spread(1), spread(2));
    says(format!("Our passes spread from {a:.1} to {b:.1} ms on one thread, and from {c:.1} to {d:.1} ms on two"));
}

#[test]
fn the_vector_copies_paragraph_matches_its_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let says = |text: String| assert!(flat.contains(&text), "README should say {text:?}");
    let f = |v: &Value| v.as_f64().unwrap();
    let perf: Value = serde_json::from_str(&raw("perf-col2im-fast-icelake-20261222.json")).unwrap();
    let memmove = |run: &str| {
        let rows = perf[run]["top_self"].as_array().unwrap();
        f(&rows.iter().find(|r| r["symbol"] == "__memmove_evex_unaligned_erms").unwrap()["self_percent"])
    };
    let (before, after) = (memmove("w3_one_thread"), memmove("w3_one_thread_vector_copies"));
    says(format!("`memmove` fell to {after:.2} % of the samples"));
    assert!(after < before / 2.0, "memmove {before} → {after}");
    let rows: Vec<Value> =
        raw("pack-copies-ab-20261222.jsonl").lines().skip(1).map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(rows.iter().all(|r| r["first3_losses"] == rows[0]["first3_losses"]), "the same losses in every run");
    for (t, threads) in [(1, "one thread"), (2, "two threads")] {
        let of = |b: &str| {
            let v: Vec<f64> =
                rows.iter().filter(|r| r["threads"] == t && r["build"] == b).map(|r| f(&r["median_ms"])).collect();
            assert_eq!(v.len(), 6, "{b} at {t} threads: rounds");
            v
        };
        let (old, new) = (of("w_head"), of("w_pack"));
        let (o, n) = (median(old.clone()), median(new.clone()));
        assert!(readme.contains(&format!("| W3, {threads} | {o:.2} ms | {n:.2} ms | {:.2} |", n / o)), "W3 {t}t row");
        assert!(n < o, "W3 {t}t: the vector copies are faster");
        if t == 1 {
            let all: Vec<f64> = old.iter().chain(&new).copied().collect();
            let (lo, hi) = min_max(&all);
            says(format!("The runs spread widely on one thread ({lo:.1} to {hi:.1} ms)"));
            let slower = old.iter().zip(&new).filter(|(o, n)| n > o).count();
            assert_eq!(slower, 1, "one round of six with the old build faster");
        }
    }
    assert_peer_rows(&readme, "docs/bench/peers-w3-copies-icelake-20261222.jsonl", &[("disc", "W3 disc")]);
}

//! The README's "Our own packed products" section (2026-12-22) against its
//! raw lines: the FMA peak, the products one by one, the steps with and
//! without the packed path, and W3 against the peers.

use super::readme_numbers::{assert_peer_rows, median, root, run_values};
use super::readme_speed::min_max;

fn lines(file: &str) -> Vec<serde_json::Value> {
    let raw = std::fs::read_to_string(root().join("docs/bench").join(file)).unwrap();
    raw.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn the_packed_products_section_matches_its_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let says = |text: String| assert!(flat.contains(&text), "README should say {text:?}");
    let has_row = |row: String| assert!(readme.contains(&row), "README should have the row {row:?}");
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let peak = &lines("fma-peak-icelake-20261222.jsonl")[0];
    let rates = |isa: &str| median(peak[isa].as_array().unwrap().iter().map(f).collect());
    let (wide, narrow) = (rates("avx512_gflops"), rates("avx2_gflops"));
    says(format!("ran at {wide:.0} GFLOP/s on one thread with AVX-512 and {narrow:.0} with AVX2"));
    assert!(wide > 1.6 * narrow, "two 512-bit FMA units: AVX-512 at about twice AVX2's rate");
    let builds = lines("packed-builds-ab-20261222.jsonl");
    let old: Vec<f64> = builds
        .iter()
        .filter(|r| r["build"] == "old" && r["workload"] == "disc" && r["threads"] == 1)
        .map(|r| f(&r["median_ms"]))
        .collect();
    assert_eq!(old.len(), 4, "4 runs of the old build's W3 on one thread");
    let (lo, hi) = min_max(&old);
    says(format!("ee2df3c's W3 step on one thread took from {lo:.1} to {hi:.1} ms from run to run"));
    // The products, one thread, fastest of the interleaved calls.
    let probe = lines("packed-probe-icelake-20261222.jsonl");
    let (lo, hi) = min_max(&probe.iter().map(|p| f(&p["mm_gflops"])).collect::<Vec<_>>());
    says(format!("matrixmultiply's products ran at {lo:.1} to {hi:.1} GFLOP/s on one thread"));
    assert!(hi / wide < 0.4, "a third of the peak at most");
    let w3: Vec<f64> = probe
        .iter()
        .filter(|p| p["product"].as_str().unwrap().starts_with("W3"))
        .map(|p| f(&p["packed_gflops"]))
        .collect();
    let (lo, hi) = min_max(&w3);
    says(format!("W3's packed products run at {:.0}–{:.0} % of the FMA peak", 100.0 * lo / wide, 100.0 * hi / wide));
    let w4 = probe.iter().find(|p| p["product"].as_str().unwrap().starts_with("W4")).unwrap();
    says(format!("ran it in {:.3} ms", f(&w4["thin_min_ms"])));
    assert!(f(&w4["thin_min_ms"]) < f(&w4["packed_min_ms"]), "the wide path is faster on W4");
    for p in &probe {
        assert_eq!(p["same_bits"], true, "{}: the packed path gives matrixmultiply's bits", p["product"]);
        let (mm, packed) = (f(&p["mm_min_ms"]), f(&p["packed_min_ms"]));
        let name = p["product"].as_str().unwrap();
        has_row(format!("| {name} | {mm:.3} ms | {packed:.3} ms | {:.2} |", packed / mm));
    }
    // The packing by register transposes: the profiles and the alternated builds.
    let perf: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("docs/bench/w3-perf-packing-20261222.json")).unwrap(),
    )
    .unwrap();
    let share = |build: &str, symbol: &str| {
        let rows = perf["builds"][build]["top_self"].as_array().unwrap();
        f(&rows.iter().find(|r| r["symbol"] == symbol).unwrap_or_else(|| panic!("{symbol} at {build}"))["self_percent"])
    };
    let loops = share("fc833c3", "autodiff::gemm_thin::packed::loops");
    says(format!("(inlined into `packed::loops`) {loops:.2} % of the samples"));
    let (pa, pb) = (
        share("transposes", "autodiff::gemm_thin::packed::pack_a"),
        share("transposes", "autodiff::gemm_thin::packed::pack_b"),
    );
    says(format!("Afterwards `pack_a` took {pa:.2} % and `pack_b` {pb:.2} %."));
    assert!(pa + pb < loops, "the packing's share fell");
    let fp = perf["builds"]["transposes_frame_pointers"]["top_self"].as_array().unwrap();
    let (col2im, im2col) = (f(&fp[0]["self_percent"]), f(&fp[1]["self_percent"]));
    says(format!("col2im's scatter-add took {col2im:.2} % of W3's one-thread samples"));
    says(format!("and im2col's gather {im2col:.2} %"));
    let tr = lines("packed-transposes-ab-20261222.jsonl");
    assert!(tr.iter().all(|r| r["first3_losses"] == tr[0]["first3_losses"]), "the same losses in every run");
    for (t, threads) in [(1, "one thread"), (2, "two threads")] {
        let of = |b: &str| {
            let v: Vec<f64> =
                tr.iter().filter(|r| r["threads"] == t && r["build"] == b).map(|r| f(&r["median_ms"])).collect();
            assert_eq!(v.len(), 6, "{b} at {t} threads: rounds");
            median(v)
        };
        let (o, n) = (of("fc8"), of("tr"));
        has_row(format!("| W3, {threads} | {o:.2} ms | {n:.2} ms | {:.2} |", n / o));
        assert!(n < o, "W3 {t}t: the transposes are faster");
    }
    // The steps, both arms in one run, step by step.
    let steps = lines("packed-step-ab-20261222.jsonl");
    for (w, label, rounds) in [("disc", "W3", 3), ("nerf-coarse", "W1", 1)] {
        let runs: Vec<&serde_json::Value> = steps.iter().filter(|r| r["workload"] == w).collect();
        assert!(runs.iter().all(|r| r["first3_losses"] == runs[0]["first3_losses"]), "{label}: the same losses");
        for (t, threads) in [(1, "one thread"), (2, "two threads")] {
            let at: Vec<&&serde_json::Value> = runs.iter().filter(|r| r["threads"] == t).collect();
            assert_eq!(at.len(), rounds, "{label} at {t} threads: rounds");
            let arm = |key: &str| median(at.iter().map(|r| f(&r[key])).collect());
            let (mm, packed) = (arm("mm_median_ms"), arm("packed_median_ms"));
            has_row(format!("| {label}, {threads} | {mm:.1} ms | {packed:.1} ms | {:.2} |", packed / mm));
            if w == "disc" {
                assert!(at.iter().all(|r| f(&r["packed_median_ms"]) < f(&r["mm_median_ms"])), "W3 {t}t: every round");
            }
        }
    }
    let peers = "docs/bench/peers-w3-packed-icelake-20261222.jsonl";
    assert_peer_rows(&readme, peers, &[("disc", "W3 disc")]);
    let passes = |fw: (&str, &str)| run_values(peers, fw, "disc", 1, "median_ms");
    let ((j0, j1), (s0, s1)) = (min_max(&passes(("jax", "jit"))), min_max(&passes(("svrf", "rust"))));
    says(format!("JAX's passes spread from {j0:.1} to {j1:.1} ms, and ours from {s0:.1} to {s1:.1} ms"));
    assert_peer_rows(&readme, "docs/bench/peers-w3-transposes-icelake-20261222.jsonl", &[("disc", "W3 disc")]);
    let ours = median(passes(("svrf", "rust")));
    let last = |fw: (&str, &str)| {
        median(run_values("docs/bench/peers-w3-transposes-icelake-20261222.jsonl", fw, "disc", 1, "median_ms"))
    };
    for torch in [("torch", "eager"), ("torch", "compile")] {
        assert!(median(passes(torch)) > ours, "{torch:?} behind us on one thread at fc833c3");
        assert!(last(torch) < last(("svrf", "rust")), "{torch:?} ahead of us on one thread at the final build");
    }
}

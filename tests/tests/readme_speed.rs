//! The README's speed sections of 2026-12-19 against their raw lines and
//! result files.

use super::readme_numbers::{assert_peer_rows, median, result, root};

/// The raw lines of a docs/bench JSONL file.
fn bench_lines(file: &str) -> Vec<serde_json::Value> {
    let raw = std::fs::read_to_string(root().join("docs/bench").join(file)).unwrap();
    raw.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// "No serial copies on the calling thread": the per-thread profile shares
/// (serial-copies-20261219.json), the alternated before/after runs
/// (docs/bench/serial-copies-ab-20261219.jsonl) and the peer rows after it.
#[test]
fn the_serial_copies_section_matches_its_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.replace('\n', " ");
    let r = result("serial-copies-20261219.json");
    let share = |w: &str, when: &str| r["calling_thread_share_of_samples"][w][when].as_f64().unwrap();
    for text in [
        format!("{:.1} % of W2's samples and {:.1} % of W3's", share("nerf-tiny", "before"), share("disc", "before")),
        format!("fell to {:.1} % (W2) and {:.1} % (W3)", share("nerf-tiny", "after"), share("disc", "after")),
    ] {
        assert!(flat.contains(&text), "README should say {text:?}");
    }
    let raw = std::fs::read_to_string(root().join("docs/bench/serial-copies-ab-20261219.jsonl")).unwrap();
    let rows: Vec<serde_json::Value> = raw.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    for (workload, label) in [("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")] {
        for threads in [1u64, 2] {
            let of = |build: &str| -> Vec<f64> {
                rows.iter()
                    .filter(|r| r["workload"] == workload && r["threads"] == threads && r["build"] == build)
                    .map(|r| r["median_ms"].as_f64().unwrap())
                    .collect()
            };
            let (before, after) = (of("before"), of("after"));
            assert_eq!(before.len(), 5, "{workload} at {threads}: five rounds");
            let (b, a) = (median(before), median(after));
            let row = format!("| {label} | {threads} | {b:.1} ms | {a:.1} ms | {:.2} |", a / b);
            assert!(readme.contains(&row), "README row {row:?}");
        }
    }
    // Two threads against one, and the paper step.
    let two = &r["two_threads_against_one"];
    let k = |t: &str, part: &str| two[t][part].as_f64().unwrap() / 1000.0;
    let text = format!(
        "kernel's samples grow from {:.1} k to {:.1} k and packing's from {:.1} k to {:.1} k",
        k("samples_one_thread", "gemm_kernel"),
        k("samples_two_threads", "gemm_kernel"),
        k("samples_one_thread", "packing"),
        k("samples_two_threads", "packing")
    );
    assert!(flat.contains(&text), "README should say {text:?}");
    let w4 = &two["w4_sgemm_median_ms_one_run"];
    let text = format!(
        "W4's large product still scales {:.2}×",
        w4["one_thread"].as_f64().unwrap() / w4["two_threads"].as_f64().unwrap()
    );
    assert!(flat.contains(&text), "README should say {text:?}");
    let raw = std::fs::read_to_string(root().join("docs/bench/paper-step-ab-20261219.jsonl")).unwrap();
    let fits: Vec<serde_json::Value> = raw.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let step = |build: &str| {
        let of: Vec<&serde_json::Value> = fits.iter().filter(|r| r["build"] == build).collect();
        assert!(of.iter().all(|r| r["last_loss"] == fits[0]["last_loss"]), "the same losses");
        median(of.iter().map(|r| r["fit_seconds"].as_f64().unwrap() / r["steps"].as_f64().unwrap()).collect())
    };
    let (b, a) = (step("before"), step("after"));
    let text = format!("**{b:.1} s → {a:.1} s a step ({:.2})**", a / b);
    assert!(flat.contains(&text), "README should say {text:?}");
    assert!(flat.contains(&format!("not met, by {:.1} s.", a - 6.0)), "the paper step's gap");
    assert_peer_rows(
        &readme,
        "docs/bench/peers-w2-w3-avx512-20261219.jsonl",
        &[("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")],
    );
}

/// "The heap kept whole, and thin products in row chunks": the fault
/// counts (heap-trim-20261219.json), the thin kernel's interleaved rounds
/// (thin-chunks-ab-20261219.jsonl, thin-256-20261219.jsonl) and the three
/// builds' steps (paper-balanced-steps-ab-20261219.jsonl), and W1's peer
/// rows after them (peers-w1-avx512-20261219.jsonl).
#[test]
fn the_heap_and_thin_chunks_section_matches_its_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.replace('\n', " ").replace("   ", " ").replace("  ", " ");
    let r = result("heap-trim-20261219.json");
    let faults = r["minor_faults"]["before"]["per_extra_step"].as_u64().unwrap();
    let shrink = r["brk_trace"]["largest_shrinks_mib"][0].as_u64().unwrap();
    let share = |k: &str| r["perf"][k].as_f64().unwrap();
    for text in [
        format!("{faults} minor faults a step"),
        format!("the heap shrank by {shrink} MiB"),
        format!("a step adds {} fault", r["minor_faults"]["after"]["per_extra_step"]),
        format!("at {:.1} % of the samples", share("clear_page_erms_share_percent")),
        format!("packing took {:.1} % of the step's samples", share("packing_share_percent")),
        {
            let gib = |when: &str| r["peak_rss_kb"][when].as_f64().unwrap() / (1024.0 * 1024.0);
            assert_eq!(format!("{:.1}", gib("before")), format!("{:.1}", gib("after")), "the same peak");
            format!("Peak memory does not change ({:.1} GiB for both)", gib("after"))
        },
    ] {
        assert!(flat.contains(&text), "README should say {text:?}");
    }
    let lines = bench_lines;
    let thin = lines("thin-chunks-ab-20261219.jsonl");
    let of = |layer: &str, product: &str, build: &str, field: &str| -> f64 {
        let v: Vec<f64> = thin
            .iter()
            .filter(|r| r["layer"] == layer && r["product"] == product && r["build"] == build)
            .map(|r| r[field].as_f64().unwrap())
            .collect();
        assert_eq!(v.len(), 3, "{layer} {product} {build}: three rounds");
        median(v)
    };
    for layer in ["64x64", "128x128", "283x128", "256x64"] {
        let (k, n) = layer.split_once('x').unwrap();
        for (product, width) in [("x·W", n), ("∂z·Wᵀ", k), ("xᵀ·∂z", n)] {
            let row_start = format!("| {k} → {n} | `{product}` |");
            if width.parse::<usize>().unwrap() > 128 {
                assert!(!readme.contains(&row_start), "{row_start}: the thin path does not take B {width} wide");
                continue;
            }
            let (b, a) = (of(layer, product, "before", "thin_ms"), of(layer, product, "after", "thin_ms"));
            let mm = of(layer, product, "after", "matrixmultiply_ms");
            let row = format!("{row_start} {b:.2} ms | {a:.2} ms | {:.2} | {:.2} |", a / b, a / mm);
            assert!(readme.contains(&row), "README row {row:?}");
        }
    }
    let wide = lines("thin-256-20261219.jsonl");
    let ratios: Vec<f64> =
        wide.iter().map(|r| r["thin_ms"].as_f64().unwrap() / r["matrixmultiply_ms"].as_f64().unwrap()).collect();
    let (lo, hi) = ratios.iter().fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
    let text = format!("the thin kernel took {lo:.2}–{hi:.2}× matrixmultiply's time");
    assert!(flat.contains(&text), "README should say {text:?}");
    let steps = lines("paper-balanced-steps-ab-20261219.jsonl");
    let step = |preset: &str, build: &str| -> f64 {
        let of: Vec<&serde_json::Value> =
            steps.iter().filter(|r| r["preset"] == preset && r["build"] == build).collect();
        assert_eq!(of.len(), 3, "{preset} {build}: three rounds");
        let first = steps.iter().find(|r| r["preset"] == preset).unwrap();
        assert!(of.iter().all(|r| r["last_loss"] == first["last_loss"]), "{preset}: the same losses in every build");
        median(of.iter().map(|r| r["fit_seconds"].as_f64().unwrap() / r["steps"].as_f64().unwrap()).collect())
    };
    let faults = |preset: &str, build: &str| -> u64 {
        let v = steps.iter().filter(|r| r["preset"] == preset && r["build"] == build);
        median(v.map(|r| r["minor_faults"].as_f64().unwrap()).collect()) as u64
    };
    for (preset, n, unit) in [("paper", 6, "s"), ("balanced", 100, "ms")] {
        let (b, t, f) = (step(preset, "before"), step(preset, "after"), step(preset, "final"));
        let cell = |x: f64| if unit == "s" { format!("{x:.2} s") } else { format!("{:.1} ms", x * 1e3) };
        let row = format!(
            "| `{preset}`, {n} | {} | {} | {} | {:.2} | {} → {} |",
            cell(b),
            cell(t),
            cell(f),
            f / b,
            faults(preset, "before"),
            faults(preset, "final")
        );
        assert!(readme.contains(&row), "README row {row:?}");
    }
    let gap = step("paper", "final") - 6.0;
    assert!(flat.contains(&format!("misses by {gap:.2} s")), "the paper step's gap");
    let bal = step("balanced", "final") / step("balanced", "before");
    assert!(flat.contains(&format!("moved {bal:.2}×")), "balanced's ratio");
    assert_peer_rows(&readme, "docs/bench/peers-w1-avx512-20261219.jsonl", &[("nerf-coarse", "W1 nerf-coarse")]);
}

/// "The trunk as one node" (2026-12-20): the alternated runs in
/// docs/bench/mlp-fused-*-20261220.jsonl and prefetch-thin-probe-20261220.jsonl,
/// and the profile shares and row counts of mlp-fused-20261220.json.
#[test]
fn the_trunk_section_matches_its_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.replace('\n', " ").replace("   ", " ").replace("  ", " ");
    let says = |text: String| assert!(flat.contains(&text), "README should say {text:?}");
    let lines = bench_lines;
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    // Medians of per-build values, with the expected number of rounds.
    let per_build = |rows: &[serde_json::Value], rounds: usize, value: &dyn Fn(&serde_json::Value) -> f64| {
        ["old", "new"].map(|b| {
            let v: Vec<f64> = rows.iter().filter(|r| r["build"] == b).map(value).collect();
            assert_eq!(v.len(), rounds, "{b}: rounds");
            median(v)
        })
    };
    let adv = lines("mlp-fused-adv-ab-20261220.jsonl");
    assert!(adv.iter().all(|r| r["g_loss"] == adv[0]["g_loss"]), "the same G losses in every run");
    for (label, key) in [
        ("whole step", "step_s"),
        ("G forward", "g_forward_s"),
        ("G backward", "g_backward_s"),
        ("D steps", "d_steps_s"),
    ] {
        let run_median = |r: &serde_json::Value| median(r[key].as_array().unwrap()[1..].iter().map(f).collect());
        let [o, n] = per_build(&adv, 5, &run_median);
        assert!(readme.contains(&format!("| {label} | {o:.3} s | {n:.3} s | {:.2} |", n / o)), "row {label}");
    }
    let [o, n] = per_build(&lines("mlp-fused-criterion-20261220.jsonl"), 2, &|r| f(&r["criterion_median_s"]));
    assert!(readme.contains(&format!("| criterion median | {o:.3} s | {n:.3} s | {:.2} |", n / o)), "criterion row");
    says(format!("met on this host, by {:.0} %**: {n:.3} s, against {o:.3} s", (1.0 - n) * 100.0));
    assert!(n <= 1.0, "the target the README calls met");
    says(format!("AVX-512 VM, the criterion median is {n:.3} s (see \"The trunk as one node\")"));
    says(format!("this change is the last {:.0} %", (1.0 - n / o) * 100.0));
    let probe = lines("prefetch-thin-probe-20261220.jsonl");
    let thin = |product: &str| {
        let rows: Vec<serde_json::Value> = probe.iter().filter(|r| r["product"] == product).cloned().collect();
        per_build(&rows, 3, &|r| f(&r["thin_ms"]))
    };
    let [o, n] = thin("xᵀ·∂z (∂W)");
    says(format!("{o:.2} → {n:.2} ms ({:.2})", n / o));
    let [o, n] = thin("x·W");
    says(format!("the untouched `x·W` moved {:.2}×", n / o));
    let [o, n] = per_build(&lines("mlp-fused-fast-fit-20261220.jsonl"), 3, &|r| f(&r["fit_seconds"]) / f(&r["steps"]));
    says(format!("{:.1} → {:.1} ms a step over 150 steps", o * 1e3, n * 1e3));
    says(format!("still missed, by {:.1} ms on this host", n * 1e3 - 40.0));
    let w2 = lines("mlp-fused-w2-20261220.jsonl");
    assert!(w2.iter().all(|r| r["first3_losses"] == w2[0]["first3_losses"]), "W2's losses in every run");
    let ratio = |t: u64| {
        let rows: Vec<serde_json::Value> = w2.iter().filter(|r| r["threads"] == t).cloned().collect();
        let [o, n] = per_build(&rows, 3, &|r| f(&r["median_ms"]));
        n / o
    };
    says(format!("moved {:.2} on one thread and {:.2} on two", ratio(1), ratio(2)));
    let r = result("mlp-fused-20261220.json");
    let share = |build: &str, key: &str| f(&r["perf_adversarial_step_share_percent"][build][key]);
    says(format!(
        "put {:.2} % of the samples in the dense layer's backward mask pass",
        share("old", "linear::mask_sums_and_input_grad closure (mask pass over dz and y)")
    ));
    says(format!("tiles take {:.2} %", share("new", "gemm_thin::avx512::tile")));
    says(format!("prefetch loop {:.2} %", share("new", "gemm_thin::blocked (its prefetch loop)")));
    let rows = |k: &str| r["rows"][k].as_u64().unwrap();
    assert_eq!(rows("adversarial_step"), 17 * 1024 * 64);
    says(format!("the step pushes {} rows through the field", rows("adversarial_step")));
    says(format!("each 64-wide activation is {:.0} MB", rows("adversarial_step") as f64 * 256.0 / 1e6));
    says(format!(
        "It has {} rows, so an activation is {:.1} MB",
        rows("fast_fit_step"),
        rows("fast_fit_step") as f64 * 256.0 / 1e6
    ));
    says(format!("**W2** ({} rows", rows("w2_step")));
}

/// "W2 and W3 against the peers again, at 7ba0fa5": the table from its raw lines.
#[test]
fn the_peer_rows_of_2026_12_20_match_their_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert_peer_rows(
        &readme,
        "docs/bench/peers-w2-w3-avx512-20261220.jsonl",
        &[("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")],
    );
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let lines = bench_lines;
    let gflops = |rows: f64, k: f64, n: f64, ms: &serde_json::Value| 2.0 * rows * k * n / (ms.as_f64().unwrap() * 1e6);
    let wide: Vec<f64> = lines("thin-256-20261219.jsonl")
        .iter()
        .filter(|r| r["layer"] == "256x256")
        .map(|r| gflops(r["rows"].as_f64().unwrap(), 256.0, 256.0, &r["matrixmultiply_ms"]))
        .collect();
    let (lo, hi) = wide.iter().fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
    let text = format!("the 256 × 256 products at {lo:.0}–{hi:.0} GFLOP/s");
    assert!(flat.contains(&text), "README should say {text:?}");
    let best = lines("prefetch-thin-probe-20261220.jsonl")
        .iter()
        .filter(|r| r["product"] == "∂z·Wᵀ")
        .map(|r| gflops(65536.0, 64.0, 64.0, &r["thin_ms"]))
        .fold(f64::MIN, f64::max);
    let text = format!("reached up to {best:.0} GFLOP/s on the 64-wide `∂z·Wᵀ`");
    assert!(flat.contains(&text), "README should say {text:?}");
}

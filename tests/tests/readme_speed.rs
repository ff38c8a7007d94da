//! The README's speed sections of 2026-12-19 against their raw lines and
//! result files.

use super::readme_numbers::{assert_peer_rows, median, result, root};

/// The raw lines of a docs/bench JSONL file.
pub(super) fn bench_lines(file: &str) -> Vec<serde_json::Value> {
    let raw = std::fs::read_to_string(root().join("docs/bench").join(file)).unwrap();
    raw.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// Medians of the "old" and "new" builds' values, with the expected number of rounds each.
pub(super) fn per_build(
    rows: &[serde_json::Value],
    rounds: usize,
    value: &dyn Fn(&serde_json::Value) -> f64,
) -> [f64; 2] {
    ["old", "new"].map(|b| {
        let v: Vec<f64> = rows.iter().filter(|r| r["build"] == b).map(value).collect();
        assert_eq!(v.len(), rounds, "{b}: rounds");
        median(v)
    })
}

/// The smallest and largest of some values.
pub(crate) fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)))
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
    let (lo, hi) = min_max(&ratios);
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
    let (lo, hi) = min_max(&wide);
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

/// "A wide path for the 256-wide layers": the probe table, the step table and
/// every number of the text, from their files.
#[test]
fn the_wide_path_section_matches_its_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let says = |text: String| assert!(flat.contains(&text), "README should say {text:?}");
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let probe = bench_lines("wide-probe-20261220.jsonl");
    // Median over the rounds of one build's key for one layer and product.
    let cell = |build: &str, layer: &str, product: &str, key: &str| {
        let v: Vec<f64> = probe
            .iter()
            .filter(|r| r["build"] == build && r["layer"] == layer && r["product"] == product)
            .map(|r| f(&r[key]))
            .collect();
        assert_eq!(v.len(), 3, "{build} {layer} {product}: rounds");
        median(v)
    };
    let gflops = |k: f64, ms: f64| 2.0 * 32768.0 * k * 256.0 / (ms * 1e6);
    let mut rates = vec![];
    for (layer, k) in [("256x256", 256.0), ("283x256", 283.0)] {
        for product in ["x·W", "∂z·Wᵀ"] {
            let (mm, ours) = (cell("new", layer, product, "matrixmultiply_ms"), cell("new", layer, product, "ours_ms"));
            let name = format!("{} → 256", &layer[..3]);
            let row = format!("| {name} | `{product}` | {mm:.2} ms | {ours:.2} ms | {:.2} |", ours / mm);
            assert!(readme.contains(&row), "README should have the row {row:?}");
            assert!(ours < mm, "{row}: the path is taken only where it is faster");
            rates.push(gflops(k, ours));
        }
    }
    let (lo, hi) = min_max(&rates);
    says(format!("The wide path reaches {lo:.0}–{hi:.0} GFLOP/s on one thread"));
    says(format!("reached only {:.0}.", gflops(256.0, cell("old", "256x256", "x·W", "ours_ms"))));
    let dw = cell("new", "256x256", "xᵀ·∂z", "ours_ms") / cell("new", "256x256", "xᵀ·∂z", "matrixmultiply_ms");
    says(format!("the 256-wide ∂W took {dw:.1} times as long"));
    let conv = bench_lines("conv-wide-probe-20261220.jsonl");
    let fwd: Vec<f64> = conv
        .iter()
        .filter(|r| r["threads"] == 1)
        .map(|r| f(&r["ms_summed_over_the_three_convs"]["forward W·cols"]))
        .collect();
    says(format!("W3's forward products went {:.2} → {:.2} ms on one thread", fwd[0], fwd[1]));
    // The steps: the same losses in every run, and each row from its runs.
    let w1 = bench_lines("wide-w1-ab-20261220.jsonl");
    assert!(w1.iter().all(|r| r["first3_losses"] == w1[0]["first3_losses"]), "W1's losses in every run");
    for (t, label) in [(1, "W1, one thread"), (2, "W1, two threads")] {
        let rows: Vec<serde_json::Value> = w1.iter().filter(|r| r["threads"] == t).cloned().collect();
        let [o, n] = per_build(&rows, 3, &|r| f(&r["median_ms"]));
        let row = format!("| {label} | {o:.1} ms | {n:.1} ms | {:.2} |", n / o);
        assert!(readme.contains(&row), "README should have the row {row:?}");
        says(format!("**W1 gains {:.0} %**", (1.0 - n / o) * 100.0));
    }
    let paper = bench_lines("wide-paper-ab-20261220.jsonl");
    assert!(paper.iter().all(|r| r["train_loss"] == paper[0]["train_loss"]), "the paper fit's losses in every run");
    let [o, n] = per_build(&paper, 3, &|r| f(&r["fit_seconds"]) / f(&r["steps"]));
    let row = format!("| `paper` fit step | {o:.2} s | {n:.2} s | {:.2} |", n / o);
    assert!(readme.contains(&row), "README should have the row {row:?}");
    says(format!("The `paper` step moves {:.2}, inside this host's noise.", n / o));
    says(format!("under the ≤ 6 s target in this run, at {o:.2} and {n:.2} s"));
    assert!(o <= 6.0 && n <= 6.0, "the README says both ran under 6 s");
    says(format!("the first old round here took {:.2} s a step", f(&paper[0]["fit_seconds"]) / f(&paper[0]["steps"])));
    let six = bench_lines("thin-six-rows-probe-20261220.jsonl");
    let thin = |build: &str, product: &str| {
        let v: Vec<f64> =
            six.iter().filter(|r| r["build"] == build && r["product"] == product).map(|r| f(&r["ours_ms"])).collect();
        assert_eq!(v.len(), 5, "{build} {product}: rounds");
        median(v)
    };
    let (every, by_rows) = ("six rows for every product", "six rows where A is stored by rows, four for A transposed");
    // The old build ran in both probes; each comparison takes its own.
    let old = |product: &str, second: bool| {
        let v: Vec<f64> = six
            .iter()
            .enumerate()
            .filter(|(i, r)| (*i >= 30) == second && r["build"] == "old" && r["product"] == product)
            .map(|(_, r)| f(&r["ours_ms"]))
            .collect();
        median(v)
    };
    says(format!("`x·W` {:.2} → {:.2} ms", old("x·W", true), thin(by_rows, "x·W")));
    says(format!("`∂z·Wᵀ` {:.2} → {:.2}", old("∂z·Wᵀ", true), thin(by_rows, "∂z·Wᵀ")));
    says(format!("slower, {:.2} → {:.2} ms", old("xᵀ·∂z (∂W)", false), thin(every, "xᵀ·∂z (∂W)")));
    let tiles = bench_lines("wide-tile-rows-20261220.jsonl");
    let range = |rows: u64| {
        let v: Vec<f64> = tiles
            .iter()
            .filter(|r| r["tile_rows"] == rows && r["layer"] == "256x256" && r["product"] == "x·W")
            .map(|r| f(&r["wide_ms"]))
            .collect();
        min_max(&v)
    };
    let ((a, b), (c, d)) = (range(4), range(6));
    says(format!("took `x·W` from {a:.1}–{b:.1} ms to {c:.1}–{d:.1} ms"));
    assert_peer_rows(&readme, "docs/bench/peers-w1-avx512-20261220.jsonl", &[("nerf-coarse", "W1 nerf-coarse")]);
    let peers = bench_lines("peers-w1-avx512-20261220.jsonl");
    // Peak memory on two threads: ours in KiB (`time -v`), the peers' in MiB (their driver).
    let two = |ours: bool| peers.iter().filter(move |r| (r["framework"] == "svrf") == ours && r["threads"] == 2);
    let ours = median(two(true).map(|r| f(&r["peak_rss_kb"]) / 1024.0).collect());
    let theirs: Vec<f64> = two(false).map(|r| f(&r["peak_rss_mb"])).collect();
    let (lo, hi) = min_max(&theirs);
    assert!(ours < lo, "the README says W1's peak memory stays below the peers'");
    says(format!("on two threads ({ours:.0} MB against {lo:.0}–{hi:.0} MB)"));
}

/// "W3's convolutions by index tables": the im2col and col2im probe, the
/// conv ∂W products on and off the wide path, the alternated W3 and W1
/// runs, and W3 against the peers after them.
#[test]
fn the_conv_tables_section_matches_its_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let says = |text: String| assert!(flat.contains(&text), "README should say {text:?}");
    let has_row = |row: String| assert!(readme.contains(&row), "README should have the row {row:?}");
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let perf: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("docs/bench/w3-perf-7a8e753-20261220.json")).unwrap(),
    )
    .unwrap();
    let self_share = |symbol: &str| {
        let rows = perf["top_self"].as_array().unwrap();
        f(&rows.iter().find(|r| r["symbol"] == symbol).unwrap_or_else(|| panic!("{symbol} in the profile"))
            ["self_percent"])
    };
    says(format!("col2im's row loops took {:.1} % of the samples", self_share("autodiff::ops::conv::col2im_row")));
    says(format!("and im2col's {:.1} %.", self_share("autodiff::ops::conv::im2col_row")));
    says(format!("The wide path's tiles took {:.1} %", self_share("autodiff::gemm_thin::avx512::tile")));
    says(format!("and memset {:.1} %.", self_share("__memset_avx512_unaligned_erms")));
    let unfold = bench_lines("unfold-tables-ab-20261220.jsonl");
    for (threads, label) in [(1, "one thread"), (2, "two threads")] {
        // Summed over the three convolutions: each map's median over the rounds.
        let sum = |key: &str| -> f64 {
            let map = |m: &str| {
                let sel = unfold.iter().filter(|r| r["threads"] == threads && r["map"] == m);
                let v: Vec<f64> = sel.map(|r| f(&r[key]["median"])).collect();
                assert_eq!(v.len(), 3, "{m} at {threads} threads: rounds");
                median(v)
            };
            ["c6 h32", "c64 h16", "c128 h8"].map(map).iter().sum()
        };
        for pass in ["im2col", "col2im"] {
            let (rows, tables) = (sum(&format!("{pass}_rows_ms")), sum(&format!("{pass}_tables_ms")));
            has_row(format!("| {pass}, {label} | {rows:.2} ms | {tables:.2} ms | {:.2} |", tables / rows));
            assert!(tables < rows, "{pass} at {threads} threads: the tables are faster");
        }
    }
    let dw = bench_lines("conv-dw-wide-ab-20261220.jsonl");
    let base = dw.iter().filter(|r| r["build"] == "base" && r["product"] == "dW conv 64->128");
    let (lo, hi) = min_max(&base.map(|r| f(&r["fast_min_ms"]) / f(&r["mm_min_ms"])).collect::<Vec<_>>());
    says(format!("the 64 → 128 ∂W took {lo:.2}–{hi:.2}× matrixmultiply's time"));
    let w3 = bench_lines("w3-unfold-bn-ab-20261220.jsonl");
    assert!(w3.iter().all(|r| r["first3_losses"] == w3[0]["first3_losses"]), "W3's losses in every run");
    for (t, label) in [(1, "W3, one thread"), (2, "W3, two threads")] {
        let rows: Vec<serde_json::Value> = w3.iter().filter(|r| r["threads"] == t).cloned().collect();
        let [o, n] = per_build(&rows, 4, &|r| f(&r["median_ms"]));
        has_row(format!("| {label} | {o:.2} ms | {n:.2} ms | {:.2} |", n / o));
        assert!(n < o, "{label}: the new build is faster");
    }
    let w1 = bench_lines("w1-transposed-b-ab-20261220.jsonl");
    assert!(w1.iter().all(|r| r["first3_losses"] == w1[0]["first3_losses"]), "W1's losses in every run");
    for (t, label) in [(1, "W1, one thread"), (2, "W1, two threads")] {
        let of = |b: &str| {
            let v: Vec<f64> =
                w1.iter().filter(|r| r["threads"] == t && r["build"] == b).map(|r| f(&r["median_ms"])).collect();
            assert_eq!(v.len(), 3, "{label} {b}: rounds");
            median(v)
        };
        let (o, c, n) = (of("old"), of("csb_only"), of("new"));
        has_row(format!("| {label} | {o:.1} ms | {c:.1} ms ({:.2}) | {n:.1} ms ({:.2}) |", c / o, n / o));
        assert!(c > o, "{label}: keeping every transposed B off the wide path made W1 slower");
    }
    assert_peer_rows(&readme, "docs/bench/peers-w3-tables-avx512-20261220.jsonl", &[("disc", "W3 disc")]);
    // The products' share of the step, round by round.
    let share = bench_lines("w3-products-share-20261220.jsonl");
    let round = |r: u64, kind: &'static str| share.iter().filter(move |x| x["round"] == r && x["kind"] == kind);
    let products: Vec<f64> = (1..=3).map(|r| round(r, "product").map(|x| f(&x["fast_median_ms"])).sum()).collect();
    let steps: Vec<f64> = (1..=3).map(|r| f(&round(r, "step").next().unwrap()["median_ms"])).collect();
    assert!((1..=3).all(|r| round(r, "product").count() == 9), "nine products a round");
    let ((p0, p1), (s0, s1)) = (min_max(&products), min_max(&steps));
    says(format!("{p0:.2}–{p1:.2} ms of a {s0:.1}–{s1:.1} ms step"));
    let shares: Vec<f64> = products.iter().zip(&steps).map(|(p, s)| p / s).collect();
    assert!(shares.iter().all(|&x| (0.4..0.6).contains(&x)), "about half: {shares:?}");
}

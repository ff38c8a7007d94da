//! The README's numbers come from files: each table checked here is
//! recomputed from the committed raw results it cites.

use std::path::Path;

pub(crate) fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// A committed result file under docs/results/, parsed.
pub(crate) fn result(file: &str) -> serde_json::Value {
    let path = root().join("docs/results").join(file);
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The redesign's before/after workload table against
/// docs/bench/redesign-before-after-20261214.jsonl.
#[test]
fn the_redesign_benchmark_table_matches_its_raw_lines() {
    let raw = std::fs::read_to_string(root().join("docs/bench/redesign-before-after-20261214.jsonl")).unwrap();
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let rows: Vec<serde_json::Value> = raw.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    for (workload, label) in [("nerf-coarse", "W1 nerf-coarse"), ("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")] {
        let of = |which: &str, key: &str| -> Vec<f64> {
            rows.iter()
                .filter(|r| r["workload"] == workload && r["which"] == which)
                .map(|r| r[key].as_f64().unwrap())
                .collect()
        };
        let (before, after) = (median(of("before", "median_ms")), median(of("after", "median_ms")));
        assert_eq!(of("before", "median_ms").len(), 6, "{workload}: six runs each");
        // The before/after table's row (the peer tables have rows of the same name).
        let row = |l: &&str| l.starts_with(&format!("| {label} | ")) && l.contains(" → ");
        let line = readme.lines().find(row).unwrap_or_else(|| panic!("{label} row"));
        let ratio = format!("{:.3}", after / before);
        assert!(line.contains(&format!("| {ratio} |")), "{label}: ratio {ratio} not in {line:?}");
        let fmt = |v: f64| if v >= 1000.0 { format!("{v:.0} ms") } else { format!("{v:.1} ms") };
        assert!(
            line.contains(&fmt(before)) && line.contains(&fmt(after)),
            "{label}: {} / {} not in {line:?}",
            fmt(before),
            fmt(after)
        );
    }
}

/// The demo table (canonical and novel-view PSNR / SSIM / IoU per run)
/// against docs/results/demo-20261215c.json.
#[test]
fn the_demo_table_matches_its_result_file() {
    let raw = std::fs::read_to_string(root().join("docs/results/demo-20261215c.json")).unwrap();
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&raw).unwrap();
    assert_eq!(doc["command"], "cargo run --release -p svrf-cli -- demo");
    let car = &doc["summary"]["cars"][0];
    let runs = ["pixel", "control", "adversarial"].map(|k| &car[k]);
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
    let canonical = runs.map(|r| format!("{:.2} dB", f(r, "canonical_psnr"))).join(" | ");
    assert!(readme.contains(&format!("| canonical PSNR | {canonical} |")), "canonical row: {canonical}");
    let novel = runs
        .map(|r| format!("{:.2} / {:.3} / {:.3}", f(r, "novel_psnr"), f(r, "novel_ssim"), f(r, "novel_iou")))
        .join(" | ");
    assert!(readme.contains(&format!("| novel-view PSNR / SSIM / IoU | {novel} |")), "novel row: {novel}");
    let secs = runs.map(|r| format!("{:.0} s", f(r, "seconds"))).join(" | ");
    assert!(readme.contains(&secs), "wall times {secs}");
}

/// The discriminator findings (issue 11) against their result files.
#[test]
fn the_discriminator_findings_match_their_result_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let has = |s: String| assert!(readme.contains(&s), "README lacks {s:?}");
    let shortcut = result("shortcut-20261218.json");
    for row in shortcut["rows"].as_array().unwrap() {
        has(format!("**{:.3}**", row["accuracy_on_perfect_fakes"].as_f64().unwrap()));
    }
    for row in result("shortcut-many-cars-20261218.json")["rows"].as_array().unwrap() {
        has(format!("**{:.3}**", row["share_of_perfect_fakes_judged_fake"].as_f64().unwrap()));
        let balanced = row["balanced_accuracy"].as_f64().unwrap();
        if row["rays_per_pixel_side"].as_u64() == Some(1) {
            has(format!("**{balanced:.3}**"));
        }
    }
    let r1 = result("r1-bias-20261214.json");
    let exact = r1["exact"].as_f64().unwrap();
    has(format!("R1 is {exact:.3}"));
    for e in r1["estimates"].as_array().unwrap() {
        has(format!("{:+.1} %", 100.0 * e["bias_rel"].as_f64().unwrap()));
        has(format!("{:.0} %", 100.0 * e["fd_std_one_draw"].as_f64().unwrap() / exact));
    }
    for k in ["Exact", "FiniteDifference"] {
        has(format!("{:.2} s", r1["timings"][k]["median_iteration_s"].as_f64().unwrap()));
    }
    let mirror = result("mirror-lights-20261214.json");
    let fig3 = &mirror["rows"][0];
    has(format!("**{:.2} dB**", fig3["psnr_mean_db"].as_f64().unwrap()));
    has(format!("min {:.2} dB", fig3["psnr_min_db"].as_f64().unwrap()));
    assert_eq!(mirror["rows"][1]["psnr_min_db"].as_f64().unwrap(), 100.0, "the mirrored rig is exact");
    for row in result("real-vs-fake-pixels-20261215.json")["rows"].as_array().unwrap() {
        has(format!("**{:.2} dB**", row["psnr_mean_db"].as_f64().unwrap()));
    }
}

/// The README's gradcheck counts against docs/results/gradcheck-20261224.md.
#[test]
fn the_gradcheck_counts_match_their_result_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let out = std::fs::read_to_string(root().join("docs/results/gradcheck-20261224.md")).unwrap();
    for prefix in ["cases over", "second-order cases over"] {
        let line = out.lines().find(|l| l.contains(prefix) && l.contains("passed")).unwrap();
        let (counts, passed) = line.split_once(':').unwrap();
        let counts = counts.split(" (").next().unwrap();
        assert!(readme.contains(counts), "README lacks {counts:?}");
        assert!(readme.contains(passed.trim()), "README lacks {:?}", passed.trim());
        assert!(passed.contains(" 0 failed"), "{line}");
    }
}

/// The adversarial-science table in the README is the one its result file
/// holds (the pilot's, until the full experiment's lands).
#[test]
fn the_adversarial_science_table_matches_its_result_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let raw = std::fs::read_to_string(root().join("docs/results/pilot/adversarial-science-rear-lights.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&raw).unwrap();
    let md = doc["markdown"].as_str().unwrap();
    assert!(md.lines().count() >= 3, "an empty table");
    assert!(readme.contains(md), "README's adversarial-science table differs from the result file");
    // The experiment on the current dataset, as far as it has run.
    let raw = std::fs::read_to_string(root().join("docs/results/adversarial-science.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&raw).unwrap();
    let md = doc["markdown"].as_str().unwrap().trim_end();
    assert!(md.lines().count() >= 4, "an empty table");
    assert!(readme.contains(md), "README's current adversarial-science table differs from its result file");
    let paper = std::fs::read_to_string(root().join("docs/paper.md")).unwrap();
    assert!(paper.contains(md), "docs/paper.md's adversarial-science table differs from its result file");
}

/// "Any posed dataset": the hemisphere scene's default fit (time, held-out
/// PSNR and IoU, bound) and its 1000-step run, against their result files.
#[test]
fn the_posed_views_fit_matches_its_result_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let full = result("views-fit-20261215.json");
    let short = result("views-fit-1000-steps-20261215.json");
    let (wall, psnr) = (full["wall_clock_s"].as_f64().unwrap(), full["fit"]["check_view_psnr"].as_f64().unwrap());
    assert_eq!(full["fit"]["steps"], 2000, "the default --views fit: twice the fast preset's steps");
    assert!(wall <= 300.0 && psnr >= 24.0, "the issue's goal: ≥ 24 dB in ≤ 5 min ({psnr:.2} dB, {wall:.0} s)");
    for quote in [
        format!("**20 views in {wall:.0} s**"),
        format!("**{psnr:.2} dB**"),
        format!("IoU {:.3}", full["fit"]["check_view_iou"].as_f64().unwrap()),
        format!("radius {:.3}", full["fit"]["bound"]["radius"].as_f64().unwrap()),
        format!("1000 steps reach {:.2} dB", short["check_view_psnr"].as_f64().unwrap()),
    ] {
        assert!(readme.contains(&quote), "README lacks {quote:?}");
    }
    assert_eq!(short["steps"], 1000);
}

/// The drawing styles' cost table: each cell the median of the three passes
/// in docs/results/render-styles-20261215.md.
#[test]
fn the_sketch_cost_table_matches_its_result_file() {
    let raw = std::fs::read_to_string(root().join("docs/results/render-styles-20261215.md")).unwrap();
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let rows: Vec<Vec<String>> = raw
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| style"))
        .map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect())
        .collect();
    let styles: Vec<String> = rows.iter().map(|r| r[0].clone()).take(4).collect();
    assert_eq!(rows.len(), 3 * styles.len(), "three passes");
    for style in &styles {
        let of = |col: usize| median(rows.iter().filter(|r| &r[0] == style).map(|r| r[col].parse().unwrap()).collect());
        let line = format!("| {style} | {:.2} | {:.2} | {} |", of(1), of(2), of(3));
        assert!(readme.contains(&line), "README lacks {line:?}");
    }
}

/// Issue 13's before → after table against the raw runs of
/// docs/results/bench-issue13-20261215.json: each cell is recomputed as the
/// median over passes of each pass's criterion median.
#[test]
fn the_issue_13_speed_table_matches_its_raw_runs() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let text = std::fs::read_to_string(root().join("docs/results/bench-issue13-20261215.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let runs = doc["runs"].as_array().unwrap();
    let cell = |bench: &str, build: &str| -> f64 {
        let v: Vec<f64> = runs
            .iter()
            .filter(|r| r["bench"] == bench && r["build"] == build)
            .map(|r| r["median_ms"].as_f64().unwrap())
            .collect();
        assert!(v.len() >= 3, "{bench} {build}: {} passes", v.len());
        median(v)
    };
    for (label, bench, reference) in [
        ("`fast` fit step, 1024 rays × 64 samples", "fit step 32x32, 1024 rays/fast", true),
        ("1024 rays from 5 views of 32×32", "fit step, 1024 rays from 5 views/32x32", false),
        ("1024 rays from 5 views of 800×800", "fit step, 1024 rays from 5 views/800x800", false),
        ("W2 nerf-tiny (", "workloads/2t/W2 nerf-tiny", true),
        ("| W3 disc |", "workloads/2t/W3 disc 16x6x32x32", true),
    ] {
        let section = &readme[readme.find("### Issue 13 so far").expect("the issue 13 section")..];
        let line = section
            .lines()
            .find(|l| l.starts_with('|') && l.contains(label) && l.contains(" ms |"))
            .unwrap_or_else(|| panic!("README has no row for {label}"));
        let (before, after) = (cell(bench, "before"), cell(bench, "after"));
        let mut want = format!("| {before:.1} ms | {after:.1} ms | {:.2} |", after / before);
        if reference {
            want += &format!(" {:.1} ms |", cell(&format!("{bench}, reference kernels"), "after"));
        }
        assert!(line.contains(&want), "{label}: README row {line:?} lacks {want:?}");
    }
}

/// Checks that the README has, for each (workload, label) and thread count,
/// the row `| label | threads | svrf ms | fastest peer ms | ratio |` of the
/// raw lines in `file`: the median over passes of svrf and of each peer.
pub(crate) fn assert_peer_rows(readme: &str, file: &str, workloads: &[(&str, &str)]) {
    for &(workload, label) in workloads {
        for threads in [1u64, 2] {
            let (ours, name, best) = best_peer(file, workload, threads);
            let want = format!("| {label} | {threads} | {ours:.1} ms | {name} {best:.1} ms | {:.2} |", ours / best);
            assert!(readme.contains(&want), "README lacks {want:?} ({file})");
        }
    }
}

/// svrf's median step of `workload` at `threads` in a peer-run file, and
/// the fastest peer's (its name and median) among those with 3 passes or more.
pub(crate) fn best_peer(file: &str, workload: &str, threads: u64) -> (f64, &'static str, f64) {
    let raw = std::fs::read_to_string(root().join(file)).unwrap();
    let rows: Vec<serde_json::Value> = raw.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let of = |fw: &str, mode: &str| -> Vec<f64> {
        rows.iter()
            .filter(|r| {
                r["workload"] == workload && r["threads"] == threads && r["framework"] == fw && r["mode"] == mode
            })
            .filter_map(|r| r["median_ms"].as_f64())
            .collect()
    };
    let ours = median(of("svrf", "rust"));
    let (name, best) =
        [("torch compile", "torch", "compile"), ("torch eager", "torch", "eager"), ("jax jit", "jax", "jit")]
            .iter()
            .filter_map(|&(n, f, m)| {
                let v = of(f, m);
                (v.len() >= 3).then(|| (n, median(v)))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
    (ours, name, best)
}

/// svrf's `field` in every pass of `workload` at `threads` in a peer-run file.
pub(crate) fn svrf_values(file: &str, workload: &str, threads: u64, field: &str) -> Vec<f64> {
    run_values(file, ("svrf", "rust"), workload, threads, field)
}

/// One (framework, mode)'s `field` in every pass of `workload` at `threads` in a peer-run file.
pub(crate) fn run_values(
    file: &str,
    (framework, mode): (&str, &str),
    workload: &str,
    threads: u64,
    field: &str,
) -> Vec<f64> {
    let raw = std::fs::read_to_string(root().join(file)).unwrap();
    raw.lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|r| {
            r["workload"] == workload && r["threads"] == threads && r["framework"] == framework && r["mode"] == mode
        })
        .map(|r| r[field].as_f64().unwrap())
        .collect()
}

/// Issue 13's peer rows against docs/bench/peers-w2-w3-20261215.jsonl.
#[test]
fn the_issue_13_peer_rows_match_their_raw_lines() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert_peer_rows(
        &readme,
        "docs/bench/peers-w2-w3-20261215.jsonl",
        &[("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")],
    );
}

/// The AVX-512 re-run of W2 and W3 against docs/bench/peers-w2-w3-avx512-20261217.jsonl.
#[test]
fn the_avx512_w2_w3_peer_rows_match_their_raw_lines() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert_peer_rows(
        &readme,
        "docs/bench/peers-w2-w3-avx512-20261217.jsonl",
        &[("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")],
    );
    let profile = std::fs::read_to_string(root().join("docs/results/profile-ops-disc-20261217.txt")).unwrap();
    let conv = profile.lines().find(|l| l.starts_with("conv2d")).unwrap();
    let share = conv.split_whitespace().last().unwrap().trim_end_matches('%');
    assert!(readme.contains(&format!("Convolution is {share} % of its op profile")), "conv2d share {share}");
}

/// The Zen 1 re-run of W2 and W3 against docs/bench/peers-w2-w3-zen1-20261218.jsonl.
#[test]
fn the_zen1_w2_w3_peer_rows_match_their_raw_lines() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert_peer_rows(
        &readme,
        "docs/bench/peers-w2-w3-zen1-20261218.jsonl",
        &[("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")],
    );
    // The single pass before the change: ours and torch eager's, one thread and two.
    let before = "docs/bench/peers-disc-zen1-before-20261218.jsonl";
    let eager = |t: u64| median(run_values(before, ("torch", "eager"), "disc", t, "median_ms"));
    let ours = |t: u64| median(svrf_values(before, "disc", t, "median_ms"));
    let text = format!(
        "({:.1} against {:.1} ms on one thread, {:.1} against {:.1} on two;",
        ours(1),
        eager(1),
        ours(2),
        eager(2)
    );
    assert!(readme.replace('\n', " ").replace("   ", " ").contains(&text), "README should say {text:?}");
}

/// The AVX2 peer table (all four workloads) against docs/bench/peers-avx2-20261217.jsonl.
#[test]
fn the_avx2_peer_table_matches_its_raw_lines() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert_peer_rows(
        &readme,
        "docs/bench/peers-avx2-20261217.jsonl",
        &[("nerf-coarse", "W1 nerf-coarse"), ("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc"), ("sgemm", "W4 sgemm")],
    );
    let rss = svrf_values("docs/bench/peers-avx2-20261217.jsonl", "nerf-coarse", 1, "peak_rss_kb");
    let want = format!("W1's peak memory is {:.0} MB", median(rss) / 1024.0);
    assert!(readme.contains(&want), "README should say {want:?}");
}

/// The AVX2 kernel's ratios and the prior-step table against their result files.
#[test]
fn the_avx2_and_prior_step_numbers_match_their_result_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let gemm = result("gemm-thin-avx2-20261217.json");
    for (row, label) in gemm["rows"].as_array().unwrap().iter().take(2).zip(["x·W", "∂z·Wᵀ"]) {
        let ratio = row["thin_ms"].as_f64().unwrap() / row["matrixmultiply_ms"].as_f64().unwrap();
        let quoted = format!("{label} **{ratio:.2}×**");
        assert!(readme.contains(&quoted), "README should say {quoted:?}");
    }
    let prior = result("bench-prior-step-20261217.json");
    for (key, label) in [
        ("pixel-aligned, 4 cars x 256 rays", "| prior step, pixel-aligned, 4 cars × 256 rays |"),
        ("the same, reference kernels", "| the same, reference kernels |"),
    ] {
        let r = &prior["rows"][key];
        let of = |k: &str| median(r[k].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect());
        let (before, after) = (of("before_ms"), of("after_ms"));
        let want = format!("{label} {before:.1} ms | {after:.1} ms | {:.3} |", after / before);
        assert!(readme.lines().any(|l| l == want), "README row {want:?}");
    }
}

/// The adversarial step's before/after row, its phases, and the dense-product
/// floors against their result files (the floors from W4's rate in the AVX2 peer run).
#[test]
fn the_adversarial_step_and_the_floors_match_their_result_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let adv = result("adv-step-20261217.json");
    let m = &adv["median_step_s"];
    let (before, after) = (m["before"].as_f64().unwrap(), m["after"].as_f64().unwrap());
    let row =
        format!("| adversarial step, `fast`, batch 16, R1 on | {before:.3} s | {after:.3} s | {:.2} |", after / before);
    assert!(readme.contains(&row), "README row {row:?}");
    let p = &adv["median_phases_after_s"];
    for (key, label) in [("d_steps", "D steps"), ("g_forward", "G forward"), ("g_backward", "G backward")] {
        let want = format!("{label} {:.3} s", p[key].as_f64().unwrap());
        assert!(readme.replace('\n', " ").contains(&want), "README should say {want:?}");
    }
    let crit =
        format!("Criterion's median after the change is {:.3} s", adv["criterion_after_s"]["median"].as_f64().unwrap());
    assert!(readme.contains(&crit), "README should say {crit:?}");
    let speed =
        format!("on an AVX2 machine, the median is {:.3} s", adv["criterion_after_s"]["median"].as_f64().unwrap());
    assert!(readme.contains(&speed), "the Speed section should say {speed:?}");
    let fast = result("fast-step-avx2-20261217.json")["median_ms"].as_f64().unwrap();
    assert!(readme.contains(&format!("| ≤ 40 ms | {fast:.1} ms |")), "the fast step's {fast:.1} ms");
    // W4 is 2·65536·256·256 flops a step; its 2-thread median sets the floors.
    let w4 = svrf_values("docs/bench/peers-avx2-20261217.jsonl", "sgemm", 2, "median_ms");
    let rate = 2.0 * 65536.0 * 256.0 * 256.0 / (median(w4) * 1e-3) / 1e9;
    assert!(readme.contains(&format!("at W4's {rate:.1} GFLOP/s on 2")), "W4's rate {rate:.1}");
    // Dense flops a step: 2 per multiply-add, forward + ∂W + ∂x (no ∂x for the first layer).
    let step_gflop = |points: f64, first: f64, rest: f64| 2.0 * points * (2.0 * (first + rest) + rest) / 1e9;
    // `fast`: γ(x) of 51 → 64, three 64 → 64, 64 → 4 (σ, rgb); 1024 rays × 64 samples.
    let fast = step_gflop(65536.0, 51.0 * 64.0, 3.0 * 64.0 * 64.0 + 64.0 * 4.0);
    // `paper`: JaxNeRF's 63 → 8×256 (skip 319 → 256), σ, bottleneck, (256 + 27) → 128 → rgb;
    // 1024 rays × (64 coarse + 192 fine) samples.
    let paper_rest = 4.0 * 65536.0 + 319.0 * 256.0 + 2.0 * 65536.0 + 256.0 + 65536.0 + 283.0 * 128.0 + 128.0 * 3.0;
    let paper = step_gflop(1024.0 * 256.0, 63.0 * 256.0, paper_rest);
    // The adversarial step: 16 generated views of 1024 rays and the pixel loss's 1024 rays.
    for (gflop, floor) in [(fast, "38.9 ms"), (17.0 * fast, "0.66 s"), (paper, "6.21 s")] {
        let t = gflop / rate;
        let quoted = if floor.ends_with("ms") { format!("{:.1} ms", t * 1e3) } else { format!("{t:.2} s") };
        assert_eq!(quoted, floor, "{gflop} GFLOP at {rate:.1} GFLOP/s");
        assert!(
            readme.contains(&format!("| {gflop:.2} | {floor}")) || readme.contains(&format!("| {gflop:.1} | {floor}"))
        );
    }
}

#[test]
fn the_row_block_numbers_match_their_result_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let r = result("linear-fused-20261217.json");
    let (fits, before, after, ratio) = interleaved_fits(&r["svrf_fit"]);
    let row = format!(
        "median of {} fits (last column: median of the pairs' ratios) | {before:.1} s | {after:.1} s | {ratio:.3} |",
        fits
    );
    assert!(readme.contains(&row), "README row {row:?}");
    adversarial_rows(&readme, &r, &[("g_forward", "G forward"), ("step", "whole")]);
    let p = &r["op_profile_fast_fit_per_step_ms"];
    let ms = |w: &str, k: &str| p[w][k].as_f64().unwrap();
    let text = format!(
        "`linear` forward {:.1} → {:.1} ms, backward {:.1} → {:.1} ms, positional encoding {:.2} → {:.2} ms",
        ms("before", "linear_forward"),
        ms("after", "linear_forward"),
        ms("before", "linear_backward"),
        ms("after", "linear_backward"),
        ms("before", "positional_encoding"),
        ms("after", "positional_encoding")
    );
    assert!(readme.replace('\n', " ").contains(&text), "README should say {text:?}");
}

#[test]
fn the_narrow_product_numbers_match_their_result_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap().replace('\n', " ");
    let r = result("thin-narrow-20261217.json");
    let (fits, before, after, ratio) = interleaved_fits(&r["svrf_fit"]);
    let row = format!(
        "| `svrf fit`, `fast`, 200 steps, median of {} fits | {before:.1} s | {after:.1} s | {ratio:.3} |",
        fits
    );
    assert!(readme.contains(&row), "README row {row:?}");
    adversarial_rows(&readme, &r, &[("g_forward", "G forward"), ("g_backward", "G backward"), ("step", "whole")]);
    let p = &r["products_one_thread_ms"];
    let dw = &p["dW_64x64_over_65536_rows"];
    let text = format!("{:.2} → {:.2} ms", dw["before"].as_f64().unwrap(), dw["after"].as_f64().unwrap());
    assert!(readme.contains(&text), "README should say {text:?}");
    for (key, label) in [
        ("x_w_64_to_1", "density head, forward"),
        ("dw_64x1", "density head, ∂w"),
        ("x_W_64_to_3", "colour head, forward"),
        ("dw_64x3", "colour head, ∂W"),
    ] {
        let h = &p["heads_fast_vs_direct_interleaved"][key];
        let (d, f) = (h["direct"].as_f64().unwrap(), h["fast"].as_f64().unwrap());
        let row = format!("| {label} | {d:.2} ms | {f:.2} ms | {:.2} |", f / d);
        assert!(readme.contains(&row), "README row {row:?}");
    }
}

/// The Zen 1 section (the AVX2 heads' register transpose, the leaner im2col) against its file.
#[test]
fn the_zen1_numbers_match_their_result_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap().replace('\n', " ");
    let r = result("avx2-narrow-im2col-20261218.json");
    let (fits, before, after, ratio) = interleaved_fits(&r["svrf_fit"]);
    let row =
        format!("| `svrf fit`, `fast`, 200 steps, median of {fits} fits | {before:.1} s | {after:.1} s | {ratio:.3} |");
    assert!(readme.contains(&row), "README row {row:?}");
    let p = &r["products_one_thread_ms"];
    let c = &r["conv_parts_one_thread_ms"];
    for (v, label) in [
        (&p["x_w_64_to_1"], "density head, forward (65,536 rows)"),
        (&p["x_W_64_to_3"], "colour head, forward"),
        (&c["im2col"], "im2col, W3"),
        (&c["col2im"], "col2im, W3"),
    ] {
        let (b, a) = (v["before"].as_f64().unwrap(), v["after"].as_f64().unwrap());
        let row = format!("| {label} | {b:.2} ms | {a:.2} ms | {:.2} |", a / b);
        assert!(readme.contains(&row), "README row {row:?}");
    }
    for t in ["1", "2"] {
        let w = &r["w3_disc"]["threads"][t];
        let runs = w["before"].as_array().unwrap().len();
        let (b, a) = (w["median_before_ms"].as_f64().unwrap(), w["median_after_ms"].as_f64().unwrap());
        let label = if t == "1" { "1 thread" } else { "2 threads" };
        let row = format!(
            "| W3 disc, {label}, median of {runs} runs | {b:.1} ms | {a:.1} ms | {:.3} |",
            w["median_after_over_before"].as_f64().unwrap()
        );
        assert!(readme.contains(&row), "README row {row:?}");
    }
    adversarial_rows(&readme, &r, &[("g_forward", "G forward"), ("step", "whole")]);
    let both = c["im2col"]["before"].as_f64().unwrap() + c["col2im"]["before"].as_f64().unwrap();
    let text = format!("im2col and col2im taking {both:.1} ms together");
    assert!(readme.contains(&text), "README should say {text:?}");
    let w4 = &r["w4_sgemm_this_machine"];
    let (one, two) = (w4["one_thread_gflops"].as_f64().unwrap(), w4["two_threads_gflops"].as_f64().unwrap());
    let text = format!("W4 makes {one:.1} GFLOP/s on one thread and {two:.1} on two");
    assert!(readme.contains(&text), "README should say {text:?}");
    // The fast step's floor: its dense products at W4's two-thread rate.
    let floor_ms = 5.79 / two * 1e3;
    let text = format!("(5.79 GFLOP) need {floor_ms:.0} ms at W4's two-thread rate");
    assert!(readme.contains(&text), "README should say {text:?}");
    let text = format!("about {:.0} ms here ({after:.1} s for 200 steps)", (after / 200.0 * 1e3).round());
    assert!(readme.contains(&text), "README should say {text:?}");
}

/// Alternated before/after fits: (count, median before, median after,
/// median of the pairs' ratios), the ratio checked against the file's.
fn interleaved_fits(fit: &serde_json::Value) -> (usize, f64, f64, f64) {
    let pairs: Vec<(f64, f64)> = fit["pairs_before_after_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect();
    let ratio = median(pairs.iter().map(|(b, a)| a / b).collect());
    let (before, after) = (median(pairs.iter().map(|p| p.0).collect()), median(pairs.iter().map(|p| p.1).collect()));
    assert!((ratio - fit["median_after_over_before"].as_f64().unwrap()).abs() < 5e-4, "ratio {ratio}");
    (pairs.len(), before, after, ratio)
}

/// The README's adversarial-step rows (before, after, ratio) from a result file.
fn adversarial_rows(readme: &str, r: &serde_json::Value, parts: &[(&str, &str)]) {
    let adv = &r["adversarial_step"]["median_s"];
    for (key, label) in parts {
        let (b, a) = (adv["before"][key].as_f64().unwrap(), adv["after"][key].as_f64().unwrap());
        let row = format!("| adversarial step, {label} (median of 12 steps) | {b:.3} s | {a:.3} s | {:.2} |", a / b);
        assert!(readme.contains(&row), "README row {row:?}");
    }
}

/// The dataset renderer's speed-up (render only the crop, BVH entry distances) against its file.
#[test]
fn the_render_crop_numbers_match_their_result_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let d = result("render-crop-20261217.json");
    let cars = &d["cars_317"];
    let (before, after) = (cars["before_median"].as_f64().unwrap(), cars["after_median"].as_f64().unwrap());
    for s in [
        format!("took {before:.1} s, and now takes **{after:.1} s** ({:.3}×", cars["ratio"].as_f64().unwrap()),
        format!("40 cars: {:.2}×", d["cars_40"]["ratio"].as_f64().unwrap()),
    ] {
        assert!(readme.contains(&s), "README lacks {s:?}");
    }
    assert!((after / before - cars["ratio"].as_f64().unwrap()).abs() < 1e-3);
    assert_eq!(d["identical_images"], true);
}

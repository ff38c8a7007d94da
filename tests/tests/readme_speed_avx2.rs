//! The README's "AVX2 catches up" section (2026-12-23) against its files:
//! the two builds in turn (runs a–d), the six-row tile probe, criterion and
//! the profiles.

use super::readme_numbers::{median, root};
use super::readme_speed::min_max;
use serde_json::Value;

fn text(file: &str) -> String {
    std::fs::read_to_string(root().join("docs/bench").join(file)).unwrap()
}

fn json(file: &str) -> Value {
    serde_json::from_str(&text(file)).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// The README with its lines joined, so that wrapped sentences match.
fn flat_readme() -> (String, String) {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    (readme.split_whitespace().collect::<Vec<_>>().join(" "), readme)
}

/// One run of the A/B script: its lines after the meta line.
pub(super) fn run(tag: &str) -> Vec<Value> {
    let all: Vec<Value> = text(&format!("avx2-thin-long-k-20261223{tag}.jsonl"))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(all[0]["meta"]["old"], "0d201d2", "run {tag}: the old build");
    all[1..].to_vec()
}

/// Each round's `fast` step of `build`: the mean of the two arms' medians.
fn fit(lines: &[Value], build: &str) -> Vec<f64> {
    lines
        .iter()
        .filter(|l| l["build"] == build && l["run"] == "fit-fast 2t")
        .map(|l| (f(&l["on_median_ms"]) + f(&l["off_median_ms"])) / 2.0)
        .collect()
}

/// Each round's median adversarial step (the first step of a run left
/// out), and every such step's G backward, of `build`.
pub(super) fn adversarial(lines: &[Value], build: &str) -> (Vec<f64>, Vec<f64>) {
    let mut rounds: Vec<(u64, Vec<f64>)> = Vec::new();
    let mut backward = Vec::new();
    for l in lines.iter().filter(|l| l["build"] == build && l["run"] == "adversarial fast") {
        let line = l["line"].as_str().unwrap();
        if line.starts_with("step 0:") {
            continue;
        }
        let number = |after: &str| -> f64 {
            let rest = &line[line.find(after).unwrap() + after.len()..];
            rest.split([' ', ',', ')']).next().unwrap().parse().unwrap()
        };
        let round = l["round"].as_u64().unwrap();
        match rounds.iter_mut().find(|(r, _)| *r == round) {
            Some((_, steps)) => steps.push(number(": ")),
            None => rounds.push((round, vec![number(": ")])),
        }
        backward.push(number("G backward "));
    }
    (rounds.into_iter().map(|(_, steps)| median(steps)).collect(), backward)
}

fn wins(old: &[f64], new: &[f64]) -> usize {
    old.iter().zip(new).filter(|(o, n)| n < o).count()
}

#[test]
fn the_avx2_section_matches_its_ab_runs() {
    let (flat, readme) = flat_readme();
    let has_row = |row: String| assert!(readme.contains(&row), "README should have the row {row:?}");
    let says = |t: String| assert!(flat.contains(&t), "README should say {t:?}");
    for (tag, rounds) in [("a", 5), ("b", 5), ("c", 10), ("d", 10)] {
        let lines = run(tag);
        let (old, new) = (fit(&lines, "old"), fit(&lines, "new"));
        assert_eq!((old.len(), new.len()), (rounds, rounds), "run {tag}: {rounds} rounds a build");
        let (o, n) = (median(old.clone()), median(new.clone()));
        let won = wins(&old, &new);
        has_row(format!("| `fast` fit step | {tag} | {o:.2} ms | {n:.2} ms | {:.2} | {won} of {rounds} |", n / o));
        // Each build is deterministic; the builds agree before any update and round differently after.
        for build in ["old", "new"] {
            let losses: Vec<&Value> = lines
                .iter()
                .filter(|l| l["build"] == build && l["run"] == "fit-fast 2t")
                .map(|l| &l["first3_losses"])
                .collect();
            assert!(losses.iter().all(|l| *l == losses[0]), "run {tag}, {build}: the same losses every run");
        }
        if tag == "c" {
            let ((lo_o, hi_o), (lo_n, hi_n)) = (min_max(&old), min_max(&new));
            says(format!(
                "the new build's runs spread from {lo_n:.2} to {hi_n:.2} ms, and the old one's from {lo_o:.2} to {hi_o:.2} ms"
            ));
        }
        if tag == "d" {
            assert_eq!(won, rounds, "run d: the new build wins every round");
        }
    }
    let b = run("b");
    let first = |build: &str| -> Vec<f64> {
        let l = b.iter().find(|l| l["build"] == build && l["run"] == "fit-fast 2t").unwrap();
        l["first3_losses"].as_array().unwrap().iter().map(f).collect()
    };
    let (old_losses, new_losses) = (first("old"), first("new"));
    assert_eq!(old_losses[0], new_losses[0], "the first loss, before any update, is the same");
    assert_ne!(old_losses[1], new_losses[1], "the new build rounds ∂W differently on AVX2");
    assert!((old_losses[1] - new_losses[1]).abs() < 1e-6 * old_losses[1], "but only by rounding");
    let ((old_adv, old_back), (new_adv, new_back)) = (adversarial(&b, "old"), adversarial(&b, "new"));
    let (o, n) = (median(old_adv.clone()), median(new_adv.clone()));
    has_row(format!(
        "| adversarial step, `fast`, batch 16 | b | {o:.3} s | {n:.3} s | {:.2} | {} of 5 |",
        n / o,
        wins(&old_adv, &new_adv)
    ));
    assert_eq!(wins(&old_adv, &new_adv), 5, "the adversarial step is faster in every round");
    says(format!("gave a median step of {n:.3} s, against {o:.3} s before that day's changes"));
    says(format!("long batches: {:.3} → {:.3} s a step", median(old_back), median(new_back)));
    for (workload, label) in [("nerf-coarse", "W1 nerf-coarse"), ("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")] {
        for (threads, name) in [(1, "one thread"), (2, "two threads")] {
            let steps = |build: &str| -> Vec<f64> {
                b.iter()
                    .filter(|l| l["build"] == build && l["workload"] == workload && l["threads"] == threads)
                    .map(|l| f(&l["median_ms"]))
                    .collect()
            };
            let (old, new) = (steps("old"), steps("new"));
            if old.is_empty() {
                continue;
            }
            let (o, n) = (median(old.clone()), median(new.clone()));
            let won = wins(&old, &new);
            has_row(format!("| {label}, {name} | b | {o:.1} ms | {n:.1} ms | {:.2} | {won} of 5 |", n / o));
        }
    }
}

#[test]
fn the_avx2_section_matches_its_probe_criterion_and_profiles() {
    let (flat, _) = flat_readme();
    let says = |t: String| assert!(flat.contains(&t), "README should say {t:?}");
    let p = json("avx2-six-rows-20261223.json");
    let runs = p["runs"].as_array().unwrap();
    let rates = |rows: u64, key: &str| -> Vec<f64> {
        runs.iter().filter(|r| r["tile_rows"] == rows).map(|r| f(&r["gflops"][key])).collect()
    };
    for (key, label) in
        [("dw_span_1024_64x64", "∂W over one 1024-row span went from"), ("block_a_by_rows", "block from")]
    {
        let (four, six) = (rates(4, key), rates(6, key));
        assert_eq!((four.len(), six.len()), (5, 5), "{key}: five probe runs a tile");
        // The runs alternate, four rows then six: each pair ran back to back.
        assert!(four.iter().zip(&six).all(|(a, b)| b > a), "{key}: six rows beat four in every pair");
        let ((a, b), (c, d)) = (min_max(&four), min_max(&six));
        says(format!("{label} {a:.1}–{b:.1} to {c:.1}–{d:.1} GFLOP/s"));
    }
    let peak: Vec<f64> = p["fma_peak_avx2_gflops_1t"].as_array().unwrap().iter().map(f).collect();
    let (lo, hi) = min_max(&peak);
    says(format!("FMA peak {lo:.1}–{hi:.1} GFLOP/s a core"));
    // The long ∂W through the thin path against matrixmultiply.
    let probe = json("thin-gemm-probe-avx2-20261223.json");
    let dw = probe["products"].as_array().unwrap().iter().find(|p| p["product"] == "xᵀ·∂z (∂W)").unwrap();
    let (thin, mm) = (f(&dw["thin_ms"]), f(&dw["matrixmultiply_ms"]));
    assert!(thin < mm, "the thin ∂W over 65,536 rows beats matrixmultiply");
    says(format!("{:.2}× matrixmultiply's time on one thread here ({thin:.2} against {mm:.2} ms", thin / mm));
    // Criterion: not met.
    let c = json("fast-step-avx2-20261223.json");
    let medians: Vec<f64> = c["runs"].as_array().unwrap().iter().map(|r| f(&r["median_ms"])).collect();
    let (lo, hi) = min_max(&medians);
    let m = median(medians.clone());
    says(format!("{m:.3} ms, the median of the 3 runs' medians ({lo:.3} to {hi:.3} ms)"));
    says(format!("**not met** on this CPU: {:.2}× the target", m / 40.0));
    assert!(m > 40.0, "the ≤ 40 ms target is reported as not met");
    // The profiles before and after: matrixmultiply's share, and the thin tile's after.
    let perf = json("perf-avx2-fast-20261223.json");
    let share = |when: &str, symbol: &str| -> f64 {
        let top = perf[when]["top"].as_array().unwrap();
        top.iter().filter(|t| t["symbol"].as_str().unwrap() == symbol).map(|t| f(&t["percent"])).sum()
    };
    let kernel = share("before", "matrixmultiply::sgemm_kernel::kernel_target_fma");
    let packing = share("before", "matrixmultiply::packing::pack_avx2");
    says(format!("matrixmultiply's kernel at {kernel:.2} % of the samples and its packing at {packing:.2} %"));
    assert_eq!(share("after", "matrixmultiply::sgemm_kernel::kernel_target_fma"), 0.0, "matrixmultiply is gone");
    says(format!("the thin tile takes {:.2} % of the samples", share("after", "autodiff::gemm_thin::avx2::tile")));
}

/// The peer table of 2026-12-23 against its raw lines.
#[test]
fn the_avx2_peer_table_of_2026_12_23_matches_its_raw_lines() {
    let (_, readme) = flat_readme();
    let file = "docs/bench/peers-avx2-20261223.jsonl";
    super::readme_numbers::assert_peer_rows(
        &readme,
        file,
        &[("nerf-coarse", "W1 nerf-coarse"), ("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc"), ("sgemm", "W4 sgemm")],
    );
    let rss = super::readme_numbers::svrf_values(file, "nerf-coarse", 1, "peak_rss_kb");
    let want = format!("W1's peak memory is {:.0} MB on one thread", median(rss) / 1024.0);
    assert!(readme.contains(&want), "README should say {want:?}");
    // The `paper` step: two fits of 6 steps, each over 6 s a step.
    let paper: Vec<Value> =
        text("paper-step-avx2-20261223.jsonl").lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let secs: Vec<f64> = paper[1..].iter().map(|p| f(&p["fit_seconds"])).collect();
    let (lo, hi) = min_max(&secs);
    let says_paper = format!(
        "6 steps in {:.1} and {:.1} s, the first step included ({:.1}–{:.1} s",
        secs[0].min(secs[1]),
        secs[0].max(secs[1]),
        lo / 6.0,
        hi / 6.0
    );
    let (flat, _) = flat_readme();
    assert!(flat.contains(&says_paper), "README should say {says_paper:?}");
    assert!(lo / 6.0 > 6.0, "the paper step is reported as over its 6 s target");
    // The AVX2 gather that did not land: slower than the scatter-add on W3's first layer.
    let gather: Vec<Value> =
        text("col2im-gather-avx2-20261223.jsonl").lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let first = gather.iter().find(|g| g["col2im"] == "c6 h32" && g["run"] == 1).unwrap();
    let (g, sc) = (f(&first["gather_median_ms"]), f(&first["scatter_median_ms"]));
    assert!(g > sc, "the AVX2 gather lost on the first layer");
    let says = format!("(median {g:.3} against {sc:.3} ms, one thread)");
    assert!(flat.contains(&says), "README should say {says:?}");
}

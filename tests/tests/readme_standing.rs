//! The README's "Where issue 13's targets stand" table, and its list of why
//! the steps miss on Zen 3, against the files each cell comes from: every
//! number is recomputed here as the section that first reported it computes it.

use super::readme_numbers::{best_peer, median, root};
use super::readme_speed::{bench_lines, per_build};
use super::readme_sweep::{csv_rows, sweep_rows};
use serde_json::Value;

pub(super) fn json(path: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(root().join(path)).unwrap()).unwrap()
}

pub(super) fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// The README section under `heading` (to the next `###`), its whitespace runs made single spaces.
pub(super) fn section(heading: &str) -> String {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme.find(heading).unwrap_or_else(|| panic!("the section {heading:?}"));
    let rest = &readme[start + 4..];
    let body = &rest[..rest.find("\n### ").unwrap_or(rest.len())];
    body.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The standing section.
fn standing() -> String {
    section("### Where issue 13's targets stand")
}

pub(super) fn says(text: &str, what: &str) {
    assert!(text.contains(what), "the section should say {what:?}");
}

/// `field` of every timed step (step 0 warms up) of one A/B arm: those whose `arm` key is `on`.
fn arm_values(steps: &[Value], arm: &str, on: bool, field: &str) -> Vec<f64> {
    steps.iter().filter(|s| s[arm] == on && f(&s["step"]) > 0.0).map(|s| f(&s[field])).collect()
}

/// Each run's ratio of its two medians, `on_key` over `off_key`, as the README prints it ("1.05×").
fn run_ratios(runs: &Value, on_key: &str, off_key: &str) -> Vec<String> {
    runs.as_array().unwrap().iter().map(|r| format!("{:.2}×", f(&r[on_key]) / f(&r[off_key]))).collect()
}

/// The `paper` fit step on Zen 3, in seconds: the median of the packed
/// arm's medians in the A/B of "Our packed products on AVX2".
fn paper_step_zen3_s() -> f64 {
    let ab = bench_lines("packed-avx2-step-ab-20261223.jsonl");
    median(
        ab[1..]
            .iter()
            .filter(|l| l["kernel"] == "Packed" && l["workload"] == "fit-paper")
            .map(|l| f(&l["on_median_ms"]) / 1e3)
            .collect(),
    )
}

const AVX512_PEERS: [(&str, &str); 3] = [
    ("nerf-coarse", "docs/bench/peers-w1-avx512-20261220.jsonl"),
    ("nerf-tiny", "docs/bench/peers-w2-icelake-20261222.jsonl"),
    ("disc", "docs/bench/peers-w3-col2im-icelake-20261222.jsonl"),
];
const ZEN3_PEERS: [(&str, &str); 3] = [
    ("nerf-coarse", "docs/bench/peers-avx2-20261223.jsonl"),
    ("nerf-tiny", "docs/bench/peers-avx2-20261223.jsonl"),
    ("disc", "docs/bench/peers-packed-avx2-20261223.jsonl"),
];

#[test]
fn the_peer_rows_stand_as_their_files_say() {
    let text = standing();
    let ratio = |file: &str, workload: &str, threads: u64| {
        let (ours, _, best) = best_peer(file, workload, threads);
        ours / best
    };
    let mut moonshot = 0;
    for (i, label) in ["W1 ≤ 1.0× the fastest peer", "W2 ≤ 1.0×", "W3 ≤ 1.0×"].iter().enumerate() {
        let cells = [AVX512_PEERS[i], ZEN3_PEERS[i]].map(|(workload, file)| {
            let r = [1, 2].map(|t| ratio(file, workload, t));
            assert!(r.iter().all(|&x| x <= 1.0), "{label} {file}: {r:?} is reported as met");
            moonshot += r.iter().filter(|&&x| x <= 0.8).count();
            format!("{:.2} / {:.2} ([file]({file}))", r[0], r[1])
        });
        says(&text, &format!("| {label}, 1 / 2 threads | {} | {} |", cells[0], cells[1]));
    }
    says(&text, &format!("| met (moonshot ≤ 0.8 in {moonshot} of 12 cells) |"));
    // W1's peak memory: svrf's largest pass against the smallest peer's.
    let memory = |file: &str| {
        let rows: Vec<Value> = std::fs::read_to_string(root().join(file))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .filter(|r: &Value| r["workload"] == "nerf-coarse")
            .collect();
        let ours = rows.iter().filter(|r| r["framework"] == "svrf").map(|r| f(&r["peak_rss_kb"]) / 1024.0);
        let peers = rows.iter().filter(|r| r["framework"] != "svrf").filter_map(|r| r["peak_rss_mb"].as_f64());
        let (ours, peers) = (ours.fold(0.0, f64::max), peers.fold(f64::MAX, f64::min));
        assert!(ours < peers, "{file}: {ours} MB against {peers} MB");
        format!("{ours:.0} MB, peers ≥ {:.0} MB", peers.floor())
    };
    says(
        &text,
        &format!("| W1 peak memory ≤ the peers' | {} | {} | met |", memory(AVX512_PEERS[0].1), memory(ZEN3_PEERS[0].1)),
    );
}

#[test]
fn the_step_rows_stand_as_their_files_say() {
    let text = standing();
    // `fast` on AVX-512: the median of three criterion runs' medians.
    let fast_avx512 = json("docs/bench/fast-step-fused-profile-20261222.json");
    let fast_avx512 =
        median(fast_avx512["criterion"]["runs"].as_array().unwrap().iter().map(|r| f(&r["median_ms"])).collect());
    // On Zen 3 since volume rendering is one op: the final commit's nine
    // criterion runs, and its three adversarial runs.
    let (fast_zen3, adv_zen3) = super::readme_volume_op::standing_zen3();
    assert!(fast_avx512 > 40.0 && fast_zen3 <= 40.0, "met on Zen 3 only");
    says(
        &text,
        &format!(
            "| `fast` fit step ≤ 40 ms | {fast_avx512:.3} ms ([file](docs/bench/fast-step-fused-profile-20261222.json)) | {fast_zen3:.3} ms on 2026-12-24, with volume rendering as one op ([file](docs/bench/volume-op-criterion-zen3-20261224.json)) | met on Zen 3 ({:.2}×); the AVX-512 cell ({:.2}×) predates the last two changes |",
            fast_zen3 / 40.0,
            fast_avx512 / 40.0
        ),
    );
    // The adversarial step: criterion on both CPUs.
    let adv_avx512 =
        per_build(&bench_lines("mlp-fused-criterion-20261220.jsonl"), 2, &|r| f(&r["criterion_median_s"]))[1];
    assert!(adv_avx512 <= 1.0 && adv_zen3 <= 1.0, "met on both");
    says(
        &text,
        &format!(
            "{adv_avx512:.3} s ([file](docs/bench/mlp-fused-criterion-20261220.jsonl)) | {adv_zen3:.3} s on 2026-12-24, criterion ([file](docs/bench/volume-op-criterion-zen3-20261224.json)) | met on both (by {:.0} % and {:.0} %) |",
            (1.0 - adv_avx512) * 100.0,
            (1.0 - adv_zen3) * 100.0
        ),
    );
    // The `paper` step: a 6-step fit's seconds a step on AVX-512; on Zen 3
    // criterion's median of three runs with its steps pinned (2–11), and
    // the wide layers' changes' A/B ratios.
    let paper_avx512 =
        per_build(&bench_lines("wide-paper-ab-20261220.jsonl"), 3, &|r| f(&r["fit_seconds"]) / f(&r["steps"]))[1];
    let paper_zen3 = super::readme_paper_rowpass::pinned_median_s();
    let (lo, hi) = super::readme_paper_wide::ab_ratio_range();
    let later = super::readme_paper_wide::later_on_median_s();
    assert!(
        paper_avx512 <= 6.0 && paper_zen3 > 6.0 && later <= 6.0,
        "met on AVX-512, and on Zen 3 only later in a fit"
    );
    says(
        &text,
        &format!(
            "| `paper` fit step ≤ 6 s | {paper_avx512:.2} s ([file](docs/bench/wide-paper-ab-20261220.jsonl)) | {paper_zen3:.3} s on 2026-12-24, criterion, steps 2–11 ([file](docs/bench/paper-step-criterion-steps2-11-zen3-20261224.json)); the day's first two changes took {lo:.2}–{hi:.2}× as long in A/B runs, and steps 5–64 took {later:.2} s with dead rows left out | met on AVX-512 in a quiet hour; on Zen 3 not in criterion's steps 2–11 ({:.2}×), met later in a fit |",
            paper_zen3 / 6.0
        ),
    );
}

#[test]
fn the_sampling_and_views_rows_stand_as_their_files_say() {
    let text = standing();
    let row = |rows: &[super::readme_sweep::Row], knob: &str, value: &str| {
        rows.iter().find(|r| r.knob == knob && r.value == value).unwrap().clone()
    };
    // `fast` at 1000 steps is the sweep's steps row of that value; on Zen 3
    // one sweep of the presets and the steps gives all three numbers.
    let cell = |instant: super::readme_sweep::Row, fast: super::readme_sweep::Row, seconds: f64| {
        assert!(instant.canonical >= 38.0 && fast.novel - instant.novel <= 0.5 && seconds <= 15.0, "met");
        format!("{:.2} dB; {:.2} against {:.2} dB; {seconds:.1} s", instant.canonical, instant.novel, fast.novel)
    };
    let sweep = sweep_rows();
    let timed = row(&csv_rows("docs/results/sweep-presets-20261215/sweep.csv"), "preset", "instant");
    let avx512 = cell(row(&sweep, "preset", "instant"), row(&sweep, "steps", "1000"), timed.seconds);
    let zen3 = csv_rows("docs/results/sweep-presets-steps-zen3-20261223/sweep.csv");
    let zen3_instant = row(&zen3, "preset", "instant");
    let zen3_fast = row(&zen3, "steps", "1000");
    // "Their PSNRs … came out the same to every printed digit on both."
    let printed = |r: &super::readme_sweep::Row| format!("{:.4} {:.4}", r.canonical, r.novel);
    assert_eq!(printed(&zen3_instant), printed(&row(&sweep, "preset", "instant")));
    assert_eq!(printed(&zen3_fast), printed(&row(&sweep, "steps", "1000")));
    let zen3 = cell(zen3_instant.clone(), zen3_fast, zen3_instant.seconds);
    says(&text, &format!("| {avx512} | {zen3} ([file]"));

    let occupancy = |file: &str| {
        let d = json(file);
        let rows = d["rows"].as_array().unwrap().clone();
        let fewer = f(&rows[0]["train_samples_per_ray"]) / f(&rows[1]["train_samples_per_ray"]);
        let gain = f(&rows[1]["held_out_psnr"]) - f(&rows[0]["held_out_psnr"]);
        assert!(fewer >= 4.0 && gain >= -0.2, "met, moonshot too");
        (format!("{fewer:.1}× fewer, {gain:+.2} dB"), f(&rows[0]["fit_seconds"]), f(&rows[1]["fit_seconds"]))
    };
    let (avx512, ..) = occupancy("docs/results/occupancy-five-views-20261215.json");
    let (zen3, every, grid) = occupancy("docs/results/occupancy-five-views-zen3-20261223.json");
    assert_eq!(avx512, zen3, "the same sample counts and PSNRs on both CPUs");
    says(&text, &format!("| {avx512} | {zen3}; the fit {every:.1} → {grid:.1} s ([file]"));

    let views = |file: &str| {
        let d = json(file);
        let after = |bench: &str| f(&d["median_of_passes"][bench]["after"]);
        let (big, small) =
            (after("fit step, 1024 rays from 5 views/800x800"), after("fit step, 1024 rays from 5 views/32x32"));
        assert!(big <= 1.05 * small, "met: {big} against {small} ms");
        format!("{big:.1} against {small:.1} ms")
    };
    let (avx512, zen3) =
        (views("docs/results/bench-issue13-20261215.json"), views("docs/bench/fit-views-zen3-20261223.json"));
    says(&text, &format!("| {avx512} | {zen3} ([file]"));
}

#[test]
fn the_reasons_for_zen_3_match_their_profiles() {
    let text = standing();
    let six = json("docs/bench/avx2-six-rows-20261223.json");
    let in_cache: Vec<f64> = six["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["tile_rows"] == 6)
        .map(|r| f(&r["gflops"]["block_a_by_rows"]))
        .collect();
    let (lo, hi) = (in_cache.iter().cloned().fold(f64::MAX, f64::min), in_cache.iter().cloned().fold(0.0, f64::max));
    says(&text, &format!("{lo:.1}–{hi:.1} GFLOP/s for our thin tile on a block in cache"));
    let p = json("docs/bench/perf-adv-callers-avx2-20261223.json");
    let row = |caller: &str| {
        let rows = p["rows"].as_array().unwrap();
        rows.iter().find(|r| r["caller"].as_str().unwrap().starts_with(caller)).unwrap().clone()
    };
    let tile = |caller: &str| f(&row(caller)["tile_percent"]);
    let (dw, fwd, dx, heads) = (tile("∂W in"), tile("forward"), tile("∂x"), tile("heads'"));
    let thin = dw + fwd + dx + heads;
    let flop: f64 = ["forward", "dW", "dx"].iter().map(|k| f(&p["flop_per_row"][k])).sum();
    let rows = f(&p["rows_per_step"]);
    let gflop = rows * flop / 1e9;
    let cpu_s = thin / 100.0 * f(&p["samples"]) * f(&p["sample_ms"]) / 1e3;
    let rate = f(&p["steps"]) * gflop / cpu_s;
    for what in [
        format!("G's products are {gflop:.1} GFLOP a step ({rows:.0} rows, {flop:.0} FLOP a row"),
        format!("charges {thin:.2} % of the samples to thin tiles (∂W in the block pass {dw:.2} %, the forward {fwd:.2} %, ∂x {dx:.2} %)"),
        format!("and {:.2} % to D's packed products", tile("packed")),
        format!("That is {rate:.1} GFLOP/s a core"),
        format!("G's products alone would take {:.2}–{:.2} s of the 1.0 s", gflop / (2.0 * hi), gflop / (2.0 * lo)),
    ] {
        says(&text, &what);
    }
}

#[test]
fn the_dropped_streamed_stores_match_their_file() {
    let text = standing();
    let d = json("docs/bench/streamed-stores-dropped-20261223.json");
    let steps = d["adversarial_ab"]["steps"].as_array().unwrap();
    let (on, off) =
        (arm_values(steps, "streamed", true, "g_forward"), arm_values(steps, "streamed", false, "g_forward"));
    let (n_on, n_off) = (on.len(), off.len());
    let (on, off) = (median(on), median(off));
    let fits = run_ratios(&d["fit_fast_ab"]["runs"], "streamed_median_ms", "ordinary_median_ms");
    says(
        &text,
        &format!(
            "G's forward took {:.2}× as long ({on:.3} against {off:.3} s, medians of {n_on} and {n_off} steps",
            on / off
        ),
    );
    says(&text, &format!("`fast` step {} and {} in two A/B runs", fits[0], fits[1]));
}

#[test]
fn the_dropped_sub_blocks_match_their_file() {
    let text = standing();
    let d = json("docs/bench/sub-blocks-dropped-20261223.json");
    let fits = run_ratios(&d["fit_fast"]["rounds"], "on_median_ms", "off_median_ms");
    let steps = d["adversarial"]["steps"].as_array().unwrap();
    let backward: Vec<String> = (1..=3)
        .map(|round| {
            let of = |on: bool| -> f64 {
                median(
                    steps
                        .iter()
                        .filter(|s| s["round"] == round && s["sub_blocks"] == on && f(&s["step"]) > 0.0)
                        .map(|s| f(&s["g_backward"]))
                        .collect(),
                )
            };
            format!("{:.2}×", of(true) / of(false))
        })
        .collect();
    says(&text, &format!("took {}, {} and {} as long in three A/B runs", fits[0], fits[1], fits[2]));
    says(&text, &format!("G's backward {}, {} and {}:", backward[0], backward[1], backward[2]));
}

/// The `paper` generator's adversarial steps of 2026-12-23 and the
/// experiment's time computed from them ("Speed", under the paper's method).
#[test]
fn the_paper_adversarial_steps_and_the_estimate_match_their_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let d = json("docs/results/adv-step-paper-avx2-20261223.json");
    let steps = d["steps"].as_array().unwrap();
    let (first, second) = (f(&steps[0]["seconds"]), f(&steps[1]["seconds"]));
    assert!(f(&steps[0]["d_steps"]) == 0.0 && f(&steps[1]["d_steps"]) > 0.0, "only the second step has its D step");
    let gib = f(&d["peak_rss_kb"]) / (1024.0 * 1024.0);
    says(&flat, &format!("took **{first:.1} s** for the first step and **{second:.1} s** for the second"));
    says(&flat, &format!("peak RSS {gib:.1} GiB"));
    let fit = paper_step_zen3_s();
    let (pixel_h, adv_h) = (2400.0 * fit / 3600.0, 400.0 * second / 3600.0);
    says(
        &flat,
        &format!(
            "≈ {:.1} h (pixel and control 2400 × {fit:.2} s = {pixel_h:.1} h, adversarial 400 × {second:.1} s = {adv_h:.1} h)",
            pixel_h + adv_h
        ),
    );
}

/// The chunk trace of the adversarial bullet's last part: how unevenly the
/// two workers' equal chunks end, recomputed from the raw chunk times.
#[test]
fn the_chunk_trace_matches_its_file() {
    let text = standing();
    let d = json("docs/bench/backward-balance-dropped-20261223.json");
    let chunks = |call: &Value| call["chunks"].as_array().unwrap().clone();
    let span = |c: &Value| f(&c["end_ms"]) - f(&c["start_ms"]);
    let calls = d["chunk_trace"]["calls"].as_array().unwrap();
    let (mut slow, mut fast, mut idle, mut total) = (Vec::new(), Vec::new(), 0.0, 0.0);
    for call in calls {
        let mean = |w: i64| {
            let t: Vec<f64> = chunks(call).iter().filter(|c| c["worker"] == w).map(span).collect();
            t.iter().sum::<f64>() / t.len() as f64
        };
        let (a, b) = (mean(0), mean(1));
        slow.push(a.max(b));
        fast.push(a.min(b));
        let wall = chunks(call).iter().map(|c| f(&c["end_ms"])).fold(0.0, f64::max);
        idle += 2.0 * wall - chunks(call).iter().map(span).sum::<f64>();
        total += 2.0 * wall;
    }
    let uneven = slow.iter().zip(&fast).filter(|(s, q)| **s >= 1.2 * **q).count();
    let ratio = median(slow.iter().zip(&fast).map(|(s, q)| s / q).collect());
    says(&text, &format!("In {uneven} of {} calls one worker's chunks took at least 1.2×", calls.len()));
    says(&text, &format!("(median {ratio:.2}×: {:.2} against {:.2} ms)", median(slow), median(fast)));
    says(&text, &format!("sat idle for {:.1} % of those calls' time", 100.0 * idle / total));
}

/// Finer chunks: the traced A/B's idle and call time, and the step's A/B.
#[test]
fn the_dropped_finer_chunks_match_their_file() {
    let text = standing();
    let d = json("docs/bench/backward-balance-dropped-20261223.json");
    let traced = d["finer_chunks_traced"]["steps"].as_array().unwrap();
    let arm = |rows: i64| -> (f64, f64) {
        let steps: Vec<&Value> = traced.iter().filter(|s| s["chunk_rows"] == rows).collect();
        let calls: Vec<&Value> = steps.iter().flat_map(|s| s["calls"].as_array().unwrap()).collect();
        let busy: f64 = calls.iter().map(|c| f(&c["busy_ms"])).sum();
        let wall: f64 = calls.iter().map(|c| f(&c["wall_ms"])).sum();
        (100.0 * (1.0 - busy / (2.0 * wall)), wall / steps.len() as f64)
    };
    let ((fine_idle, fine_wall), (coarse_idle, coarse_wall)) = (arm(4096), arm(16384));
    says(&text, &format!("cut the idle to {fine_idle:.2} % from {coarse_idle:.2} %"));
    says(&text, &format!("({fine_wall:.1} against {coarse_wall:.1} ms a step)"));
    let steps: Vec<&Value> =
        d["finer_chunks_ab"]["steps"].as_array().unwrap().iter().filter(|s| f(&s["step"]) > 0.0).collect();
    let quads: Vec<f64> = steps
        .chunks_exact(4)
        .map(|q| {
            let sum = |fine: bool| q.iter().filter(|s| s["fine"] == fine).map(|s| f(&s["seconds"])).sum::<f64>();
            sum(true) / sum(false)
        })
        .collect();
    says(&text, &format!("median ratio over alternating pairs was {:.2}", median(quads)));
}

/// Pinning (`perf sched` CPU time) and one render for all views (G's forward).
#[test]
fn the_dropped_pinning_and_one_render_match_their_file() {
    let text = standing();
    let d = json("docs/bench/backward-balance-dropped-20261223.json");
    let idle_pct = |k: &str| {
        let p = &d["pinning_sched"][k];
        100.0 * f(&p["idle_cpu_s"]) / (f(&p["idle_cpu_s"]) + f(&p["svrf_cpu_s"]) + f(&p["other_cpu_s"]))
    };
    says(
        &text,
        &format!(
            "left {:.1} % of the CPU time idle, against {:.1} % unpinned",
            idle_pct("pinned"),
            idle_pct("unpinned")
        ),
    );

    let renders = d["one_render_ab"]["steps"].as_array().unwrap();
    let (one, per_view) =
        (arm_values(renders, "one_render", true, "g_forward"), arm_values(renders, "one_render", false, "g_forward"));
    assert_eq!(one.len(), per_view.len());
    let n = one.len();
    says(&text, &format!("{:.3} against {:.3} s, medians of {n} steps each", median(one), median(per_view)));
}

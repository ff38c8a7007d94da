//! The standing table: the latest measurement of each speed target on the
//! two kinds of 2-core VM we measure on, each cell recomputed from its file
//! (a peer ratio is svrf's median step over the fastest peer's median,
//! from interleaved passes: below 1, svrf is faster).

use super::Ctx;
use crate::read::{csv, json, json_lines, median, min_max, num};
use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::path::Path;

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
const FAST_AVX512: &str = "docs/bench/fast-step-fused-profile-20261222.json";
const ZEN3_CRITERION: &str = "docs/bench/volume-op-criterion-zen3-20261224.json";
const ZEN3_CRITERION_COMMIT: &str = "031c360";
const ADV_AVX512: &str = "docs/bench/mlp-fused-criterion-20261220.jsonl";
const PAPER_AVX512: &str = "docs/bench/wide-paper-ab-20261220.jsonl";
const PAPER_ZEN3: &str = "docs/bench/paper-step-criterion-steps2-11-zen3-20261224.json";
const PAPER_ZEN3_AB: &str = "docs/bench/paper-step-wide-ab-zen3-20261224.jsonl";
const PAPER_ZEN3_LATER: &str = "docs/bench/paper-step-dead-long-ab-zen3-20261224.jsonl";
const SWEEP_AVX512: &str = "docs/sweep/sweep.csv";
const SWEEP_AVX512_TIMED: &str = "docs/results/sweep-presets-20261215/sweep.csv";
const SWEEP_ZEN3: &str = "docs/results/sweep-presets-steps-zen3-20261223/sweep.csv";
const OCCUPANCY: [&str; 2] =
    ["docs/results/occupancy-five-views-20261215.json", "docs/results/occupancy-five-views-zen3-20261223.json"];
const VIEWS: [&str; 2] = ["docs/results/bench-speed-targets-20261215.json", "docs/bench/fit-views-zen3-20261223.json"];

/// svrf's median step of `workload` at `threads` in a peer-run file, and the
/// fastest peer's median among those with 3 passes or more.
fn best_peer(root: &Path, file: &str, workload: &str, threads: u64) -> Result<(f64, f64)> {
    let rows = json_lines(root, file)?;
    let of = |fw: &str, mode: &str| -> Vec<f64> {
        rows.iter()
            .filter(|r| {
                r["workload"] == workload && r["threads"] == threads && r["framework"] == fw && r["mode"] == mode
            })
            .filter_map(|r| r["median_ms"].as_f64())
            .collect()
    };
    let ours = median(of("svrf", "rust")).with_context(|| format!("{file}: no svrf rows for {workload}"))?;
    let best = [("torch", "compile"), ("torch", "eager"), ("jax", "jit")]
        .iter()
        .filter_map(|&(f, m)| {
            let v = of(f, m);
            (v.len() >= 3).then(|| median(v).ok()).flatten()
        })
        .fold(f64::MAX, f64::min);
    if best == f64::MAX {
        bail!("{file}: no peer with 3 passes for {workload}");
    }
    Ok((ours, best))
}

/// The median over one build's rounds (`old` or `new`) of an A/B file.
fn build_median(rows: &[Value], build: &str, value: impl Fn(&Value) -> Result<f64>) -> Result<f64> {
    median(rows.iter().filter(|r| r["build"] == build).map(value).collect::<Result<Vec<_>>>()?)
}

fn runs_median(v: &Value, key: &str) -> Result<f64> {
    let runs = v.as_array().context("runs")?;
    median(runs.iter().map(|r| num(r, key)).collect::<Result<Vec<_>>>()?)
}

struct SweepRow {
    seconds: f64,
    canonical: f64,
    novel: f64,
}

fn sweep_row(root: &Path, rel: &str, knob: &str, value: &str) -> Result<SweepRow> {
    let (header, rows) = csv(root, rel)?;
    let col = |n: &str| header.iter().position(|h| h == n).with_context(|| format!("{rel}: no column {n}"));
    let (s, c, n) = (col("seconds")?, col("canonical_psnr")?, col("novel_psnr")?);
    let row =
        rows.iter().find(|r| r[0] == knob && r[1] == value).with_context(|| format!("{rel}: no {knob}={value}"))?;
    let f = |i: usize| row[i].parse::<f64>().with_context(|| format!("{rel}: {knob}={value}"));
    Ok(SweepRow { seconds: f(s)?, canonical: f(c)?, novel: f(n)? })
}

fn met(ok: bool) -> &'static str {
    if ok {
        "met"
    } else {
        "not met"
    }
}

/// The standing table.
pub fn standing(ctx: &Ctx) -> Result<String> {
    let root = ctx.root.as_path();
    let file = |rel: &str| format!("([file]({}))", ctx.link(rel));
    let mut out = String::from(
        "| target | AVX-512 VM (Intel Xeon) | Zen 3 VM (AMD EPYC, AVX2) | standing |\n|---|---|---|---|\n",
    );

    let mut moonshot = 0;
    let mut all_met = true;
    for (i, label) in ["W1 ≤ 1.0× the fastest peer", "W2 ≤ 1.0×", "W3 ≤ 1.0×"].iter().enumerate() {
        let mut cells = Vec::new();
        for (workload, rel) in [AVX512_PEERS[i], ZEN3_PEERS[i]] {
            let mut r = [0.0; 2];
            for (k, t) in [1, 2].into_iter().enumerate() {
                let (ours, best) = best_peer(root, rel, workload, t)?;
                r[k] = ours / best;
            }
            all_met &= r.iter().all(|&x| x <= 1.0);
            moonshot += r.iter().filter(|&&x| x <= 0.8).count();
            cells.push(format!("{:.2} / {:.2} {}", r[0], r[1], file(rel)));
        }
        out += &format!("| {label}, 1 / 2 threads | {} | {} | {} |\n", cells[0], cells[1], met(all_met));
    }
    out = out.trim_end_matches(" |\n").to_string() + &format!(" (moonshot ≤ 0.8 in {moonshot} of 12 cells) |\n");

    let memory = |rel: &str| -> Result<(f64, f64)> {
        let rows: Vec<Value> = json_lines(root, rel)?.into_iter().filter(|r| r["workload"] == "nerf-coarse").collect();
        let ours = rows.iter().filter(|r| r["framework"] == "svrf").filter_map(|r| r["peak_rss_kb"].as_f64());
        let peers = rows.iter().filter(|r| r["framework"] != "svrf").filter_map(|r| r["peak_rss_mb"].as_f64());
        Ok((ours.map(|kb| kb / 1024.0).fold(0.0, f64::max), peers.fold(f64::MAX, f64::min)))
    };
    let (m1, m2) = (memory(AVX512_PEERS[0].1)?, memory(ZEN3_PEERS[0].1)?);
    out += &format!(
        "| W1 peak memory ≤ the peers' | {:.0} MB, peers ≥ {:.0} MB {} | {:.0} MB, peers ≥ {:.0} MB {} | {} |\n",
        m1.0,
        m1.1.floor(),
        file(AVX512_PEERS[0].1),
        m2.0,
        m2.1.floor(),
        file(ZEN3_PEERS[0].1),
        met(m1.0 < m1.1 && m2.0 < m2.1)
    );

    let zen3 = json(root, ZEN3_CRITERION)?;
    let fast_avx512 = runs_median(&json(root, FAST_AVX512)?["criterion"]["runs"], "median_ms")?;
    let fast_sets: Vec<f64> = zen3["fast_sets"]
        .as_array()
        .context("fast_sets")?
        .iter()
        .filter(|s| s["commit"] == ZEN3_CRITERION_COMMIT)
        .flat_map(|s| s["runs"].as_array().into_iter().flatten().filter_map(|r| r["median_ms"].as_f64()))
        .collect();
    let fast_zen3 = median(fast_sets)?;
    out += &format!(
        "| `fast` fit step ≤ 40 ms | {fast_avx512:.3} ms ({:.2}×, 2026-12-22) {} | {fast_zen3:.3} ms ({:.2}×, 2026-12-24) {} | {} on AVX-512, {} on Zen 3 |\n",
        fast_avx512 / 40.0,
        file(FAST_AVX512),
        fast_zen3 / 40.0,
        file(ZEN3_CRITERION),
        met(fast_avx512 <= 40.0),
        met(fast_zen3 <= 40.0),
    );

    let adv_avx512 = build_median(&json_lines(root, ADV_AVX512)?, "new", |r| num(r, "criterion_median_s"))?;
    let adv = zen3["adversarial"].as_array().context("adversarial")?;
    let adv = adv.iter().find(|a| a["commit"] == ZEN3_CRITERION_COMMIT).context("adversarial at the commit")?;
    let adv_zen3 = runs_median(&adv["runs"], "median_s")?;
    out += &format!(
        "| adversarial step, `fast`, batch 16, R1 on, ≤ 1.0 s | {adv_avx512:.3} s {} | {adv_zen3:.3} s {} | {} on AVX-512, {} on Zen 3 |\n",
        file(ADV_AVX512),
        file(ZEN3_CRITERION),
        met(adv_avx512 <= 1.0),
        met(adv_zen3 <= 1.0),
    );

    let paper_avx512 =
        build_median(&json_lines(root, PAPER_AVX512)?, "new", |r| Ok(num(r, "fit_seconds")? / num(r, "steps")?))?;
    let paper_zen3 = runs_median(&json(root, PAPER_ZEN3)?["runs"], "median_s")?;
    let ratios: Vec<f64> = json_lines(root, PAPER_ZEN3_AB)?
        .iter()
        .filter(|l| l["kernel"] != "FusedHeads")
        .map(|r| Ok(num(r, "on_median_ms")? / num(r, "off_median_ms")?))
        .collect::<Result<_>>()?;
    let (lo, hi) = min_max(&ratios);
    let later = json_lines(root, PAPER_ZEN3_LATER)?;
    let later = num(later.first().context("the long A/B")?, "on_median_ms")? / 1e3;
    out += &format!(
        "| `paper` fit step ≤ 6 s | {paper_avx512:.2} s {} | {paper_zen3:.3} s ({:.2}×), criterion's steps 2–11 {}; steps 5–64 of a fit {later:.2} s {}; the last two changes' A/B ratios {lo:.2}–{hi:.2}× {} | {} on AVX-512; on Zen 3 {} in steps 2–11, {} later in a fit |\n",
        file(PAPER_AVX512),
        paper_zen3 / 6.0,
        file(PAPER_ZEN3),
        file(PAPER_ZEN3_LATER),
        file(PAPER_ZEN3_AB),
        met(paper_avx512 <= 6.0),
        met(paper_zen3 <= 6.0),
        met(later <= 6.0),
    );

    let instant = |rel: &str, timed: &str| -> Result<(String, bool)> {
        let (i, f) = (sweep_row(root, rel, "preset", "instant")?, sweep_row(root, rel, "steps", "1000")?);
        let seconds = sweep_row(root, timed, "preset", "instant")?.seconds;
        let ok = i.canonical >= 38.0 && f.novel - i.novel <= 0.5 && seconds <= 15.0;
        Ok((
            format!("{:.2} dB; {:.2} against {:.2} dB; {seconds:.1} s {}", i.canonical, i.novel, f.novel, file(timed)),
            ok,
        ))
    };
    let (a, a_ok) = instant(SWEEP_AVX512, SWEEP_AVX512_TIMED)?;
    let (z, z_ok) = instant(SWEEP_ZEN3, SWEEP_ZEN3)?;
    out += &format!(
        "| `instant`: canonical ≥ 38 dB, novel within 0.5 dB of `fast`, ≤ 15 s | {a} | {z} | {} |\n",
        met(a_ok && z_ok)
    );

    let occupancy = |rel: &str| -> Result<(String, bool)> {
        let d = json(root, rel)?;
        let (every, grid) = (&d["rows"][0], &d["rows"][1]);
        let fewer = num(every, "train_samples_per_ray")? / num(grid, "train_samples_per_ray")?;
        let gain = num(grid, "held_out_psnr")? - num(every, "held_out_psnr")?;
        let (s0, s1) = (num(every, "fit_seconds")?, num(grid, "fit_seconds")?);
        Ok((
            format!("{fewer:.1}× fewer, {gain:+.2} dB; the fit {s0:.1} → {s1:.1} s {}", file(rel)),
            fewer >= 2.0 && gain >= -0.2,
        ))
    };
    let (a, a_ok) = occupancy(OCCUPANCY[0])?;
    let (z, z_ok) = occupancy(OCCUPANCY[1])?;
    out +=
        &format!("| occupancy grid: ≥ 2× fewer samples a ray at ≤ 0.2 dB loss | {a} | {z} | {} |\n", met(a_ok && z_ok));

    let views = |rel: &str| -> Result<(String, bool)> {
        let d = json(root, rel)?;
        let after = |b: &str| num(&d["median_of_passes"][b], "after");
        let big = after("fit step, 1024 rays from 5 views/800x800")?;
        let small = after("fit step, 1024 rays from 5 views/32x32")?;
        Ok((format!("{big:.1} against {small:.1} ms {}", file(rel)), big <= 1.05 * small))
    };
    let (a, a_ok) = views(VIEWS[0])?;
    let (z, z_ok) = views(VIEWS[1])?;
    out += &format!("| `svrf fit --views` on 800×800 as fast as on 32×32 | {a} | {z} | {} |\n", met(a_ok && z_ok));
    Ok(out)
}

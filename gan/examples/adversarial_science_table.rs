//! The adversarial-science experiment's table from its
//! committed per-car result files, `DIR/<variant>-s<seed>/<car>/<run>.json`
//! (written by `scripts/experiment-adversarial-science.sh`): mean ± std per
//! row over (car, seed) pairs, and the paired difference against (a′) with
//! its 95 % t interval. Writes OUT.json and prints the markdown table.
//!
//! `cargo run --release -p gan --features examples --example adversarial_science_table -- docs/results/adversarial-science docs/results/adversarial-science.json`

use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// (row label, variant folder, run file).
const ROWS: [(&str, &str, &str); 6] = [
    ("(a) pixel, 2000 steps", "b", "pixel"),
    ("(a′) pixel, (b)'s steps", "b", "pixel_same_steps"),
    ("(b) pixel + adversarial, unposed D (the paper's method)", "b", "adversarial"),
    ("(b+pose) pose-aware D", "bpose", "adversarial"),
    ("(b) own-car pairing (before the fix)", "bowncar", "adversarial"),
    ("(b) eq. (3) read literally", "bliteral", "adversarial"),
];

/// (column label, JSON field).
const COLUMNS: [(&str, &str); 8] = [
    ("0° PSNR (supervised)", "canonical_psnr"),
    ("180° PSNR (supervised, mirror)", "supervised_psnr"),
    ("novel PSNR (45/90/225/270°)", "novel_psnr"),
    ("novel SSIM", "novel_ssim"),
    ("novel IoU", "novel_iou"),
    ("width 90°/270° ÷ 0°", "width_ratio"),
    ("novel colour error", "novel_colour_error"),
    ("seconds", "seconds"),
];

/// Two-sided 95 % Student t quantile for `df` degrees of freedom.
fn t95(df: usize) -> f64 {
    const T: [f64; 15] =
        [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131];
    match df {
        0 => f64::NAN,
        1..=15 => T[df - 1],
        16..=25 => 2.086,
        26..=40 => 2.042,
        _ => 1.96,
    }
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = if v.len() > 1 { (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { f64::NAN };
    (m, s)
}

/// (car, seed) → run JSON, for one variant and run.
fn runs(dir: &Path, variant: &str, run: &str) -> BTreeMap<(String, String), Value> {
    let mut out = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return out };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some((v, seed)) = name.rsplit_once("-s") else { continue };
        if v != variant {
            continue;
        }
        for car in std::fs::read_dir(e.path()).into_iter().flatten().flatten() {
            let f = car.path().join(format!("{run}.json"));
            if let Ok(text) = std::fs::read_to_string(&f) {
                let doc: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
                out.insert((car.file_name().to_string_lossy().to_string(), seed.to_string()), doc);
            }
        }
    }
    out
}

fn field(doc: &Value, key: &str) -> f64 {
    doc.get(key).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

fn main() {
    autodiff::set_threads(2);
    let args: Vec<String> = std::env::args().collect();
    let (dir, out) = (Path::new(args.get(1).expect("DIR")), args.get(2).expect("OUT.json"));
    let control = runs(dir, "b", "pixel_same_steps");
    let mut rows = Vec::new();
    let mut md = String::from("| run | n |");
    for (c, _) in COLUMNS {
        md += &format!(" {c} |");
    }
    md += " novel PSNR − (a′), 95 % CI |\n|---|---|";
    md += &"---|".repeat(COLUMNS.len() + 1);
    md += "\n";
    for (label, variant, run) in ROWS {
        let r = runs(dir, variant, run);
        if r.is_empty() {
            continue;
        }
        let mut cols = serde_json::Map::new();
        md += &format!("| {label} | {} |", r.len());
        for (_, key) in COLUMNS {
            let (m, s) = mean_std(&r.values().map(|d| field(d, key)).collect::<Vec<_>>());
            cols.insert(key.into(), json!({"mean": m, "std": s}));
            md += &if s.is_finite() { format!(" {m:.3} ± {s:.3} |") } else { format!(" {m:.3} |") };
        }
        // Paired with (a′) on the same car and seed.
        let diffs: Vec<f64> = r
            .iter()
            .filter_map(|(k, d)| control.get(k).map(|c| field(d, "novel_psnr") - field(c, "novel_psnr")))
            .filter(|x| x.is_finite())
            .collect();
        let (dm, ds) = mean_std(&diffs);
        let half = t95(diffs.len().saturating_sub(1)) * ds / (diffs.len() as f64).sqrt();
        md += &if run == "adversarial" && half.is_finite() {
            format!(" {dm:+.2} dB [{:+.2}, {:+.2}] (n = {}) |\n", dm - half, dm + half, diffs.len())
        } else if run == "adversarial" {
            format!(" {dm:+.2} dB (n = {}) |\n", diffs.len())
        } else {
            " |\n".into()
        };
        let pairs: Vec<String> = r.keys().map(|(car, seed)| format!("{car} seed {seed}")).collect();
        rows.push(json!({"run": label, "variant": variant, "file": run, "n": r.len(), "pairs": pairs, "metrics": cols,
            "novel_psnr_minus_control": {"mean": dm, "std": ds, "ci95": [dm - half, dm + half], "n": diffs.len()}}));
    }
    let doc = json!({
        "what": "the adversarial-science experiment: fast preset, (a) 2000 pixel steps, (a′) and (b) 200 steps at batch 8, symmetry on; novel views are 45/90/225/270° (no loss saw them)",
        "command": format!("scripts/experiment-adversarial-science.sh, then cargo run --release -p gan --features examples --example adversarial_science_table -- {} {out}", dir.display()),
        "seeds": "car k of seed s uses s + k (s = 0, 100)",
        "commit": std::env::var("SVRF_COMMIT").unwrap_or_default(),
        "date": std::env::var("SVRF_DATE").unwrap_or_default(),
        "rows": rows,
        "markdown": md,
    });
    std::fs::write(out, serde_json::to_string_pretty(&doc).expect("json")).expect("write");
    print!("{md}");
}

//! The README's sweep and sample-count numbers come from their files:
//! the occupancy grid's table (docs/results/occupancy-five-views-20261215.json),
//! the step benches (docs/results/bench-steps-20261215.json) and the sweep's
//! tables (docs/sweep/sweep.csv).

use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).unwrap()
}

/// The README's text from the heading `from` to the next heading of its level.
fn section(text: &str, from: &str) -> String {
    let start = text.find(from).unwrap_or_else(|| panic!("README lacks {from:?}"));
    let level = from.split(' ').next().unwrap();
    let rest = &text[start + from.len()..];
    let end = rest.find(&format!("\n{level} ")).unwrap_or(rest.len());
    rest[..end].to_string()
}

#[test]
fn the_occupancy_table_matches_its_result_file() {
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("docs/results/occupancy-five-views-20261215.json")).unwrap(),
    )
    .unwrap();
    let rows = doc["rows"].as_array().unwrap();
    let text = section(&readme(), "### Fewer samples: the occupancy grid");
    let num = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
    for r in rows {
        let cells = format!(
            "| {:.1} | {:.1} s | {:.2} dB | {:.1} | {:.3} s |",
            num(r, "train_samples_per_ray"),
            num(r, "fit_seconds"),
            num(r, "held_out_psnr"),
            num(r, "render_samples_per_ray"),
            num(r, "render_seconds")
        );
        assert!(text.contains(&cells), "README lacks {cells:?} ({})", r["variant"]);
    }
    let (full, grid) = (&rows[0], &rows[1]);
    let fewer = num(full, "train_samples_per_ray") / num(grid, "train_samples_per_ray");
    let gain = num(grid, "held_out_psnr") - num(full, "held_out_psnr");
    // The target: ≥ 2× fewer samples at ≤ 0.2 dB loss.
    assert!(fewer >= 2.0 && gain >= -0.2, "{fewer:.2}× fewer, {gain:+.2} dB");
    for quote in [
        format!("{fewer:.1}× fewer samples a ray, at {gain:+.2} dB"),
        format!("same fit scores {:.2} dB", num(grid, "held_out_psnr_rendered_without_grid")),
        format!("{:.1} % of the cells stay occupied", 100.0 * num(grid, "occupied_cells")),
        format!("{:.1}× fewer", num(full, "render_samples_per_ray") / num(grid, "render_samples_per_ray")),
    ] {
        assert!(text.contains(&quote), "README lacks {quote:?}");
    }
}

/// One row of sweep.csv by knob and value.
#[derive(Clone)]
pub(super) struct Row {
    pub knob: String,
    pub value: String,
    pub seconds: f64,
    pub canonical: f64,
    pub novel: f64,
}

/// The cells of one CSV line; quoted cells may hold commas.
fn split_csv(line: &str) -> Vec<String> {
    let (mut cells, mut cell, mut quoted) = (Vec::new(), String::new(), false);
    for ch in line.chars() {
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => cells.push(std::mem::take(&mut cell)),
            _ => cell.push(ch),
        }
    }
    cells.push(cell);
    cells
}

pub(super) fn sweep_rows() -> Vec<Row> {
    csv_rows("docs/sweep/sweep.csv")
}

pub(super) fn csv_rows(file: &str) -> Vec<Row> {
    let csv = std::fs::read_to_string(root().join(file)).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (s, c, n) = (col("seconds"), col("canonical_psnr"), col("novel_psnr"));
    lines
        .map(|l| {
            let cells = split_csv(l);
            let f = |i: usize| cells[i].parse::<f64>().unwrap();
            Row { knob: cells[0].clone(), value: cells[1].clone(), seconds: f(s), canonical: f(c), novel: f(n) }
        })
        .collect()
}

/// Every PSNR of the sweep's tables is its row's in sweep.csv, and every
/// "time × base" its fit time over the base point's.
#[test]
fn the_sweep_tables_match_sweep_csv() {
    let rows = sweep_rows();
    let text = section(&readme(), "## What accuracy costs in time");
    let base = rows.iter().find(|r| r.knob == "base").unwrap();
    let quote = format!("{:.1} s, canonical {:.2} dB, novel {:.2} dB", base.seconds, base.canonical, base.novel);
    assert!(text.contains(&quote), "README lacks the base point {quote:?}");
    for r in &rows {
        for v in [r.canonical, r.novel] {
            let cell = format!("{v:.2}");
            assert!(text.contains(&cell), "README lacks {} = {}: {cell}", r.knob, r.value);
        }
        let ratio = format!("{:.2}", r.seconds / base.seconds);
        assert!(r.knob == "base" || r.knob == "preset" || text.contains(&ratio), "README lacks {}: × {ratio}", r.knob);
    }
    let instant = rows.iter().find(|r| r.knob == "preset" && r.value == "instant").unwrap();
    let fast = rows.iter().find(|r| r.knob == "steps" && r.value == "1000").unwrap();
    let line = format!(
        "| `instant` | hash grid 12×2, 1×64, occupancy grid, 32 samples, 512 rays, 1000 steps | **{:.1} s** | {:.2} / {:.2} dB |",
        instant.seconds, instant.canonical, instant.novel
    );
    assert!(text.contains(&line), "README lacks {line:?}");
    let fast_line = format!("| {:.1} s | {:.2} / {:.2} dB |", fast.seconds, fast.canonical, fast.novel);
    assert!(text.contains(&fast_line), "README lacks {fast_line:?}");
}

/// The end-to-end step table against its criterion medians.
#[test]
fn the_step_table_matches_its_bench_file() {
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("docs/results/bench-steps-20261215.json")).unwrap())
            .unwrap();
    let ms = |group: &str, bench: &str| {
        let rows = doc["rows"].as_array().unwrap();
        let r = rows.iter().find(|r| r["group"].as_str().unwrap().starts_with(group) && r["bench"] == bench);
        r.unwrap_or_else(|| panic!("no bench {group}/{bench}"))["median_ms"].as_f64().unwrap()
    };
    let text = section(&readme(), "### The end-to-end steps after items 2 and 3");
    let (views, grid) = (
        ms("fit step, 1024 rays from 5", "32x32"),
        ms("fit step, 1024 rays from 5", "5 views of car 2 at 32x32, occupancy grid active"),
    );
    for cell in [
        format!("| {:.1} ms | ≤ 40 ms: not met |", ms("fit step 32x32", "fast")),
        format!("| {grid:.1} ms | {:.2}× of the row above |", grid / views),
        format!(
            "| `instant` fit step, 512 rays, grid active | {:.1} ms |",
            ms("fit step 32x32", "instant (512 rays, grid active)")
        ),
        format!("| {:.2} s | ≤ 1.0 s: not met", ms("adversarial_step", "fast") / 1e3),
        format!("| {:.2} s | ≤ 6 s: not met |", ms("fit step 32x32", "paper") / 1e3),
    ] {
        assert!(text.contains(&cell), "README lacks {cell:?}");
    }
}

/// The `instant` re-measurement after the finiteness-check fix: its time is
/// the README's, and its PSNRs are the full sweep's to the last digit (the
/// fix changed no arithmetic).
#[test]
fn the_instant_re_measurement_matches_its_file_and_the_sweep() {
    let find = |rows: Vec<Row>| rows.into_iter().find(|r| r.knob == "preset" && r.value == "instant").unwrap();
    let (again, sweep) = (find(csv_rows("docs/results/sweep-presets-20261215/sweep.csv")), find(sweep_rows()));
    assert_eq!((again.canonical, again.novel), (sweep.canonical, sweep.novel), "the same arithmetic");
    assert!(again.seconds <= 15.0, "the issue's target: {:.1} s", again.seconds);
    let text = readme();
    let quote = format!("`svrf sweep --only preset` measured **{:.1} s** (target ≤ 15 s;", again.seconds);
    assert!(text.contains(&quote), "README lacks {quote:?}");
    let quote = format!("re-measured it at {:.1} s, with the same PSNRs", again.seconds);
    assert!(text.contains(&quote), "README lacks {quote:?}");
}

//! The README's prior section (issue 12) comes from files: every table row
//! below is rebuilt from the committed result file it cites.

use serde_json::Value;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).unwrap()
}

fn json(rel: &str) -> Value {
    let path = root().join(rel);
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

fn f(r: &Value, k: &str) -> f64 {
    r[k].as_f64().unwrap_or(f64::NAN)
}

fn sd(r: &Value, k: &str) -> f64 {
    r["std"][k].as_f64().unwrap_or(f64::NAN)
}

/// A `svrf experiment compare` row, as the README's comparison tables print it.
fn compare_row(name: &str, r: &Value) -> String {
    format!(
        "| `{name}` | {:.2} | {:.2} ± {:.2} | {:.3} | {:.3} ± {:.3} | {:.2} ({:.2}) | {:.3} ({:.3}) | {:.1} |",
        f(r, "canonical_psnr"),
        f(r, "novel_psnr"),
        sd(r, "novel_psnr"),
        f(r, "novel_ssim"),
        f(r, "novel_iou"),
        sd(r, "novel_iou"),
        f(r, "width_ratio"),
        f(r, "truth_width_ratio"),
        f(r, "colour_error"),
        f(r, "truth_colour_error"),
        f(r, "seconds_per_car")
    )
}

fn assert_compare_rows(dir: &str, cars: u64) {
    let doc = json(&format!("{dir}/summary.json"));
    let run = json(&format!("{dir}/run.json"));
    assert!(run["command"].as_str().unwrap().starts_with("svrf experiment compare"), "{dir}");
    assert_eq!(doc["cars"], cars, "{dir}");
    let text = readme();
    let methods = doc["methods"].as_object().unwrap();
    assert!(methods.len() >= 2, "{dir}: {methods:?}");
    for (name, r) in methods {
        let row = compare_row(name, r);
        assert!(text.contains(&row), "README lacks the {dir} row {row}");
    }
}

/// The comparison on the priors' 10 held-out cars, and the training times
/// against the shipped model cards.
#[test]
fn the_prior_comparison_table_matches_its_result_files() {
    assert_compare_rows("docs/results/compare-full-20261215", 10);
    let text = readme();
    // The whole run, every row from a fresh dataset, against the 75-min budget.
    let run = json("docs/results/compare-full-20261215/run.json");
    let wall = run["wall_clock_s"].as_f64().unwrap();
    assert!(wall <= 75.0 * 60.0, "{wall} s");
    assert!(
        text.contains(&format!("It took {wall:.0} s ({:.0} min) on 2 cores", wall / 60.0)),
        "README lacks the wall clock"
    );
    assert_eq!(json("docs/results/compare-full-20261215/summary.json")["methods"].as_object().unwrap().len(), 7);
    // The paper-length per-scene fit on the same cars, quoted beside it.
    let long = &json("docs/results/compare-20261215/summary.json")["methods"]["pixel"];
    let quote = format!(
        "give novel {:.2} dB\nand IoU {:.3}, with canonical {:.2} dB in {:.1} s per car",
        f(long, "novel_psnr"),
        f(long, "novel_iou"),
        f(long, "canonical_psnr"),
        f(long, "seconds_per_car")
    );
    assert!(text.contains(&quote), "README lacks {quote:?}");
    // The CS236 prior's cost alone on the machine, against the 30-min budget.
    let speed = json("docs/results/cs236-speed-20261215.json");
    let (steps, secs) = (speed["steps"].as_f64().unwrap(), speed["trainer_wall_s"].as_f64().unwrap());
    let per_step = secs / steps;
    let line = format!(
        "{per_step:.3} s a step ({steps} steps in {secs} s), so 3000 steps take about {:.0} s",
        3000.0 * per_step
    );
    assert!(text.contains(&line), "README lacks {line:?}");
    assert!(3000.0 * per_step <= 1800.0);
    for (card, line) in [("prior-pixel.md", "4000 steps in 1554 s"), ("prior-global.md", "8000 steps in 1127 s")] {
        let card_text = std::fs::read_to_string(root().join("models").join(card)).unwrap();
        let (steps, secs) = line.split_once(" steps in ").unwrap();
        assert!(card_text.contains(&format!("Steps: {steps}; wall time {secs}")), "{card}: {line}");
        assert!(text.contains(line), "README lacks {line:?}");
    }
}

/// The four Kenney GLB cars (out of distribution).
#[test]
fn the_kenney_table_matches_its_result_file() {
    assert_compare_rows("docs/results/compare-kenney-20261215", 4);
}

/// The input-pose study (future work 2): 30° and 45° beside the 0° rows.
#[test]
fn the_input_pose_table_matches_its_result_files() {
    let text = readme();
    let zero = json("docs/results/compare-20261215/summary.json");
    let mut rows = 0;
    for (pose, doc) in [
        (0, zero),
        (30, json("docs/results/input-pose-20261215/deg30.json")),
        (45, json("docs/results/input-pose-20261215/deg45.json")),
    ] {
        for m in ["prior-global-feedforward", "prior-pixel-feedforward", "prior-finetune"] {
            let r = &doc["methods"][m];
            let row = format!(
                "| {pose}° | `{m}` | {:.2} | {:.2} | {:.3} | {:.2} ({:.2}) |",
                f(r, "canonical_psnr"),
                f(r, "novel_psnr"),
                f(r, "novel_iou"),
                f(r, "width_ratio"),
                f(r, "truth_width_ratio")
            );
            assert!(text.contains(&row), "README lacks the input-pose row {row}");
            rows += 1;
        }
    }
    assert_eq!(rows, 9);
}

/// What more data buys at equal compute (future work 1), and the held-out kind.
#[test]
fn the_data_scaling_table_matches_its_result_files() {
    let text = readme();
    let dir = "docs/results/prior-data-20261215";
    for (name, cars, views, on) in [
        ("g317x6", 317, 6, "cars1010"),
        ("g1000x6", 1000, 6, "cars1010"),
        ("g317x24", 317, 24, "cars1010"),
        ("g317x6", 317, 6, "vans"),
        ("novan317x6", 317, 6, "vans"),
    ] {
        let r = &json(&format!("{dir}/{name}-on-{on}.json"))["methods"]["prior-global-feedforward"];
        let row = format!(
            "| `{name}` | {cars} | {views} | {on} | {:.2} | {:.2} ± {:.2} | {:.3} ± {:.3} | {:.2} ({:.2}) |",
            f(r, "canonical_psnr"),
            f(r, "novel_psnr"),
            sd(r, "novel_psnr"),
            f(r, "novel_iou"),
            sd(r, "novel_iou"),
            f(r, "width_ratio"),
            f(r, "truth_width_ratio")
        );
        assert!(text.contains(&row), "README lacks the data row {row}");
        let card = std::fs::read_to_string(root().join(dir).join(format!("{name}.md"))).unwrap();
        assert!(card.contains(&format!("{cars} train cars")) && card.contains("Steps: 4000;"), "{name}'s card");
    }
}

/// The photo stand-ins (white-background renders of the GLB cars).
#[test]
fn the_photo_stand_in_line_matches_its_result_file() {
    let doc = json("docs/results/photo-standins-20261215/summary.json");
    let m = &doc["mean"];
    let line = format!(
        "feed-forward {:.2} dB / IoU {:.3}, fine-tuned {:.2} dB / IoU {:.3} ({:.0} s each)",
        f(&m["feedforward"], "novel_psnr"),
        f(&m["feedforward"], "novel_iou"),
        f(&m["finetune"], "novel_psnr"),
        f(&m["finetune"], "novel_iou"),
        f(&m["finetune"], "seconds")
    );
    assert_eq!(doc["photos"], 8);
    assert!(readme().contains(&line), "README lacks {line:?}");
}

/// The drawings section (issue 15): the 12 doodles' table and its summary,
/// the sketch-against-photo comparison and the sketch prior's training time.
#[test]
fn the_drawings_section_matches_its_result_files() {
    let text = readme();
    let doc = json("docs/results/drawings-20261215.json");
    let rows = doc["drawings"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    let mut table = String::from(
        "| drawing | size | stroke px | colours | width ratio, feed-forward | side IoU | width ratio, fine-tuned | side IoU | s |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let (ff, ft) = (&r["feedforward"], &r["finetuned"]);
        table += &format!(
            "| {} | {}×{} | {:.1} | {} | {:.2} | {:.3} | {:.2} | {:.3} | {:.1} |\n",
            r["drawing"].as_str().unwrap(),
            r["size"][0],
            r["size"][1],
            f(r, "stroke_px"),
            r["colours"].as_str().unwrap(),
            f(ff, "width_ratio"),
            f(ff, "silhouette_iou"),
            f(ft, "width_ratio"),
            f(ft, "silhouette_iou"),
            f(ft, "seconds"),
        );
    }
    assert!(text.contains(&table), "README lacks the doodle table:\n{table}");
    let narrow = |k: &str| rows.iter().filter(|r| f(&r[k], "width_ratio") < 0.8).count();
    let mut secs: Vec<f64> = rows.iter().map(|r| f(&r["finetuned"], "seconds")).collect();
    secs.sort_by(f64::total_cmp);
    let (median, max) = ((secs[5] + secs[6]) / 2.0, secs[11]);
    let line = format!(
        "{}/12 feed-forward and {}/12 fine-tuned are narrower from the front than 0.8. Fine-tuning takes {median:.1} s (median; at most {max:.1} s)",
        narrow("feedforward"),
        narrow("finetuned")
    );
    assert!(text.contains(&line), "README lacks {line:?}");
    assert!(max <= 60.0, "the 60-s budget per drawing");
    for dir in ["docs/results/compare-sketch-20261215", "docs/results/compare-photo-20261215"] {
        assert_compare_rows(dir, 10);
    }
    let card = std::fs::read_to_string(root().join("models/prior-sketch.md")).unwrap();
    assert!(card.contains("Steps: 4000; wall time 833 s"));
    assert!(text.contains("Training: 4000 steps in 833 s on 2 cores"), "README lacks the sketch prior's time");
}

//! The held-out evaluation's tables (`svrf experiment compare --set …`):
//! one summary a block, the priors beside the three baselines.

use super::Ctx;
use crate::read::json;
use anyhow::{Context, Result};
use serde_json::Value;

/// The report order: priors first, then the baselines.
const ORDER: [&str; 7] = [
    "prior-global-feedforward",
    "prior-pixel-feedforward",
    "prior-cs236",
    "prior-finetune",
    "shuffled-input",
    "nearest-train-car",
    "mean-car",
];

/// A number, `—` when it is missing or null (a row that did not run or measured nothing).
fn cell(v: &Value, key: &str, digits: usize) -> String {
    v.get(key).and_then(Value::as_f64).map_or("—".into(), |x| format!("{x:.digits$}"))
}

/// `heldout-table FILE`: with one input pose, a row a method; with many, a
/// row a pose and a novel-IoU column a method.
pub fn table(ctx: &Ctx, rel: &str) -> Result<String> {
    let s = json(&ctx.root, rel)?;
    let poses = s["poses"].as_array().with_context(|| format!("{rel}: no poses"))?;
    let cars = s["cars"].as_array().map_or(0, Vec::len);
    // Each group once, in the order the cars first show it.
    let mut groups: Vec<&str> = Vec::new();
    for g in s["cars"].as_array().into_iter().flatten().filter_map(|c| c["group"].as_str()) {
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    let mut out = format!(
        "The {} set, {} split: {cars} cars ({}); mean silhouette IoU to the nearest training car {}.\n\n",
        s["set"].as_str().unwrap_or("?"),
        s["split"].as_str().unwrap_or("?"),
        groups.join(", "),
        cell(&s, "mean_nearest_train_iou", 3)
    );
    let present: Vec<&str> =
        ORDER.iter().copied().filter(|m| poses.iter().any(|p| p["methods"].get(*m).is_some())).collect();
    if poses.len() == 1 {
        let p = &poses[0];
        out += &format!(
            "Input at azimuth {}°, elevation {}°; novel views: the evaluation angles it does not show.\n\n",
            p["pose"]["azimuth_deg"], p["pose"]["elevation_deg"]
        );
        out += "| method | novel PSNR | novel IoU | width ratio (truth) | s per car |\n|---|---|---|---|---|\n";
        for m in &present {
            let r = &p["methods"][*m];
            out += &format!(
                "| {m} | {} ± {} | {} ± {} | {} ({}) | {} |\n",
                cell(r, "novel_psnr", 2),
                cell(&r["std"], "novel_psnr", 2),
                cell(r, "novel_iou", 3),
                cell(&r["std"], "novel_iou", 3),
                cell(r, "width_ratio", 2),
                cell(r, "truth_width_ratio", 2),
                cell(r, "seconds_per_car", 2)
            );
        }
    } else {
        out += "Novel IoU by input pose (azimuth / elevation, degrees):\n\n| pose |";
        out += &present.iter().map(|m| format!(" {m} |")).collect::<String>();
        out += &format!("\n|---|{}\n", "---|".repeat(present.len()));
        for p in poses {
            out += &format!("| {}° / {}° |", p["pose"]["azimuth_deg"], p["pose"]["elevation_deg"]);
            out +=
                &present.iter().map(|m| format!(" {} |", cell(&p["methods"][*m], "novel_iou", 3))).collect::<String>();
            out += "\n";
        }
    }
    let t = &s["targets"];
    out += &format!(
        "\nBest prior: {} (IoU {}); over shuffled-input by {} (target ≥ {}), over nearest-train-car by {} (target ≥ {}).\n",
        t["best_prior"].as_str().unwrap_or("none"),
        cell(t, "best_prior_iou", 3),
        cell(t, "measured_shuffled_margin_iou", 3),
        cell(t, "shuffled_margin_iou", 2),
        cell(t, "measured_nearest_margin_iou", 3),
        cell(t, "nearest_margin_iou", 2)
    );
    Ok(out + "\n" + &ctx.source(rel)?)
}

/// The README's held-out rows: per test set, the best prior's novel IoU
/// beside each baseline's, averaged over the set's input poses.
const HEADLINE: [(&str, &str); 5] = [
    ("procedural cars, side view", "procedural-test.json"),
    ("procedural cars, inputs from 18 poses", "procedural-test-poses.json"),
    ("vans, a kind the prior never saw, side view", "kinds-test.json"),
    ("real meshes, side view", "meshes-test.json"),
    ("real meshes, inputs from 18 poses", "meshes-test-poses.json"),
];

/// The mean over poses of `method`'s novel IoU, `—` where it did not run.
fn pose_mean(s: &Value, method: &str) -> String {
    let v: Vec<f64> = s["poses"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| p["methods"][method]["novel_iou"].as_f64())
        .collect();
    if v.is_empty() {
        "—".into()
    } else {
        format!("{:.3}", v.iter().sum::<f64>() / v.len() as f64)
    }
}

/// `heldout-headline DIR`: the test splits of the held-out evaluation.
pub fn headline(ctx: &Ctx, dir: &str) -> Result<String> {
    let mut out = format!(
        "Novel silhouette IoU on the held-out test splits, beside baselines that never read the input \
         ([the held-out evaluation]({})):\n\n\
         | test set | best prior | shuffled-input | nearest-train-car | mean-car | result |\n|---|---|---|---|---|---|\n",
        ctx.link("docs/experiments/heldout.md")
    );
    for (what, file) in HEADLINE {
        let rel = format!("{dir}/{file}");
        let s = json(&ctx.root, &rel)?;
        let best = s["targets"]["best_prior"].as_str().unwrap_or("none");
        out += &format!(
            "| {what} ({} cars) | {} (`{best}`) | {} | {} | {} | [file]({}) |\n",
            s["cars"].as_array().map_or(0, Vec::len),
            pose_mean(&s, best),
            pose_mean(&s, "shuffled-input"),
            pose_mean(&s, "nearest-train-car"),
            pose_mean(&s, "mean-car"),
            ctx.link(&rel)
        );
    }
    Ok(out)
}

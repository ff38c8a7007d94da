//! Blocks for the experiments: the comparison tables, the demo, the
//! drawings, the prior-data runs, the gradient-check counts and the
//! README's headline table.

use super::Ctx;
use crate::read::{json, median, num, text};
use anyhow::{bail, Context, Result};
use serde_json::Value;

const COMPARE_HEADER: &str = "| method | canonical PSNR | novel PSNR | novel SSIM | novel IoU | width (truth) | colour error (truth) | s per car |\n|---|---|---|---|---|---|---|---|\n";

/// One method of a `svrf experiment compare` summary, as the tables print
/// it; a metric the run did not record (older runs have no colours) is a dash.
fn compare_row(name: &str, r: &Value) -> Result<String> {
    let f = |k: &str| num(r, k);
    let sd = |k: &str| num(&r["std"], k);
    let pair = |k: &str, truth: &str, digits: usize| match (f(k), f(truth)) {
        (Ok(v), Ok(t)) => format!("{v:.digits$} ({t:.digits$})"),
        _ => "—".to_string(),
    };
    let secs = f("seconds_per_car").map_or("—".to_string(), |s| format!("{s:.1}"));
    let ssim = f("novel_ssim").map_or("—".to_string(), |s| format!("{s:.3}"));
    Ok(format!(
        "| `{name}` | {:.2} | {:.2} ± {:.2} | {ssim} | {:.3} ± {:.3} | {} | {} | {secs} |\n",
        f("canonical_psnr")?,
        f("novel_psnr")?,
        sd("novel_psnr")?,
        f("novel_iou")?,
        sd("novel_iou")?,
        pair("width_ratio", "truth_width_ratio", 2),
        pair("colour_error", "truth_colour_error", 3),
    ))
}

fn methods(summary: &Value, rel: &str) -> Result<serde_json::Map<String, Value>> {
    summary["methods"].as_object().cloned().with_context(|| format!("{rel}: no methods"))
}

/// Every method of a comparison summary: means over cars (± std over cars).
pub fn compare_table(ctx: &Ctx, rel: &str) -> Result<String> {
    let s = json(&ctx.root, rel)?;
    let mut out = format!(
        "Mean over {} cars (± std); novel views at 45°, 90°, 225° and 270°, which no loss saw.\n\n{COMPARE_HEADER}",
        num(&s, "cars")?
    );
    for (name, r) in methods(&s, rel)? {
        out += &compare_row(&name, &r).with_context(|| format!("{rel}: {name}"))?;
    }
    Ok(out + "\n" + &ctx.source(rel)?)
}

/// `novel PSNR dB / IoU` of one method, or a dash where the run has none.
fn cell(s: &Value, method: &str) -> Result<String> {
    match s["methods"].get(method) {
        None => Ok("—".into()),
        Some(r) => Ok(format!("{:.2} dB / {:.3}", num(r, "novel_psnr")?, num(r, "novel_iou")?)),
    }
}

const HEADLINE: [(&str, &str); 5] = [
    ("10 held-out procedural cars, side view", "docs/results/compare-full-20261215/summary.json"),
    ("4 real meshes (Kenney trucks), side view", "docs/results/compare-kenney-20261215/summary.json"),
    ("10 held-out cars, input seen from 30°", "docs/results/input-pose-20261215/deg30.json"),
    ("10 held-out cars, input seen from 45°", "docs/results/input-pose-20261215/deg45.json"),
    ("10 held-out cars, from their sketches (sketch prior)", "docs/results/compare-sketch-20261215/summary.json"),
];

/// The README's results: novel-view PSNR and IoU of the prior against the
/// paper's per-scene fits, on each input we measured.
pub fn headline(ctx: &Ctx) -> Result<String> {
    let mut out = String::from(
        "Novel-view PSNR / silhouette IoU, mean over cars, at 45°, 90°, 225° and 270° (no loss saw them).\n\n\
         | input | prior, fine-tuned | prior, feed-forward | per-scene pixel loss, the paper's (a) | per-scene adversarial, the paper's (b) | result |\n\
         |---|---|---|---|---|---|\n",
    );
    for (what, rel) in HEADLINE {
        let s = json(&ctx.root, rel)?;
        let ff = if s["methods"].get("prior-global-feedforward").is_some() {
            "prior-global-feedforward"
        } else {
            "prior-pixel-feedforward"
        };
        out += &format!(
            "| {what} | {} | {} | {} | {} | [file]({}) |\n",
            cell(&s, "prior-finetune")?,
            cell(&s, ff)?,
            cell(&s, "pixel")?,
            cell(&s, "adversarial")?,
            ctx.link(rel)
        );
    }
    let d = json(&ctx.root, DRAWINGS)?;
    let (ious, secs, narrow) = drawing_stats(&d)?;
    out += &format!(
        "\nOn 12 quick drawings our renderer did not make, the sketch prior fine-tuned gives a median side IoU of \
         {:.3}, {narrow}/12 come out narrower from the front than from the side (width ratio < 0.8), in a median \
         {:.1} s a drawing ([file]({})).\n",
        median(ious)?,
        median(secs)?,
        ctx.link(DRAWINGS)
    );
    Ok(out)
}

const DRAWINGS: &str = "docs/results/drawings-20261215.json";

/// The fine-tuned side IoUs and seconds, and how many are narrow from the front.
fn drawing_stats(d: &Value) -> Result<(Vec<f64>, Vec<f64>, usize)> {
    let rows = d["drawings"].as_array().context("no drawings")?;
    let ft = |k: &str| rows.iter().map(|r| num(&r["finetuned"], k)).collect::<Result<Vec<f64>>>();
    let narrow = ft("width_ratio")?.iter().filter(|&&w| w < 0.8).count();
    Ok((ft("silhouette_iou")?, ft("seconds")?, narrow))
}

/// (a), (a′) and (b) on the demo's held-out car.
pub fn demo_table(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let car = &d["summary"]["cars"][0];
    let runs = ["pixel", "control", "adversarial"].map(|k| &car[k]);
    let row = |label: &str, cell: &dyn Fn(&Value) -> Result<String>| -> Result<String> {
        let cells = runs.iter().map(|r| cell(r)).collect::<Result<Vec<_>>>()?;
        Ok(format!("| {label} | {} |\n", cells.join(" | ")))
    };
    let steps = |r: &Value| num(r, "steps");
    let mut out = format!(
        "| held-out `{}` | (a) pixel, {} steps | (a′) pixel, {} steps | (b) pixel + adversarial, {} steps |\n|---|---|---|---|\n",
        text(car, "name")?,
        steps(runs[0])?,
        steps(runs[1])?,
        steps(runs[2])?
    );
    out += &row("canonical PSNR", &|r| Ok(format!("{:.2} dB", num(r, "canonical_psnr")?)))?;
    out += &row("180° PSNR (supervised, mirror)", &|r| {
        let angles = r["angles"].as_array().context("no angles")?;
        let back = angles.iter().find(|a| a["angle_deg"] == 180.0).context("no 180° view")?;
        Ok(format!("{:.2} dB", num(back, "psnr")?))
    })?;
    out += &row("novel-view PSNR / SSIM / IoU", &|r| {
        Ok(format!("{:.2} / {:.3} / {:.3}", num(r, "novel_psnr")?, num(r, "novel_ssim")?, num(r, "novel_iou")?))
    })?;
    out += &row("width at 90°/270° ÷ 0° (truth)", &|r| {
        Ok(format!("{:.2} ({:.2})", num(r, "width_ratio")?, num(r, "true_width_ratio")?))
    })?;
    out += &row("novel colour error (vs canonical)", &|r| Ok(format!("{:.3}", num(r, "novel_colour_error")?)))?;
    out += &row("wall time", &|r| Ok(format!("{:.0} s", num(r, "seconds")?)))?;
    let prior = &d["prior"]["methods"];
    let (ff, ft) = (&prior["prior-global-feedforward"], &prior["prior-finetune"]);
    out += &format!(
        "\nThe default prior on the same car: {:.2} dB / IoU {:.3} feed-forward, {:.2} dB / IoU {:.3} fine-tuned ({:.0} s). \
         The whole demo took {}.\n\n",
        num(ff, "novel_psnr")?,
        num(ff, "novel_iou")?,
        num(ft, "novel_psnr")?,
        num(ft, "novel_iou")?,
        num(ft, "seconds_per_car")?,
        minutes(num(&d, "run_s").or_else(|_| num(&d, "wall_clock_s"))?)
    );
    Ok(out + &ctx.source(rel)?)
}

fn minutes(s: f64) -> String {
    let s = s.round() as u64;
    format!("{} min {} s", s / 60, s % 60)
}

/// The demo's run time, for the README's first command.
pub fn demo_time(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let run = num(&d, "run_s").or_else(|_| num(&d, "wall_clock_s"))?;
    let build = num(&d, "build_s").map(|b| format!(", after a {} build from a clean clone", minutes(b)));
    Ok(format!(
        "It takes **{}**{} on a {} ([file]({})).",
        minutes(run),
        build.unwrap_or_default(),
        d["machine"].as_str().unwrap_or("2-core machine"),
        ctx.link(rel)
    ))
}

/// How long a clean clone's `.ci/run` took, for the README's test command.
pub fn ci_time(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    Ok(format!(
        "From a clean clone it takes **{}** ({} compiling, {} testing; {} tests) on a {} ([file]({})).",
        minutes(num(&d, "total_wall_s")?),
        minutes(num(&d, "compile_wall_s")?),
        minutes(num(&d, "tests_wall_s")?),
        num(&d, "tests")?,
        d["machine"].as_str().unwrap_or("2-core machine"),
        ctx.link(rel)
    ))
}

/// The 12 doodles, feed-forward and fine-tuned.
pub fn drawings_table(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let rows = d["drawings"].as_array().with_context(|| format!("{rel}: no drawings"))?;
    let mut out = String::from(
        "| drawing | size | stroke px | colours | width ratio, feed-forward | side IoU | width ratio, fine-tuned | side IoU | s |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let (ff, ft) = (&r["feedforward"], &r["finetuned"]);
        out += &format!(
            "| {} | {}×{} | {:.1} | {} | {:.2} | {:.3} | {:.2} | {:.3} | {:.1} |\n",
            text(r, "drawing")?,
            r["size"][0],
            r["size"][1],
            num(r, "stroke_px")?,
            text(r, "colours")?,
            num(ff, "width_ratio")?,
            num(ff, "silhouette_iou")?,
            num(ft, "width_ratio")?,
            num(ft, "silhouette_iou")?,
            num(ft, "seconds")?,
        );
    }
    let (_, secs, narrow_ft) = drawing_stats(&d)?;
    let narrow_ff = rows.iter().filter(|r| num(&r["feedforward"], "width_ratio").is_ok_and(|w| w < 0.8)).count();
    out += &format!(
        "\n{narrow_ff}/{n} feed-forward and {narrow_ft}/{n} fine-tuned are narrower from the front than 0.8. \
         Fine-tuning takes {:.1} s (median; at most {:.1} s) a drawing on 2 cores.\n\n",
        median(secs.clone())?,
        secs.iter().cloned().fold(0.0, f64::max),
        n = rows.len()
    );
    Ok(out + &ctx.source(rel)?)
}

/// The prior-data experiment: each prior's name says its cars and views
/// (`g317x24`: 317 cars, 24 views; `novan`: no vans), each file what it was tested on.
pub fn prior_data_table(ctx: &Ctx, dir: &str) -> Result<String> {
    let mut files: Vec<String> = std::fs::read_dir(ctx.root.join(dir))
        .with_context(|| format!("{dir}: cannot list"))?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.contains("-on-") && n.ends_with(".json"))
        .collect();
    files.sort_by_key(|n| (n.split("-on-").nth(1).map(str::to_string), n.clone()));
    let mut out = String::from(
        "| prior | train cars | views per car | tested on | canonical PSNR | novel PSNR | novel IoU | width (truth) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for name in files {
        let rel = format!("{dir}/{name}");
        let (prior, tested) = name.trim_end_matches(".json").split_once("-on-").context("file name")?;
        let shape = prior.trim_start_matches("novan").trim_start_matches('g');
        let Some((cars, views)) = shape.split_once('x') else { bail!("{rel}: a prior named {prior}") };
        let s = json(&ctx.root, &rel)?;
        let ms = methods(&s, &rel)?;
        let (_, r) = ms.iter().next().with_context(|| format!("{rel}: no method"))?;
        out += &format!(
            "| `{prior}` | {cars} | {views} | {tested} | {:.2} | {:.2} ± {:.2} | {:.3} ± {:.3} | {:.2} ({:.2}) |\n",
            num(r, "canonical_psnr")?,
            num(r, "novel_psnr")?,
            num(&r["std"], "novel_psnr")?,
            num(r, "novel_iou")?,
            num(&r["std"], "novel_iou")?,
            num(r, "width_ratio")?,
            num(r, "truth_width_ratio")?,
        );
    }
    Ok(out + "\n" + &ctx.source(&format!("{dir}/run.json"))?)
}

/// The counts of a `svrf gradcheck` run: first and second order.
pub fn gradcheck_summary(ctx: &Ctx, rel: &str) -> Result<String> {
    let out = std::fs::read_to_string(ctx.root.join(rel)).with_context(|| format!("{rel}: cannot read"))?;
    let count = |prefix: &str| -> Result<String> {
        let line = out
            .lines()
            .find(|l| l.starts_with(prefix) || (l.contains(prefix) && l.contains("passed")))
            .with_context(|| format!("{rel}: no line with {prefix:?}"))?;
        Ok(line.trim().to_string())
    };
    let first = out
        .lines()
        .find(|l| l.contains(" cases over ") && !l.contains("second-order") && l.contains("passed"))
        .with_context(|| format!("{rel}: no first-order count"))?;
    Ok(format!(
        "- first order: {}\n- second order (Hessian–vector products): {}\n\n<sub>Source: [{}]({})</sub>",
        first.trim(),
        count("second-order cases over")?,
        rel.rsplit('/').next().unwrap_or(rel),
        ctx.link(rel)
    ))
}

/// Every other method of a comparison against its `pixel` row: what a
/// learned prior (or the adversarial loss) buys over the per-scene fit.
pub fn compare_deltas(ctx: &Ctx, rel: &str) -> Result<String> {
    let s = json(&ctx.root, rel)?;
    let ms = methods(&s, rel)?;
    let base = ms.get("pixel").with_context(|| format!("{rel}: no pixel row"))?;
    let mut out = String::from(
        "Against `pixel`, the per-scene pixel fit (the paper's (a)):\n\n\
         | method | novel PSNR | novel SSIM | novel IoU | width (truth) |\n|---|---|---|---|---|\n",
    );
    for (name, r) in ms.iter().filter(|(n, _)| n.as_str() != "pixel") {
        let d = |k: &str| -> Result<f64> { Ok(num(r, k)? - num(base, k)?) };
        out += &format!(
            "| `{name}` | {:+.2} dB | {:+.3} | {:+.3} | {:.2} against {:.2} ({:.2}) |\n",
            d("novel_psnr")?,
            d("novel_ssim")?,
            d("novel_iou")?,
            num(r, "width_ratio")?,
            num(base, "width_ratio")?,
            num(r, "truth_width_ratio")?,
        );
    }
    Ok(out + "\n" + &ctx.source(rel)?)
}

/// Our targets for the best prior method on the held-out cars, and where
/// each method stands against them.
pub fn prior_targets(ctx: &Ctx, rel: &str) -> Result<String> {
    let s = json(&ctx.root, rel)?;
    let ms = methods(&s, rel)?;
    let targets: [(&str, &str, f64, bool); 4] = [
        ("novel PSNR ≥ 23 dB (25 a stretch)", "novel_psnr", 23.0, true),
        ("novel IoU ≥ 0.85 (0.90 a stretch)", "novel_iou", 0.85, true),
        ("canonical PSNR ≥ 30 dB", "canonical_psnr", 30.0, true),
        ("≤ 60 s a car", "seconds_per_car", 60.0, false),
    ];
    let priors: Vec<(&String, &Value)> = ms.iter().filter(|(n, _)| n.starts_with("prior")).collect();
    let mut out = String::from("| target |");
    for (n, _) in &priors {
        out += &format!(" `{n}` |");
    }
    out += "\n|---|";
    out += &"---|".repeat(priors.len());
    out += "\n";
    for (label, key, bar, at_least) in targets {
        out += &format!("| {label} |");
        for (_, r) in &priors {
            let v = num(r, key)?;
            let ok = if at_least { v >= bar } else { v <= bar };
            let shown = if key == "novel_iou" { format!("{v:.3}") } else { format!("{v:.2}") };
            out += &format!(" {shown} {} |", if ok { "✓" } else { "✗" });
        }
        out += "\n";
    }
    Ok(out + "\n" + &ctx.source(rel)?)
}

/// The photo stand-ins: the default prior on plain renders of the real meshes.
pub fn photo_standins(ctx: &Ctx, rel: &str) -> Result<String> {
    let s = json(&ctx.root, rel)?;
    let (ff, ft) = (&s["mean"]["feedforward"], &s["mean"]["finetune"]);
    Ok(format!(
        "Over the {} photos, on the evaluation angles more than 20° from the input and its mirror: \
         feed-forward {:.2} dB / IoU {:.3}, fine-tuned {:.2} dB / IoU {:.3} ({:.0} s each).\n\n{}",
        num(&s, "photos")?,
        num(ff, "novel_psnr")?,
        num(ff, "novel_iou")?,
        num(ft, "novel_psnr")?,
        num(ft, "novel_iou")?,
        num(ft, "seconds")?,
        ctx.source(rel)?
    ))
}

/// The shipped priors, from their model cards (written by `svrf prior
/// train`) and their files' sizes.
pub fn prior_cards(ctx: &Ctx) -> Result<String> {
    let mut out = String::from("| file | conditioning | input | trained | size | card |\n|---|---|---|---|---|---|\n");
    for name in ["prior", "prior-global", "prior-pixel", "prior-cs236", "prior-sketch"] {
        let card_rel = format!("models/{name}.md");
        let card =
            std::fs::read_to_string(ctx.root.join(&card_rel)).with_context(|| format!("{card_rel}: cannot read"))?;
        let conditioning = if card.contains("(pixel conditioning)") { "pixel" } else { "global" };
        let input = if card.contains("--input sketch") { "sketches" } else { "renders" };
        let steps_line =
            card.lines().find(|l| l.starts_with("- Steps:")).with_context(|| format!("{card_rel}: no Steps line"))?;
        let (steps, wall) = steps_line
            .trim_start_matches("- Steps: ")
            .split_once("; wall time ")
            .with_context(|| format!("{card_rel}: {steps_line}"))?;
        let wall = wall.split_whitespace().next().unwrap_or("?");
        let weights = ctx.root.join(format!("models/{name}.safetensors"));
        let mb =
            std::fs::metadata(&weights).with_context(|| format!("{}: missing", weights.display()))?.len() as f64 / 1e6;
        out += &format!(
            "| `models/{name}.safetensors` | {conditioning} | {input} | {steps} steps in {wall} s | {mb:.1} MB | [card]({}) |\n",
            ctx.link(&card_rel)
        );
    }
    let speed_rel = "docs/results/cs236-speed-20261215.json";
    let speed = json(&ctx.root, speed_rel)?;
    out += &format!(
        "\nThe CS236 prior trained while two other runs shared the 2 cores; alone, its settings take {:.3} s a step \
         ({} steps in {} s), so its {} steps take about {} s ([file]({})).\n",
        num(&speed, "seconds_per_step")?,
        num(&speed, "steps")?,
        num(&speed, "trainer_wall_s")?,
        num(&speed["shipped_run"], "steps")?,
        num(&speed, "extrapolated_3000_steps_s")?,
        ctx.link(speed_rel)
    );
    Ok(out)
}

/// A posed-views fit: the held-out view's PSNR and IoU, the time and the bound.
pub fn views_fit(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let fit = if d.get("fit").is_some() { &d["fit"] } else { &d };
    let bound = num(&fit["bound"], "radius").map(|r| format!("; the derived bound's radius is {r:.3}"));
    Ok(format!(
        "{} steps ({} preset) in {:.0} s: the held-out view at **{:.2} dB**, silhouette IoU {:.3}{}.\n\n{}",
        num(fit, "steps")?,
        text(fit, "preset")?,
        num(fit, "seconds")?,
        num(fit, "check_view_psnr")?,
        num(fit, "check_view_iou")?,
        bound.unwrap_or_default(),
        ctx.source(rel)?
    ))
}

/// The drawing styles' cost: each cell the median of the passes in the file.
pub fn render_styles(ctx: &Ctx, rel: &str) -> Result<String> {
    let raw = std::fs::read_to_string(ctx.root.join(rel)).with_context(|| format!("{rel}: cannot read"))?;
    let rows: Vec<Vec<String>> = raw
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| style"))
        .map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect())
        .collect();
    let mut styles: Vec<String> = Vec::new();
    for r in &rows {
        if !styles.contains(&r[0]) {
            styles.push(r[0].clone());
        }
    }
    let passes = rows.len() / styles.len().max(1);
    let mut out = format!(
        "The median of {passes} passes:\n\n| style | ms / image | × plain | rays / image |\n|---|---|---|---|\n"
    );
    for style in &styles {
        let of = |col: usize| -> Result<f64> {
            median(
                rows.iter().filter(|r| &r[0] == style).map(|r| r[col].parse::<f64>()).collect::<Result<Vec<_>, _>>()?,
            )
        };
        out += &format!("| {style} | {:.2} | {:.2} | {} |\n", of(1)?, of(2)?, of(3)?);
    }
    Ok(out + &format!("\n<sub>Source: [{}]({})</sub>", rel.rsplit('/').next().unwrap_or(rel), ctx.link(rel)))
}

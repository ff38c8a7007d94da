//! Blocks for `svrf sweep`: each knob against the base point, and the presets.

use super::Ctx;
use crate::read::csv;
use anyhow::{Context, Result};

struct Point {
    knob: String,
    value: String,
    cells: Vec<String>,
}

fn points(ctx: &Ctx, rel: &str) -> Result<(Vec<String>, Vec<Point>)> {
    let (header, rows) = csv(&ctx.root, rel)?;
    let points = rows.into_iter().map(|r| Point { knob: r[0].clone(), value: r[1].clone(), cells: r }).collect();
    Ok((header, points))
}

fn get(header: &[String], p: &Point, col: &str) -> Result<f64> {
    let i = header.iter().position(|h| h == col).with_context(|| format!("no column {col}"))?;
    p.cells[i].parse().with_context(|| format!("{} {}: {col}", p.knob, p.value))
}

/// Each knob's values against the base point, one row a knob, in the
/// sweep's order; presets have their own block.
pub fn knobs(ctx: &Ctx, rel: &str) -> Result<String> {
    let (h, pts) = points(ctx, rel)?;
    let base = pts.iter().find(|p| p.knob == "base").with_context(|| format!("{rel}: no base point"))?;
    let base_s = get(&h, base, "seconds")?;
    let mut out = format!(
        "The base point ({}): {base_s:.1} s, canonical {:.2} dB, novel {:.2} dB, novel IoU {:.3}.\n\n\
         | knob → values | time × base | canonical PSNR | novel PSNR | novel IoU |\n|---|---|---|---|---|\n",
        base.value,
        get(&h, base, "canonical_psnr")?,
        get(&h, base, "novel_psnr")?,
        get(&h, base, "novel_iou")?
    );
    let mut knobs: Vec<&str> = Vec::new();
    for p in &pts {
        if p.knob != "base" && p.knob != "preset" && !knobs.contains(&p.knob.as_str()) {
            knobs.push(&p.knob);
        }
    }
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for knob in knobs {
        let group: Vec<&Point> = pts.iter().filter(|p| p.knob == knob).collect();
        let col = |f: &dyn Fn(&Point) -> Result<String>| -> Result<String> {
            Ok(group.iter().map(|p| f(p)).collect::<Result<Vec<_>>>()?.join(" / "))
        };
        for p in &group {
            let n = get(&h, p, "novel_psnr")?;
            (lo, hi) = (lo.min(n), hi.max(n));
        }
        out += &format!(
            "| {knob} {} | {} | {} | {} | {} |\n",
            col(&|p| Ok(p.value.clone()))?,
            col(&|p| Ok(format!("{:.2}", get(&h, p, "seconds")? / base_s)))?,
            col(&|p| Ok(format!("{:.2}", get(&h, p, "canonical_psnr")?)))?,
            col(&|p| Ok(format!("{:.2}", get(&h, p, "novel_psnr")?)))?,
            col(&|p| Ok(format!("{:.3}", get(&h, p, "novel_iou")?)))?,
        );
    }
    out += &format!("\nEvery point's novel-view PSNR lies between {lo:.1} and {hi:.1} dB.\n\n");
    Ok(out + &ctx.source(rel)?)
}

/// The presets as the sweep measured them, with `fast` as its 1000-step point.
pub fn presets(ctx: &Ctx, rel: &str) -> Result<String> {
    let (h, pts) = points(ctx, rel)?;
    let mut out = String::from(
        "| preset | steps | MLP | samples | fit time (sweep car) | canonical / novel PSNR | novel IoU |\n|---|---|---|---|---|---|---|\n",
    );
    let fast = pts.iter().find(|p| p.knob == "steps" && p.value == "1000");
    let presets = pts.iter().filter(|p| p.knob == "preset").map(|p| (p.value.clone(), p));
    for (name, p) in fast.map(|p| ("fast".to_string(), p)).into_iter().chain(presets) {
        out += &format!(
            "| `{name}` | {} | {}×{} | {} | {:.1} s | {:.2} / {:.2} dB | {:.3} |\n",
            get(&h, p, "steps")?,
            get(&h, p, "depth")?,
            get(&h, p, "width")?,
            get(&h, p, "coarse_samples")? + get(&h, p, "fine_samples")?,
            get(&h, p, "seconds")?,
            get(&h, p, "canonical_psnr")?,
            get(&h, p, "novel_psnr")?,
            get(&h, p, "novel_iou")?,
        );
    }
    Ok(out + "\n" + &ctx.source(rel)?)
}

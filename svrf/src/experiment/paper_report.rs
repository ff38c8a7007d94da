//! Metrics, figures and reports of `svrf experiment paper` (and the demo):
//! per-angle PSNR / SSIM / IoU against the ground truth, the paper's two
//! positive signals (silhouette width at 90° and 270° relative to 0°, and
//! the colour error against the canonical view), the Fig. 8 grid, the
//! Figs. 9–11 loss plots, and the averages over cars.

use crate::error::{ExperimentError, Result};
use crate::experiment::PaperConfig;
use crate::output::{upscale, write, write_views};
use crate::report::plot::{lines, Scale, Series};
use gan::config::AdvInit;
use geometry::camera::Camera;
use geometry::image::Image;
use geometry::rig::{ring_angle, Rig};
use nerf::eval::{finite_mean, Evaluation};
use nerf::model::Model;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// One run (a), (a′) or (b) on one car: the evaluator's metrics, with the run's cost.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunResult {
    pub kind: String,
    pub steps: u64,
    pub seconds: f64,
    #[serde(flatten)]
    pub eval: Evaluation,
}

/// The held-out car's inputs: its rig, canonical view and ground-truth views.
pub struct Target {
    pub name: String,
    pub rig: Rig,
    pub canonical: Image,
    pub truth: Vec<(Camera, Image)>,
    /// The truth's width views (`scene::dataset::cars::width_views`), when the dataset has them.
    pub width: Option<Vec<Image>>,
}

impl Target {
    /// The held-out car `name` of the dataset at `data`, seen through `rig`.
    pub fn load(data: &Path, name: &str, rig: &Rig) -> Result<Target> {
        use scene::dataset::cars::{canonical_view, eval_views, width_views};
        Ok(Target {
            name: name.to_string(),
            rig: rig.clone(),
            canonical: canonical_view(data, name)?,
            truth: eval_views(data, name)?,
            width: width_views(data, name)?,
        })
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct CarResult {
    pub name: String,
    pub pixel: RunResult,
    /// (a′): pixel loss alone, as many steps as (b) (None when (b) fine-tunes (a)).
    pub control: Option<RunResult>,
    pub adversarial: RunResult,
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    finite_mean(v)
}

fn std(v: &[f64]) -> f64 {
    let m = mean(v.iter().copied());
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len().max(2) - 1) as f64).sqrt()
}

/// Evaluates `model` against the target's truth, writes `metrics.json`,
/// `metrics.md`, `views.png` (colour, depth, opacity) and `turntable.gif`.
/// A finished run that was evaluated before keeps them: running an
/// experiment again re-renders nothing (delete `metrics.json` to evaluate
/// again, e.g. after changing the evaluator).
pub fn evaluate_run(
    kind: &str,
    dir: &Path,
    model: &dyn nerf::render::Render,
    t: &Target,
    supervised: &[f32],
    seconds: f64,
    steps: u64,
) -> Result<RunResult> {
    if let Some(kept) = kept_evaluation(dir, kind, steps, supervised) {
        return Ok(kept);
    }
    let render = |cam: &Camera| model.render(cam).image;
    let eval = nerf::eval::evaluate_with(&render, &t.truth, Some(&t.canonical), supervised)
        .with_widths(&render, t.width.as_deref());
    write(&dir.join("metrics.md"), eval.markdown().as_bytes())?;
    let result = RunResult { kind: kind.into(), steps, seconds, eval };
    write(&dir.join("metrics.json"), serde_json::to_string_pretty(&result).expect("serialisable").as_bytes())?;
    let angles: Vec<f32> = result.eval.angles.iter().map(|m| m.angle_deg).collect();
    write_views(model, &t.rig, &angles, &dir.join("views.png"), true, Some(&dir.join("turntable.gif")), 4)?;
    Ok(result)
}

/// The evaluation a finished run in `dir` wrote, if every file of it is
/// there and it is of this run: its kind, step count and supervised angles.
fn kept_evaluation(dir: &Path, kind: &str, steps: u64, supervised: &[f32]) -> Option<RunResult> {
    let files = ["metrics.md", "views.png", "turntable.gif", "turntable.png"];
    if !nerf::run::finished(dir) || !files.iter().all(|f| dir.join(f).is_file()) {
        return None;
    }
    let kept: RunResult = serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).ok()?).ok()?;
    (kept.kind == kind && kept.steps == steps && kept.eval.supervised_angles == supervised).then_some(kept)
}

/// Reads a loss CSV column by name as (step, value) points (empty cells skipped).
fn column(csv: &Path, name: &str) -> Result<Vec<(f64, f64)>> {
    let text =
        std::fs::read_to_string(csv).map_err(|e| ExperimentError::File { path: csv.into(), msg: e.to_string() })?;
    let mut rows = text.lines();
    let header: Vec<&str> = rows.next().unwrap_or("").split(',').collect();
    let Some(k) = header.iter().position(|h| *h == name) else {
        return Err(ExperimentError::File { path: csv.into(), msg: format!("no column {name}") });
    };
    Ok(rows
        .filter_map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            Some((cells.first()?.parse().ok()?, cells.get(k)?.parse().ok()?))
        })
        .collect())
}

/// A trailing moving average (window `w`), to read a noisy curve.
fn smooth(p: &[(f64, f64)], w: usize) -> Vec<(f64, f64)> {
    (0..p.len())
        .map(|i| {
            let lo = i.saturating_sub(w - 1);
            (p[i].0, p[lo..=i].iter().map(|q| q.1).sum::<f64>() / (i - lo + 1) as f64)
        })
        .collect()
}

fn raw_and_smooth(name: &str, p: Vec<(f64, f64)>) -> [Series; 2] {
    let w = (p.len() / 20).max(1);
    let s = smooth(&p, w);
    [
        Series { name: name.into(), points: p, colour: Some(0), ..Default::default() },
        Series { name: format!("{name}, mean of {w}"), points: s, colour: Some(1), ..Default::default() },
    ]
}

/// Fig. 8 (truth / pixel / adversarial rows) and the Figs. 9–11 plots of one car.
pub fn write_car_report(dir: &Path, car: &CarResult, t: &Target, pixel: &Model, adversarial: &Model) -> Result<()> {
    let mut tiles: Vec<Image> = t.truth.iter().map(|(_, img)| img.clone()).collect();
    for m in [pixel, adversarial] {
        tiles.extend(t.truth.iter().map(|(cam, _)| m.render(&t.rig.camera(ring_angle(cam))).image));
    }
    let tiles: Vec<Image> = tiles.iter().map(|i| upscale(i, 4)).collect();
    Image::grid(&tiles, t.truth.len()).save_png(&dir.join("fig8.png"))?;
    let (pcsv, acsv) = (dir.join("pixel/losses.csv"), dir.join("adversarial/losses.csv"));
    let mut series = vec![
        Series { name: "(a) pixel loss only".into(), points: column(&pcsv, "pixel_loss")?, ..Default::default() },
        Series { name: "(b) pixel + adversarial".into(), points: column(&acsv, "pixel_loss")?, ..Default::default() },
    ];
    let ccsv = dir.join("pixel_same_steps/losses.csv");
    if car.control.is_some() {
        let points = column(&ccsv, "pixel_loss")?;
        series
            .push(Series { name: "(a′) pixel loss only, (b)'s steps".into(), points, dashed: true, colour: Some(0) });
    }
    lines(
        &dir.join("fig9_pixel_loss.png"),
        &format!("Fig. 9: pixel loss, {}", car.name),
        "step",
        "pixel L2",
        &series,
        Scale::Log,
    )?;
    let d = raw_and_smooth("L_D, eq. (3)", column(&acsv, "discriminator_loss")?);
    lines(&dir.join("fig10_discriminator_loss.png"), "Fig. 10: discriminator loss", "step", "L_D", &d, Scale::Linear)?;
    let g = raw_and_smooth("L_G, eq. (1)", column(&acsv, "generator_loss")?);
    lines(&dir.join("fig11_generator_loss.png"), "Fig. 11: generator loss", "step", "L_G", &g, Scale::Linear)?;
    Ok(())
}

/// The metrics of the summary table: (name, getter).
type Get = fn(&RunResult) -> f64;
const METRICS: [(&str, Get); 8] = [
    ("canonical PSNR dB", |r| r.eval.canonical_psnr),
    ("novel-view PSNR dB", |r| r.eval.novel_psnr),
    ("novel-view SSIM", |r| r.eval.novel_ssim),
    ("novel-view IoU", |r| r.eval.novel_iou),
    ("width ratio (narrowest ÷ widest)", |r| r.eval.width_ratio),
    ("truth's width ratio", |r| r.eval.true_width_ratio),
    ("novel colour error", |r| r.eval.novel_colour_error),
    ("wall time s", |r| r.seconds),
];

/// The mean ± std table over cars, into `md`; returns the JSON means.
fn means_table(
    md: &mut String,
    a: &PaperConfig,
    cars: &[CarResult],
) -> Result<serde_json::Map<String, serde_json::Value>> {
    let col = |f: &dyn Fn(&CarResult) -> f64| -> Vec<f64> { cars.iter().map(f).collect() };
    let ms = |v: Vec<f64>| (mean(v.iter().copied()), std(&v));
    let has_control = cars.iter().all(|c| c.control.is_some());
    if has_control {
        writeln!(
            md,
            "| metric | (a) pixel, {} steps | (a′) pixel, {} steps | (b) pixel + adversarial, {} steps |\n|---|---|---|---|",
            a.pixel_steps, a.adv_steps, a.adv_steps
        )?;
    } else {
        writeln!(md, "| metric | (a) pixel | (b) pixel + adversarial |\n|---|---|---|")?;
    }
    let mut json_means = serde_json::Map::new();
    for (name, get) in METRICS {
        let (pm, ps) = ms(col(&|c| get(&c.pixel)));
        let (am, asd) = ms(col(&|c| get(&c.adversarial)));
        let (cm, cs) = ms(col(&|c| c.control.as_ref().map_or(f64::NAN, get)));
        if has_control {
            writeln!(md, "| {name} | {pm:.3} ± {ps:.3} | {cm:.3} ± {cs:.3} | {am:.3} ± {asd:.3} |")?;
        } else {
            writeln!(md, "| {name} | {pm:.3} ± {ps:.3} | {am:.3} ± {asd:.3} |")?;
        }
        json_means.insert(
            name.into(),
            serde_json::json!({"pixel": pm, "control": cm, "adversarial": am, "pixel_std": ps, "control_std": cs, "adversarial_std": asd}),
        );
    }
    Ok(json_means)
}

/// The verdict line and the paper's two positive signals (Sec. 2.11), in words.
fn verdict_and_signals(cars: &[CarResult]) -> (String, String, String) {
    let has_control = cars.iter().all(|c| c.control.is_some());
    let avg = |f: &dyn Fn(&CarResult) -> f64| mean(cars.iter().map(f));
    let (pw, aw, tw) = (
        avg(&|c| c.pixel.eval.width_ratio),
        avg(&|c| c.adversarial.eval.width_ratio),
        avg(&|c| c.pixel.eval.true_width_ratio),
    );
    let (pc, ac) = (avg(&|c| c.pixel.eval.novel_colour_error), avg(&|c| c.adversarial.eval.novel_colour_error));
    let (pp, ap) = (avg(&|c| c.pixel.eval.novel_psnr), avg(&|c| c.adversarial.eval.novel_psnr));
    let narrower = if !(aw.is_finite() && pw.is_finite()) {
        format!("**not measurable**: a run renders an empty view on the ring (width ratio (b) {aw:.2}, (a) {pw:.2})")
    } else if aw < pw - 0.05 {
        format!("**seen**: (b)'s narrowest view is narrower against its widest ({aw:.2}) than (a)'s ({pw:.2}); the truth's ratio is {tw:.2}")
    } else {
        format!("**not seen**: width ratio (b) {aw:.2} vs (a) {pw:.2} (truth {tw:.2})")
    };
    let colour = if !(ac.is_finite() && pc.is_finite()) {
        format!("**not measurable**: a run renders no silhouette at the novel angles (colour error (b) {ac:.3}, (a) {pc:.3})")
    } else if ac < pc - 0.01 {
        format!("**seen**: (b)'s novel views are closer in colour to the canonical view ({ac:.3}) than (a)'s ({pc:.3})")
    } else {
        format!("**not seen**: colour error (b) {ac:.3} vs (a) {pc:.3}")
    };
    let control_line = if has_control {
        let (cp, cw) = (
            avg(&|c| c.control.as_ref().map_or(f64::NAN, |r| r.eval.novel_psnr)),
            avg(&|c| c.control.as_ref().map_or(f64::NAN, |r| r.eval.width_ratio)),
        );
        format!(
            " Against (a′), the same number of steps without the adversarial loss: novel-view PSNR {ap:.2} vs {cp:.2} dB ({:+.2} dB), width ratio {aw:.2} vs {cw:.2}.",
            ap - cp
        )
    } else {
        String::new()
    };
    let verdict = if ap > pp + 0.5 {
        format!("The adversarial loss improved the novel views by {:.2} dB on average.", ap - pp)
    } else if ap < pp - 0.5 {
        format!("The adversarial loss did not improve the novel views: {:.2} dB worse on average than the pixel loss alone, as in the paper (Sec. 2.11: \"the generated images … look rough\").", pp - ap)
    } else {
        "The adversarial loss changed the novel-view PSNR by less than 0.5 dB.".to_string()
    };
    let verdict = format!("{verdict}{control_line}");
    (verdict, narrower, colour)
}

/// `summary.json` and `report.md` over all cars; returns the verdict line.
pub fn write_summary(
    a: &PaperConfig,
    title: &str,
    cars: &[CarResult],
    n_reals: usize,
    n_train: usize,
    seconds: f64,
) -> Result<String> {
    let mut md = String::new();
    writeln!(md, "# {title}\n")?;
    writeln!(
        md,
        "{} held-out car(s), each fitted from its single canonical 32×32 view, preset `{}`, symmetry assumption on. \
         (a) pixel loss only, {} steps; (b) pixel + adversarial loss, {} steps (batch {}, λ {}, D:G {}:1, R1 γ {}), started from {}. \
         The discriminator saw {n_reals} real views of {n_train} other cars. Mean ± standard deviation over cars; total {seconds:.0} s.\n",
        cars.len(),
        a.preset,
        a.pixel_steps,
        a.adv_steps,
        a.adv.batch,
        a.adv.adv_weight,
        a.adv.d_steps,
        a.adv.r1_gamma,
        if a.adv_init == AdvInit::Pixel { "run (a)'s weights" } else { "scratch, as in the paper" }
    )?;
    let json_means = means_table(&mut md, a, cars)?;
    let (verdict, narrower, colour) = verdict_and_signals(cars);
    writeln!(md, "\n{verdict}\n\nThe paper's two positive signals:\n\n1. Narrower at 90° and 270°: {narrower}.\n2. Colour matches the canonical view: {colour}.\n")?;
    for c in cars {
        writeln!(md, "## {}\n\n![Fig. 8](./{0}/fig8.png)\n\nRows: ground truth, (a) pixel loss, (b) pixel + adversarial loss, at 0, 45, 90, 180, 225, 270°.\n", c.name)?;
        writeln!(md, "![Fig. 9](./{0}/fig9_pixel_loss.png)\n![Fig. 10](./{0}/fig10_discriminator_loss.png)\n![Fig. 11](./{0}/fig11_generator_loss.png)\n", c.name)?;
        writeln!(md, "Per-angle metrics: `{0}/pixel/metrics.md`, `{0}/adversarial/metrics.md`; turntables `{0}/*/turntable.gif`; loss curves `{0}/*/losses.csv`.\n", c.name)?;
    }
    write(&a.out.join("report.md"), md.as_bytes())?;
    crate::report::html::write_report_html(&a.out, "svrf experiment paper")?;
    let doc = serde_json::json!({"cars": cars, "means": json_means, "verdict": verdict, "seconds": seconds,
        "preset": a.preset, "pixel_steps": a.pixel_steps, "adv_steps": a.adv_steps});
    write(&a.out.join("summary.json"), serde_json::to_string_pretty(&doc).expect("serialisable").as_bytes())?;
    Ok(verdict)
}

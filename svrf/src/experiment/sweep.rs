//! `svrf sweep`: what accuracy costs in time. One held-out car, fitted from
//! its canonical view (+ the mirrored 180° view), once per point of a grid
//! that moves one knob at a time away from a base configuration (the `fast`
//! preset): samples per ray (coarse, fine), MLP width and depth, positional
//! encoding frequencies, the view-direction branch, image resolution, f32
//! against f64, the training data's supersampling, training steps, the
//! adversarial loss, and threads. Each point records its wall time, peak
//! memory, and quality against ground truth (canonical PSNR; novel-view
//! PSNR, SSIM, IoU). Writes `sweep.csv`, one Pareto plot of quality against
//! time per quality metric, the renderer's own trade-off table, and
//! `sweep.md`.

use crate::error::{ExperimentError, Result};
use crate::output::{create_dir, write};
use crate::report::plot::{pareto, pareto_front, Labelled};
use gan::checkpoint::AdversarialRun;
use gan::config::AdvConfig;
use gan::reals::RealView;
use gan::train::AdversarialTrainer;
use geometry::camera::Camera;
use geometry::image::Image;
use geometry::rig::{Rig, EVAL_ANGLES};
use nerf::config::{FitConfig, Preset};
use nerf::eval::evaluate;
use nerf::model::Model;
use nerf::run::{run, PixelRun, Progress, RunOptions, Steps};
use nerf::train::Trainer;
use nerf::views::supervised_views;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::PreparedMesh;
use serde::Serialize;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// What to sweep and where to write it.
#[derive(Clone, Debug)]
pub struct SweepConfig {
    /// A small grid (about 1–2 minutes) instead of the full one (about 25 minutes on 2 cores).
    pub quick: bool,
    pub out: PathBuf,
    /// Seed of the car and of every fit.
    pub seed: u64,
    /// Only the points of these knobs (and the base); empty: every knob.
    /// With a filter the renderer's trade-off table is not measured.
    pub only: Vec<String>,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig { quick: false, out: PathBuf::from("out/sweep"), seed: 0, only: Vec::new() }
    }
}

/// The points of `grid` that `only` keeps: the base and the named knobs.
fn select(points: Vec<Point>, only: &[String]) -> Result<Vec<Point>> {
    if only.is_empty() {
        return Ok(points);
    }
    let known: Vec<&str> = points.iter().map(|p| p.knob).collect();
    if let Some(bad) = only.iter().find(|k| !known.contains(&k.trim())) {
        let mut names: Vec<&str> = Vec::new();
        known.iter().filter(|k| **k != "base").for_each(|k| {
            if !names.contains(k) {
                names.push(k)
            }
        });
        return Err(ExperimentError::Config(format!("no knob {bad:?} in this grid: use one of {}", names.join(", "))));
    }
    Ok(points.into_iter().filter(|p| p.knob == "base" || only.iter().any(|k| k.trim() == p.knob)).collect())
}

/// One configuration of the grid.
#[derive(Clone, Debug)]
struct Point {
    knob: &'static str,
    value: String,
    fit: FitConfig,
    resolution: u32,
    supersample: u32,
    f64: bool,
    threads: usize,
    adversarial: bool,
    /// Generated views per adversarial step.
    adv_batch: usize,
}

/// One measured point (a row of `sweep.csv`).
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub knob: String,
    pub value: String,
    pub seconds: f64,
    pub data_seconds: f64,
    pub peak_rss_mb: f64,
    pub canonical_psnr: f64,
    pub novel_psnr: f64,
    pub novel_ssim: f64,
    pub novel_iou: f64,
    pub steps: u64,
    pub width: usize,
    pub depth: usize,
    pub coarse_samples: usize,
    pub fine_samples: usize,
    pub l_xyz: usize,
    pub viewdirs: bool,
    pub resolution: u32,
    pub precision: &'static str,
    pub supersample: u32,
    pub adversarial: bool,
    pub threads: usize,
}

const TARGET_CAR: usize = 2;

fn grid(quick: bool, threads: usize) -> Vec<Point> {
    let mut base_fit = FitConfig::preset(Preset::Fast);
    base_fit.train.steps = if quick { 30 } else { 400 };
    let base = Point {
        knob: "base",
        value: format!("fast, {} steps", base_fit.train.steps),
        fit: base_fit.clone(),
        resolution: 32,
        supersample: 1,
        f64: false,
        threads,
        adversarial: false,
        adv_batch: if quick { 2 } else { 4 },
    };
    let with = |knob: &'static str, value: String, f: &dyn Fn(&mut Point)| {
        let mut p = Point { knob, value, ..base.clone() };
        f(&mut p);
        p
    };
    let field = |d: usize, w: usize| {
        move |p: &mut Point| {
            p.fit.model.field.depth = d;
            p.fit.model.field.width = w;
            p.fit.model.field.skip = (d > 4).then_some(d / 2 + 1);
        }
    };
    let mut g = vec![base.clone()];
    let steps: &[u64] = if quick { &[15, 60] } else { &[125, 250, 1000] };
    for &s in steps {
        g.push(with("steps", s.to_string(), &|p| p.fit.train.steps = s));
    }
    let samples: &[usize] = if quick { &[16] } else { &[16, 128] };
    for &n in samples {
        g.push(with("coarse samples", n.to_string(), &|p| p.fit.model.coarse_samples = n));
    }
    let archs: &[(usize, usize)] = if quick { &[(4, 32)] } else { &[(4, 32), (4, 128), (8, 128)] };
    for &(d, w) in archs {
        g.push(with("MLP depth×width", format!("{d}×{w}"), &field(d, w)));
    }
    let freqs: &[usize] = if quick { &[4] } else { &[4, 6, 10] };
    for &l in freqs {
        g.push(with("PE frequencies", l.to_string(), &|p| p.fit.model.field.l_xyz = l));
    }
    g.push(with("resolution", "64".into(), &|p| p.resolution = 64));
    g.push(with("precision", "f64".into(), &|p| p.f64 = true));
    g.push(with("data supersampling", "2×2".into(), &|p| p.supersample = 2));
    g.push(with("threads", "1".into(), &|p| p.threads = 1));
    g.push(with("adversarial", "on".into(), &|p| p.adversarial = true));
    if !quick {
        g.push(with("fine samples", "64".into(), &|p| p.fit.model.fine_samples = 64));
        g.push(with("view directions", "on".into(), &|p| {
            p.fit.model.field.use_viewdirs = true;
            p.fit.model.field.l_dir = 4;
        }));
        g.push(with("resolution", "128".into(), &|p| p.resolution = 128));
        // Combined candidates for the presets.
        g.push(with("preset", "balanced".into(), &|p| {
            p.fit = FitConfig::preset(Preset::Balanced);
        }));
        g.push(with("preset", "quick".into(), &|p| p.fit = FitConfig::preset(Preset::Quick)));
        g.push(with("preset", "instant".into(), &|p| p.fit = FitConfig::preset(Preset::Instant)));
    }
    g
}

/// Resets the peak resident set size (Linux: `clear_refs` 5) so each point
/// reports its own peak; NaN elsewhere.
fn reset_peak_rss() {
    use std::io::Write;
    autodiff::release_free_memory();
    // /proc files cannot be truncated: open for writing only.
    if let Ok(mut f) = std::fs::OpenOptions::new().write(true).open("/proc/self/clear_refs") {
        let _ = f.write_all(b"5");
    }
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).map(|l| l.to_string()))
        .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok()))
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// The car's views at a resolution and supersampling: canonical, truth (2×2 reference).
struct Views {
    canonical: Image,
    truth: Vec<(Camera, Image)>,
}

fn render_views(scene: &PreparedMesh, res: u32, ss: u32) -> Views {
    let rig = Rig::with_out_size(res);
    let view = |a: f32, ss: u32| {
        let cfg = scene::config::SceneConfig { supersample: ss, ..dataset_scene() };
        render_view(&rig, scene, a, &cfg, String::new()).0.image.expect("rendered")
    };
    Views { canonical: view(0.0, ss), truth: EVAL_ANGLES.iter().map(|&a| (rig.camera(a), view(a, 2))).collect() }
}

/// Quality of a point: (canonical PSNR, novel PSNR, SSIM, IoU).
fn metrics<F: nerf::precision::Precision>(model: &Model<F>, truth: &[(Camera, Image)]) -> (f64, f64, f64, f64) {
    // The sweep's fits use the symmetry assumption: 0° and 180° are supervised.
    let e = evaluate(model, truth, None, &nerf::eval::supervised_angles(true));
    (e.canonical_psnr, e.novel_psnr, e.novel_ssim, e.novel_iou)
}

/// Runs `steps` to its total without writing anything; returns its wall time.
fn time_run<S: Steps>(steps: &mut S, total: u64) -> Result<f64> {
    let opts = RunOptions { dir: None, steps: total, checkpoint_every: 0, mark_done: false };
    Ok(run(steps, &opts, &mut |_, _, _| {})?.seconds)
}

fn fit_point(p: &Point, v: &Views, reals: &[RealView]) -> Result<(f64, f64, f64, f64, f64)> {
    let steps = p.fit.train.steps;
    let rig = Rig::with_out_size(p.resolution);
    let views = supervised_views(&rig, &v.canonical, 0.0, true, None)?;
    let (secs, (c, n, s, i)) = if p.adversarial {
        let cfg = AdvConfig { batch: p.adv_batch, rig, ..AdvConfig::default() };
        let mut tr = AdversarialTrainer::new(p.fit.clone(), cfg)?;
        let secs = time_run(&mut AdversarialRun { trainer: &mut tr, canonical: &v.canonical, reals }, steps)?;
        (secs, metrics(&tr.model, &v.truth))
    } else if p.f64 {
        let mut tr = Trainer::<f64>::with_precision(p.fit.clone());
        let secs = time_run(&mut PixelRun { trainer: &mut tr, views: &views }, steps)?;
        (secs, metrics(&tr.model, &v.truth))
    } else {
        let mut tr = Trainer::new(p.fit.clone());
        let secs = time_run(&mut PixelRun { trainer: &mut tr, views: &views }, steps)?;
        (secs, metrics(&tr.model, &v.truth))
    };
    Ok((secs, c, n, s, i))
}

/// The CSV row of point `p` with its measurements.
fn outcome(p: &Point, seconds: f64, data_seconds: f64, q: (f64, f64, f64, f64)) -> Outcome {
    let (canonical_psnr, novel_psnr, novel_ssim, novel_iou) = q;
    let f = &p.fit.model.field;
    Outcome {
        knob: p.knob.into(),
        value: p.value.clone(),
        seconds,
        data_seconds,
        peak_rss_mb: peak_rss_mb(),
        canonical_psnr,
        novel_psnr,
        novel_ssim,
        novel_iou,
        steps: p.fit.train.steps,
        width: f.width,
        depth: f.depth,
        coarse_samples: p.fit.model.coarse_samples,
        fine_samples: p.fit.model.fine_samples,
        l_xyz: f.l_xyz,
        viewdirs: f.use_viewdirs,
        resolution: p.resolution,
        precision: if p.f64 { "f64" } else { "f32" },
        supersample: p.supersample,
        adversarial: p.adversarial,
        threads: p.threads,
    }
}

/// Runs the sweep and writes its CSV, JSON, Pareto plots and markdown into `a.out`.
pub fn run_sweep(a: &SweepConfig, progress: &mut dyn Progress) -> Result<()> {
    let threads = rayon::current_num_threads();
    let points = select(grid(a.quick, threads), &a.only)?;
    create_dir(&a.out)?;
    let t_all = Instant::now();
    let scene = PreparedMesh::new(car(a.seed, TARGET_CAR).1)?;
    // Real views for the adversarial point: other cars, at 32×32.
    let reals: Vec<RealView> = (0..6)
        .filter(|&i| i != TARGET_CAR)
        .map(|i| PreparedMesh::new(car(a.seed, i).1))
        .collect::<std::result::Result<Vec<_>, _>>()?
        .iter()
        .enumerate()
        .flat_map(|(car, s)| {
            let v = render_views(s, 32, 1);
            v.truth.into_iter().map(move |(cam, image)| RealView {
                image,
                canonical: v.canonical.clone(),
                car,
                theta_deg: geometry::rig::ring_angle(&cam),
            })
        })
        .collect();
    let mut cache: HashMap<(u32, u32), (Views, f64)> = HashMap::new();
    progress.start("points", points.len() as u64);
    let mut rows = Vec::new();
    for p in &points {
        progress.update(rows.len() as u64, &format!("{} = {}", p.knob, p.value));
        let (views, data_seconds) = cache.entry((p.resolution, p.supersample)).or_insert_with(|| {
            let t = Instant::now();
            let v = render_views(&scene, p.resolution, p.supersample);
            (v, t.elapsed().as_secs_f64())
        });
        let (views, data_seconds) = (&*views, *data_seconds);
        reset_peak_rss();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(p.threads)
            .build()
            .map_err(|e| ExperimentError::Config(format!("thread pool: {e}")))?;
        let (seconds, canonical_psnr, novel_psnr, novel_ssim, novel_iou) = pool
            .install(|| fit_point(p, views, &reals))
            .map_err(|e| ExperimentError::Config(format!("sweep point {} = {}: {e}", p.knob, p.value)))?;
        rows.push(outcome(p, seconds, data_seconds, (canonical_psnr, novel_psnr, novel_ssim, novel_iou)));
    }
    progress.finish();
    let tradeoffs = if a.only.is_empty() { renderer_tradeoffs(a.quick, a.seed)? } else { Vec::new() };
    write_outputs(a, &rows, &tradeoffs, t_all.elapsed().as_secs_f64())
}

fn renderer_tradeoffs(quick: bool, seed: u64) -> Result<Vec<scene::tradeoffs::TradeoffRow>> {
    let all = scene::tradeoffs::settings();
    let (cars, angles, settings): (usize, &[f32], Vec<_>) = if quick {
        (1, &[30.0], [0, 1, 4, 6].iter().map(|&i| all[i].clone()).collect())
    } else {
        (3, &[0.0, 135.0], all)
    };
    let scenes = (0..cars).map(|i| PreparedMesh::new(car(seed, i).1)).collect::<std::result::Result<Vec<_>, _>>()?;
    Ok(scene::tradeoffs::measure(&scenes, angles, &settings))
}

/// (CSV column, plot label, short name in the table's "front" column).
const QUALITY: [(&str, &str, &str); 4] = [
    ("canonical_psnr", "canonical PSNR (dB)", "cPSNR"),
    ("novel_psnr", "novel-view PSNR (dB)", "nPSNR"),
    ("novel_ssim", "novel-view SSIM", "SSIM"),
    ("novel_iou", "novel-view silhouette IoU", "IoU"),
];

fn quality(o: &Outcome, key: &str) -> f64 {
    match key {
        "canonical_psnr" => o.canonical_psnr,
        "novel_psnr" => o.novel_psnr,
        "novel_ssim" => o.novel_ssim,
        _ => o.novel_iou,
    }
}

/// The measured points as `sweep.csv`.
fn to_csv(rows: &[Outcome]) -> Result<String> {
    let mut csv = String::from("knob,value,seconds,data_seconds,peak_rss_mb,canonical_psnr,novel_psnr,novel_ssim,novel_iou,steps,depth,width,coarse_samples,fine_samples,l_xyz,viewdirs,resolution,precision,supersample,adversarial,threads\n");
    for r in rows {
        writeln!(
            csv,
            "{},\"{}\",{:.3},{:.3},{:.1},{:.4},{:.4},{:.5},{:.5},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.knob,
            r.value,
            r.seconds,
            r.data_seconds,
            r.peak_rss_mb,
            r.canonical_psnr,
            r.novel_psnr,
            r.novel_ssim,
            r.novel_iou,
            r.steps,
            r.depth,
            r.width,
            r.coarse_samples,
            r.fine_samples,
            r.l_xyz,
            r.viewdirs,
            r.resolution,
            r.precision,
            r.supersample,
            r.adversarial,
            r.threads
        )?;
    }
    Ok(csv)
}

fn write_outputs(
    a: &SweepConfig,
    rows: &[Outcome],
    tradeoffs: &[scene::tradeoffs::TradeoffRow],
    total: f64,
) -> Result<()> {
    let csv = to_csv(rows)?;
    write(&a.out.join("sweep.csv"), csv.as_bytes())?;
    let mut md = format!(
        "# svrf sweep{}{}\n\nOne held-out car (procedural car {TARGET_CAR}, seed {}), fitted from its canonical 0° view and the mirrored 180° view; quality against 2×2-supersampled ground truth: canonical PSNR at 0°, novel-view means over 45, 90, 225 and 270° (0° and 180° are supervised). One knob moves at a time from the base point. Time is the fit's wall time (rendering the training data is `data s`). Total {total:.0} s.\n\n",
        if a.quick { " (--quick)" } else { "" },
        if a.only.is_empty() { String::new() } else { format!(" (--only {})", a.only.join(",")) },
        a.seed
    );
    md += "| knob | value | fit s | data s | peak MB | canonical PSNR | novel PSNR | novel SSIM | novel IoU | on the Pareto front of |\n|---|---|---|---|---|---|---|---|---|---|\n";
    let fronts: Vec<Vec<bool>> = QUALITY
        .iter()
        .map(|(k, _, _)| pareto_front(&rows.iter().map(|r| (r.seconds, quality(r, k))).collect::<Vec<_>>()))
        .collect();
    for (i, r) in rows.iter().enumerate() {
        let on: Vec<&str> =
            QUALITY.iter().zip(&fronts).filter(|(_, f)| f[i]).map(|((_, _, short), _)| *short).collect();
        writeln!(
            md,
            "| {} | {} | {:.1} | {:.2} | {:.0} | {:.2} | {:.2} | {:.3} | {:.3} | {} |",
            r.knob,
            r.value,
            r.seconds,
            r.data_seconds,
            r.peak_rss_mb,
            r.canonical_psnr,
            r.novel_psnr,
            r.novel_ssim,
            r.novel_iou,
            on.join(", ")
        )?;
    }
    for ((key, label, _), front) in QUALITY.iter().zip(&fronts) {
        let pts: Vec<Labelled> = rows
            .iter()
            .zip(front)
            .map(|(r, &f)| Labelled {
                label: format!("{}={}", r.knob, r.value),
                x: r.seconds,
                y: quality(r, key),
                front: f,
            })
            .collect();
        let png = a.out.join(format!("pareto_{key}.png"));
        pareto(&png, &format!("{label} against fit time"), "fit wall time (s, log)", label, &pts)?;
        writeln!(md, "\n![{label}](pareto_{key}.png)")?;
    }
    if !tradeoffs.is_empty() {
        md += "\n## The renderer's trade-off (training data)\n\n";
        md += &scene::tradeoffs::markdown(tradeoffs);
    }
    md += "\nThe gradient check's own trade-off (finite-difference error against h): `svrf gradcheck --h-curve DIR`, shown in docs/design/autodiff.md.\n";
    write(&a.out.join("sweep.md"), md.as_bytes())?;
    let doc = serde_json::json!({
        "points": rows,
        "renderer": tradeoffs,
        "seconds": total,
        "quick": a.quick,
        "only": a.only,
        "seed": a.seed,
        "threads": rayon::current_num_threads(),
    });
    write(&a.out.join("sweep.json"), serde_json::to_string_pretty(&doc).expect("serialisable").as_bytes())?;
    Ok(())
}

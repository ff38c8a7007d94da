//! What the occupancy grid and early stopping buy: the
//! `fast` preset fitted to five ring views of procedural car 2 (0°, 72°,
//! 144°, 216°, 288° at 32×32, 1000 steps of 1024 rays), without the grid,
//! with it, and with it plus early stopping (T < 10⁻⁴), measured by samples
//! evaluated per ray, fit time, render time and PSNR at the held-out 45°,
//! 90°, 180°, 225° and 270° against 2×2-supersampled truth. Also renders each
//! fit with its grid switched off, to show what skipping costs at render.
//!
//! `cargo run --release -p bench --features examples --example occupancy_tradeoff -- docs/results/occupancy-five-views.json`

use geometry::rig::{Rig, EVAL_ANGLES};
use nerf::config::{FitConfig, Preset};
use nerf::eval::evaluate;
use nerf::occupancy::OccupancyConfig;
use nerf::train::Trainer;
use nerf::views::TrainView;
use scene::config::SceneConfig;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::PreparedMesh;
use std::time::Instant;

const TRAIN_ANGLES: [f32; 5] = [0.0, 72.0, 144.0, 216.0, 288.0];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "occupancy-five-views.json".into());
    let steps: u64 = std::env::args().nth(2).map_or(Ok(1000), |s| s.parse())?;
    autodiff::set_threads(2);
    let scene = PreparedMesh::new(car(0, 2).1)?;
    let rig = Rig::with_out_size(32);
    let view = |a: f32, ss: u32| {
        let cfg = SceneConfig { supersample: ss, ..dataset_scene() };
        render_view(&rig, &scene, a, &cfg, String::new()).0.image.expect("rendered")
    };
    let views: Vec<TrainView> =
        TRAIN_ANGLES.iter().map(|&a| TrainView::new(&rig.camera(a), &view(a, 1), None)).collect::<Result<_, _>>()?;
    let truth: Vec<_> = EVAL_ANGLES.iter().map(|&a| (rig.camera(a), view(a, 2))).collect();
    let variants: [(&str, Option<OccupancyConfig>); 3] = [
        ("every sample", None),
        ("occupancy grid", Some(OccupancyConfig { early_stop: 0.0, ..OccupancyConfig::default() })),
        ("occupancy grid + early stop 1e-4", Some(OccupancyConfig::default())),
    ];
    let mut rows = Vec::new();
    for (name, occupancy) in variants {
        let mut cfg = FitConfig::preset(Preset::Fast);
        cfg.train.steps = steps;
        cfg.model.occupancy = occupancy;
        let mut tr = Trainer::new(cfg);
        let t = Instant::now();
        for _ in 0..steps {
            tr.step(&views)?;
        }
        let fit_s = t.elapsed().as_secs_f64();
        let (samples, rays) = tr.model.take_sample_counts();
        let t = Instant::now();
        let e = evaluate(&tr.model, &truth, None, &TRAIN_ANGLES);
        let render_s = t.elapsed().as_secs_f64();
        let (render_samples, render_rays) = tr.model.take_sample_counts();
        // The same fit rendered with every sample.
        let grid = tr.model.occupancy.take();
        let full = grid.as_ref().map(|_| evaluate(&tr.model, &truth, None, &TRAIN_ANGLES).novel_psnr);
        tr.model.occupancy = grid;
        let occupied = tr.model.occupancy.as_ref().map(|g| g.occupancy(&tr.model.params));
        let row = serde_json::json!({
            "variant": name,
            "fit_seconds": fit_s,
            "train_samples_per_ray": samples as f64 / rays as f64,
            "render_seconds": render_s,
            "render_samples_per_ray": render_samples as f64 / render_rays as f64,
            "held_out_psnr": e.novel_psnr,
            "held_out_ssim": e.novel_ssim,
            "held_out_psnr_rendered_without_grid": full,
            "occupied_cells": occupied,
        });
        println!("{row}");
        rows.push(row);
    }
    let doc = serde_json::json!({
        "command": format!("cargo run --release -p bench --features examples --example occupancy_tradeoff -- {out} {steps}"),
        "seed": 0,
        "date": std::env::var("SVRF_DATE").unwrap_or_default(),
        "commit": std::env::var("SVRF_COMMIT").unwrap_or_default(),
        "machine": "2 cores",
        "setup": format!("fast preset, procedural car 2 (seed 0), 5 ring views {TRAIN_ANGLES:?} at 32x32, {steps} steps of 1024 rays; held-out views {EVAL_ANGLES:?} against 2x2 truth; train samples per ray averaged over all steps (the grid is full for its 64 warm-up steps)"),
        "rows": rows,
    });
    let tmp = format!("{out}.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&doc)? + "\n")?;
    std::fs::rename(&tmp, &out)?;
    Ok(())
}

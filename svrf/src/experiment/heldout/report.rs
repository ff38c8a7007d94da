//! What the held-out evaluation measured, typed as `summary.json` holds it,
//! with the targets the later work is measured against, and `report.md`.

use super::{CarRecord, HeldOutConfig, Pose};
use crate::error::Result;
use crate::experiment::compare::Method;
use crate::experiment::compare::MethodSummary;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One input pose's rows.
#[derive(Clone, Debug, Serialize)]
pub struct PoseRows {
    pub pose: Pose,
    /// The evaluation angles the input (or its mirror) shows, kept out of the novel means.
    pub seen: Vec<f32>,
    pub methods: BTreeMap<&'static str, MethodSummary>,
}

/// The targets of the work that follows (ours), and where this run stands.
#[derive(Clone, Debug, Serialize)]
pub struct Targets {
    /// The best prior's novel IoU over `shuffled-input`'s, at least.
    pub shuffled_margin_iou: f64,
    /// ... and over `nearest-train-car`'s, at least.
    pub nearest_margin_iou: f64,
    /// On cars of a kind no prior trained on, at least.
    pub held_out_kinds_iou: f64,
    /// On real meshes from inputs at any pose, at least.
    pub real_meshes_iou: f64,
    /// The prior row with the best novel IoU, averaged over the poses.
    pub best_prior: Option<&'static str>,
    pub best_prior_iou: f64,
    /// What this run measured of the margins (NaN where a row did not run).
    pub measured_shuffled_margin_iou: f64,
    pub measured_nearest_margin_iou: f64,
    /// Each target this run can judge, met or not.
    pub met: BTreeMap<&'static str, bool>,
}

/// `summary.json` of a held-out evaluation.
#[derive(Clone, Debug, Serialize)]
pub struct HeldOutSummary {
    pub command: String,
    pub commit: String,
    pub date: String,
    pub set: &'static str,
    pub split: &'static str,
    /// The procedural fleet's seed (the priors' dataset seed).
    pub seed: u64,
    pub priors: BTreeMap<&'static str, String>,
    pub cars: Vec<CarRecord>,
    pub mean_nearest_train_iou: f64,
    pub poses: Vec<PoseRows>,
    pub targets: Targets,
}

/// `method`'s novel IoU averaged over the poses (NaN where it did not run).
fn mean_iou(poses: &[PoseRows], method: &str) -> f64 {
    let v: Vec<f64> = poses.iter().filter_map(|p| p.methods.get(method)).map(|r| r.mean.novel_iou).collect();
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

impl Targets {
    fn of(cfg: &HeldOutConfig, poses: &[PoseRows]) -> Targets {
        let best = cfg
            .methods
            .iter()
            .filter(|m| !m.is_baseline())
            .map(|m| (m.name(), mean_iou(poses, m.name())))
            .filter(|(_, iou)| iou.is_finite())
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let best_iou = best.map_or(f64::NAN, |b| b.1);
        let shuffled = best_iou - mean_iou(poses, Method::ShuffledInput.name());
        let nearest = best_iou - mean_iou(poses, Method::NearestTrainCar.name());
        let mut t = Targets {
            shuffled_margin_iou: 0.10,
            nearest_margin_iou: 0.03,
            held_out_kinds_iou: 0.82,
            real_meshes_iou: 0.85,
            best_prior: best.map(|b| b.0),
            best_prior_iou: best_iou,
            measured_shuffled_margin_iou: shuffled,
            measured_nearest_margin_iou: nearest,
            met: BTreeMap::new(),
        };
        if shuffled.is_finite() {
            t.met.insert("shuffled_margin_iou", shuffled >= t.shuffled_margin_iou);
        }
        if nearest.is_finite() {
            t.met.insert("nearest_margin_iou", nearest >= t.nearest_margin_iou);
        }
        if best_iou.is_finite() {
            match cfg.set.kind {
                super::SetKind::Kinds => {
                    t.met.insert("held_out_kinds_iou", best_iou >= t.held_out_kinds_iou);
                }
                super::SetKind::Meshes => {
                    t.met.insert("real_meshes_iou", best_iou >= t.real_meshes_iou);
                }
                super::SetKind::Procedural => {}
            }
        }
        t
    }
}

impl HeldOutSummary {
    pub(super) fn new(cfg: &HeldOutConfig, cars: Vec<CarRecord>, poses: Vec<PoseRows>) -> Self {
        let near: Vec<f64> = cars.iter().map(|c| c.nearest_train_iou).filter(|v| v.is_finite()).collect();
        let mut priors = BTreeMap::new();
        for m in &cfg.methods {
            let p = match m {
                Method::PriorGlobalFeedforward => &cfg.priors.global,
                Method::PriorPixelFeedforward => &cfg.priors.pixel,
                Method::PriorCs236 => &cfg.priors.cs236,
                Method::NearestTrainCar | Method::MeanCar | Method::Pixel | Method::Adversarial => continue,
                _ => &cfg.priors.default,
            };
            priors.insert(m.name(), p.display().to_string());
        }
        priors.insert("fleet", cfg.priors.default.display().to_string());
        HeldOutSummary {
            command: cfg.command.clone(),
            commit: crate::output::git_commit(),
            date: crate::output::utc_date(),
            set: cfg.set.kind.name(),
            split: cfg.set.split.name(),
            seed: cfg.set.seed,
            priors,
            mean_nearest_train_iou: near.iter().sum::<f64>() / near.len().max(1) as f64,
            targets: Targets::of(cfg, &poses),
            cars,
            poses,
        }
    }

    /// The mean scores of `m` at the pose `k` (None where it did not run).
    pub fn at(&self, k: usize, m: Method) -> Option<&MethodSummary> {
        self.poses.get(k).and_then(|p| p.methods.get(m.name()))
    }
}

/// `report.md`: the set, then one table per input pose.
pub(super) fn markdown(s: &HeldOutSummary) -> Result<String> {
    let mut out = String::new();
    writeln!(out, "# Held-out evaluation: the {} set, {} split\n", s.set, s.split)?;
    writeln!(
        out,
        "{} cars; their mean silhouette IoU to the nearest training car over the evaluation angles: {:.3}.\n",
        s.cars.len(),
        s.mean_nearest_train_iou
    )?;
    for p in &s.poses {
        writeln!(
            out,
            "## Input at azimuth {}°, elevation {}° (novel: the evaluation angles but {:?})\n",
            p.pose.azimuth_deg, p.pose.elevation_deg, p.seen
        )?;
        writeln!(out, "| method | novel PSNR | novel IoU | width ratio (truth) | 0° PSNR | s per car |")?;
        writeln!(out, "|---|---|---|---|---|---|")?;
        for (name, r) in &p.methods {
            let (m, sd) = (&r.mean, &r.std);
            writeln!(
                out,
                "| {name} | {:.2} ± {:.2} | {:.3} ± {:.3} | {:.2} ({:.2}) | {:.2} | {:.2} |",
                m.novel_psnr,
                sd.novel_psnr,
                m.novel_iou,
                sd.novel_iou,
                m.width_ratio,
                m.truth_width_ratio,
                m.canonical_psnr,
                m.seconds_per_car
            )?;
        }
        writeln!(out)?;
    }
    let t = &s.targets;
    writeln!(
        out,
        "Targets: best prior {} at IoU {:.3}; over shuffled-input by {:.3} (target ≥ {}), over nearest-train-car by {:.3} (target ≥ {}); met: {:?}",
        t.best_prior.unwrap_or("none"),
        t.best_prior_iou,
        t.measured_shuffled_margin_iou,
        t.shuffled_margin_iou,
        t.measured_nearest_margin_iou,
        t.nearest_margin_iou,
        t.met
    )?;
    Ok(out)
}

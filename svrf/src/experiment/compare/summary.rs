//! What `svrf experiment compare` measured, typed: per method the mean and
//! std over cars × seeds of each score, as `summary.json` holds them, and
//! the markdown table of `report.md`.

use super::{CompareConfig, Method};
use crate::error::Result;
use crate::experiment::paper_report::RunResult;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One run's scores, or their mean or std over runs. The colour error (the
/// paper's colour signal: the novel views' mean silhouette colour against
/// the input's) comes with the truth's own, since a front view's true
/// colour differs from the side's. A score no run measured is NaN (`null`
/// in `summary.json`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Scores {
    pub canonical_psnr: f64,
    pub novel_psnr: f64,
    pub novel_ssim: f64,
    pub novel_iou: f64,
    pub width_ratio: f64,
    pub truth_width_ratio: f64,
    pub colour_error: f64,
    pub truth_colour_error: f64,
    pub seconds_per_car: f64,
}

impl Scores {
    /// The scores of one run.
    pub fn of(r: &RunResult) -> Scores {
        Scores::of_evaluation(&r.eval, r.seconds)
    }

    /// The scores of one evaluation that took `seconds`.
    pub fn of_evaluation(e: &nerf::eval::Evaluation, seconds: f64) -> Scores {
        let seen = |a: f32| e.supervised_angles.iter().any(|&s| (s - a).abs() < 0.5);
        let truth_colour =
            nerf::eval::finite_mean(e.angles.iter().filter(|m| !seen(m.angle_deg)).map(|m| m.true_colour_error));
        Scores {
            canonical_psnr: e.canonical_psnr,
            novel_psnr: e.novel_psnr,
            novel_ssim: e.novel_ssim,
            novel_iou: e.novel_iou,
            width_ratio: e.width_ratio,
            truth_width_ratio: e.true_width_ratio,
            colour_error: e.novel_colour_error,
            truth_colour_error: truth_colour,
            seconds_per_car: seconds,
        }
    }

    /// Each score's mean and std over `runs`, skipping non-finite values.
    pub fn mean_std(runs: &[Scores]) -> (Scores, Scores) {
        let (mut mean, mut std) = ([f64::NAN; 9], [f64::NAN; 9]);
        for k in 0..9 {
            (mean[k], std[k]) = mean_std(&runs.iter().map(|r| r.to_array()[k]).collect::<Vec<_>>());
        }
        (Scores::from_array(mean), Scores::from_array(std))
    }

    fn to_array(self) -> [f64; 9] {
        let s = self;
        [
            s.canonical_psnr,
            s.novel_psnr,
            s.novel_ssim,
            s.novel_iou,
            s.width_ratio,
            s.truth_width_ratio,
            s.colour_error,
            s.truth_colour_error,
            s.seconds_per_car,
        ]
    }

    fn from_array(a: [f64; 9]) -> Scores {
        let [canonical_psnr, novel_psnr, novel_ssim, novel_iou, width_ratio, truth_width_ratio, colour_error, truth_colour_error, seconds_per_car] =
            a;
        Scores {
            canonical_psnr,
            novel_psnr,
            novel_ssim,
            novel_iou,
            width_ratio,
            truth_width_ratio,
            colour_error,
            truth_colour_error,
            seconds_per_car,
        }
    }

    /// Every score NaN: nothing measured.
    pub const NAN: Scores = Scores {
        canonical_psnr: f64::NAN,
        novel_psnr: f64::NAN,
        novel_ssim: f64::NAN,
        novel_iou: f64::NAN,
        width_ratio: f64::NAN,
        truth_width_ratio: f64::NAN,
        colour_error: f64::NAN,
        truth_colour_error: f64::NAN,
        seconds_per_car: f64::NAN,
    };
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt())
}

/// One method's row: the mean scores, and their std under `"std"`.
#[derive(Clone, Debug, Serialize)]
pub struct MethodSummary {
    #[serde(flatten)]
    pub mean: Scores,
    pub std: Scores,
}

/// `summary.json`: `{"cars": K, "seeds": S, "input_pose_deg": θ, "input":
/// style, "methods": {name: {score: mean, …, "std": {score: std}}}}`.
#[derive(Clone, Debug, Serialize)]
pub struct CompareSummary {
    pub cars: usize,
    pub seeds: usize,
    pub input_pose_deg: f32,
    pub input: &'static str,
    pub methods: BTreeMap<&'static str, MethodSummary>,
}

impl CompareSummary {
    pub(super) fn new(c: &CompareConfig, rows: &[(Method, Vec<Scores>)]) -> Self {
        let methods = rows
            .iter()
            .map(|(m, runs)| {
                let (mean, std) = Scores::mean_std(runs);
                (m.name(), MethodSummary { mean, std })
            })
            .collect();
        CompareSummary {
            cars: c.paper.cars,
            seeds: c.seeds,
            input_pose_deg: c.input_pose,
            input: c.input.name(),
            methods,
        }
    }

    /// The mean scores of `m` (NaN where it did not run).
    pub fn mean(&self, m: Method) -> Scores {
        self.methods.get(m.name()).map_or(Scores::NAN, |r| r.mean)
    }

    /// The std of the scores of `m` (NaN where it did not run).
    pub fn std(&self, m: Method) -> Scores {
        self.methods.get(m.name()).map_or(Scores::NAN, |r| r.std)
    }
}

/// `report.md`: the table of every method, then the grids.
pub(super) fn report(c: &CompareConfig, cars: &[String], summary: &CompareSummary) -> Result<String> {
    let mut s = String::new();
    writeln!(s, "# One view to a car: every method on {} held-out cars × {} seeds\n", c.paper.cars, c.seeds)?;
    if !c.meshes.is_empty() {
        writeln!(
            s,
            "Cars: the meshes {}, rendered like ours.\n",
            c.meshes.iter().map(|m| m.display().to_string()).collect::<Vec<_>>().join(", ")
        )?;
    }
    if c.input_pose != 0.0 {
        writeln!(
            s,
            "Input: the view at {}° (the canonical-PSNR column is still the 0° view, now unsupervised).\n",
            c.input_pose
        )?;
    }
    writeln!(s, "Novel views: 45°, 90°, 225°, 270° (no loss saw them). Mean ± std over cars × seeds.\n")?;
    writeln!(s, "| method | canonical PSNR | novel PSNR | novel SSIM | novel IoU | width ratio (truth) | colour error (truth) | s per car |")?;
    writeln!(s, "|---|---|---|---|---|---|---|---|")?;
    for &m in &c.methods {
        let (f, sd) = (summary.mean(m), summary.std(m));
        writeln!(
            s,
            "| {} | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.3} | {:.3} ± {:.3} | {:.2} ({:.2}) | {:.3} ({:.3}) | {:.1} |",
            m.name(),
            f.canonical_psnr,
            sd.canonical_psnr,
            f.novel_psnr,
            sd.novel_psnr,
            f.novel_ssim,
            f.novel_iou,
            sd.novel_iou,
            f.width_ratio,
            f.truth_width_ratio,
            f.colour_error,
            f.truth_colour_error,
            f.seconds_per_car
        )?;
    }
    writeln!(
        s,
        "\nGrids (rows: truth, then {}; columns: 0°, 45°, 90°, 180°, 225°, 270°):\n",
        c.methods.iter().map(|m| m.name()).collect::<Vec<_>>().join(", ")
    )?;
    for car in cars {
        writeln!(s, "![{car}]({car}/grid.png)")?;
    }
    Ok(s)
}

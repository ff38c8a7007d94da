//! The one evaluator: a model rendered at the ground truth's cameras and
//! compared per angle — PSNR, SSIM, silhouette IoU, silhouette width, and
//! the colour error against the canonical view — with the paper's two
//! positive signals (Sec. 2.11: "the 90° and 270° views look noticeably
//! narrow", and the colour match). The first is measured as
//! `geometry::metrics::width_ratio` (narrowest over widest silhouette over
//! 24 ring angles, through framing cameras), by [`width_ratio_of`] and
//! [`Evaluation::with_widths`], for the callers that report it. `svrf eval`, the experiment's report and the sweep all
//! use it.
//!
//! Supervised and unsupervised views are never mixed: the caller names the
//! angles some loss saw (0°, and 180° through the mirrored canonical view
//! with the symmetry assumption), and the novel-view means cover only the
//! others.

use crate::model::Model;
use crate::precision::Precision;
use geometry::camera::Camera;
use geometry::image::Image;
use geometry::metrics::{colour_error, psnr, silhouette_iou, silhouette_width, ssim, width_ratio};
use geometry::rig::{framing_camera, ring_angle, WIDTH_ANGLES, WIDTH_SIZE};
use serde::{Deserialize, Deserializer, Serialize};
use std::fmt::Write as _;

/// Metrics of one rendered angle against its ground truth.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AngleMetrics {
    pub angle_deg: f32,
    #[serde(deserialize_with = "nan_if_null")]
    pub psnr: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub ssim: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub iou: f64,
    pub width_px: u32,
    pub true_width_px: u32,
    /// ‖mean silhouette colour − that of the canonical view‖ (render, truth); NaN without a canonical view.
    #[serde(deserialize_with = "nan_if_null")]
    pub colour_error: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub true_colour_error: f64,
}

/// Every angle's metrics and their summaries.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Evaluation {
    pub angles: Vec<AngleMetrics>,
    #[serde(deserialize_with = "nan_if_null")]
    pub canonical_psnr: f64,
    /// The angles a loss saw (never in the novel-view means).
    pub supervised_angles: Vec<f32>,
    /// Mean PSNR over the supervised angles other than 0° (180° with the
    /// symmetry assumption); NaN when there are none.
    #[serde(deserialize_with = "nan_if_null")]
    pub supervised_psnr: f64,
    /// Means over the angles that no loss saw.
    #[serde(deserialize_with = "nan_if_null")]
    pub novel_psnr: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub novel_ssim: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub novel_iou: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub novel_colour_error: f64,
    /// `geometry::metrics::width_ratio` of the render and of the truth
    /// ([`Evaluation::with_widths`]); NaN where not measured.
    #[serde(deserialize_with = "nan_if_null")]
    pub width_ratio: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub true_width_ratio: f64,
}

/// serde_json writes a NaN (e.g. the width ratio of a run with no
/// silhouette at 0°) as `null`: read it back as NaN.
fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Mean of the finite values; NaN when there are none (e.g. a width ratio
/// of a run that renders no silhouette at 0°).
pub fn finite_mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// The angles a single-view fit at 0° supervises: 0°, and 180° (the
/// mirrored canonical view) with the symmetry assumption.
pub fn supervised_angles(symmetry: bool) -> Vec<f32> {
    if symmetry {
        vec![0.0, 180.0]
    } else {
        vec![0.0]
    }
}

/// Renders `model` at each truth camera and measures it against the truth
/// image (and `canonical`, for the colour error). `supervised` lists the
/// angles (degrees) some loss saw: they are kept out of the novel-view means.
pub fn evaluate<F: Precision>(
    model: &Model<F>,
    truth: &[(Camera, Image)],
    canonical: Option<&Image>,
    supervised: &[f32],
) -> Evaluation {
    evaluate_with(&|cam| model.render(cam).image, truth, canonical, supervised)
}

/// [`evaluate`] for any renderer (a prior conditioned on an input view, say).
pub fn evaluate_with(
    render: &dyn Fn(&Camera) -> Image,
    truth: &[(Camera, Image)],
    canonical: Option<&Image>,
    supervised: &[f32],
) -> Evaluation {
    let colour = |img: &Image| canonical.map_or(f64::NAN, |c| colour_error(img, c));
    let angles: Vec<AngleMetrics> = truth
        .iter()
        .map(|(cam, img)| {
            let r = render(cam);
            AngleMetrics {
                angle_deg: ring_angle(cam),
                psnr: psnr(&r, img),
                ssim: ssim(&r, img),
                iou: silhouette_iou(&r, img),
                width_px: silhouette_width(&r),
                true_width_px: silhouette_width(img),
                colour_error: colour(&r),
                true_colour_error: colour(img),
            }
        })
        .collect();
    let at = |deg: f32| angles.iter().find(|m| (m.angle_deg - deg).abs() < 0.5);
    let seen = |m: &AngleMetrics| supervised.iter().any(|&s| angle_gap(m.angle_deg, s) < 0.5);
    let novel = || angles.iter().filter(|m| !seen(m));
    Evaluation {
        canonical_psnr: at(0.0).map_or(f64::NAN, |m| m.psnr),
        supervised_angles: supervised.to_vec(),
        supervised_psnr: finite_mean(angles.iter().filter(|m| seen(m) && m.angle_deg.abs() > 0.5).map(|m| m.psnr)),
        novel_psnr: finite_mean(novel().map(|m| m.psnr)),
        novel_ssim: finite_mean(novel().map(|m| m.ssim)),
        novel_iou: finite_mean(novel().map(|m| m.iou)),
        novel_colour_error: finite_mean(novel().map(|m| m.colour_error)),
        width_ratio: f64::NAN,
        true_width_ratio: f64::NAN,
        angles,
    }
}

/// `geometry::metrics::width_ratio` of a renderer: its views at
/// `rig::WIDTH_ANGLES` through `rig::framing_camera` at `rig::WIDTH_SIZE`.
pub fn width_ratio_of(render: &dyn Fn(&Camera) -> Image) -> f64 {
    width_ratio(&width_views(render))
}

/// A renderer's views the width ratio is measured on.
pub fn width_views(render: &dyn Fn(&Camera) -> Image) -> Vec<Image> {
    WIDTH_ANGLES.iter().map(|&a| render(&framing_camera(a, WIDTH_SIZE))).collect()
}

/// The distance between two ring angles in degrees, in [0, 180].
fn angle_gap(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

impl Evaluation {
    /// This evaluation with its width ratios: the render's, measured with
    /// `render` ([`width_ratio_of`]), and the truth's from its width views
    /// (`scene::dataset::cars::width_views`; None: not measured).
    pub fn with_widths(mut self, render: &dyn Fn(&Camera) -> Image, truth: Option<&[Image]>) -> Evaluation {
        self.width_ratio = width_ratio_of(render);
        self.true_width_ratio = truth.map_or(f64::NAN, width_ratio);
        self
    }

    /// Means over every angle, 0° included: (PSNR, SSIM, IoU).
    pub fn mean_all(&self) -> (f64, f64, f64) {
        let m = |f: fn(&AngleMetrics) -> f64| finite_mean(self.angles.iter().map(f));
        (m(|a| a.psnr), m(|a| a.ssim), m(|a| a.iou))
    }

    /// The per-angle table and the summary line, as markdown.
    pub fn markdown(&self) -> String {
        let mut md = String::from(
            "| angle ° | PSNR dB | SSIM | IoU | width px (truth) | colour error (truth) |\n|---|---|---|---|---|---|\n",
        );
        for m in &self.angles {
            let _ = writeln!(
                md,
                "| {:.0} | {:.2} | {:.3} | {:.3} | {} ({}) | {:.3} ({:.3}) |",
                m.angle_deg, m.psnr, m.ssim, m.iou, m.width_px, m.true_width_px, m.colour_error, m.true_colour_error
            );
        }
        let _ = writeln!(
            md,
            "\nwidth ratio (narrowest ÷ widest over 24 ring angles): {:.3} (truth {:.3}); novel-view means (angles no loss saw; supervised: {:?}°): PSNR {:.2} dB, SSIM {:.3}, IoU {:.3}, colour error {:.3}; supervised views but 0°: PSNR {:.2} dB",
            self.width_ratio,
            self.true_width_ratio,
            self.supervised_angles,
            self.novel_psnr,
            self.novel_ssim,
            self.novel_iou,
            self.novel_colour_error,
            self.supervised_psnr
        );
        md
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::rig::Rig;

    /// An evaluation survives its JSON file, NaN (written as `null`) included:
    /// a finished experiment run is read back instead of evaluated again.
    #[test]
    fn an_evaluation_reads_back_from_its_json_with_its_nans() {
        let rig = Rig::default();
        let mut lit = Image::new(32, 32);
        lit.data[0] = [1.0, 1.0, 1.0, 1.0];
        let truth: Vec<_> = [0.0f32, 90.0].iter().map(|&a| (rig.camera(a), lit.clone())).collect();
        // A blank render has no silhouette: its width ratio is NaN.
        let e = evaluate_with(&|_| Image::new(32, 32), &truth, Some(&lit), &[0.0])
            .with_widths(&|_| Image::new(32, 32), None);
        assert!(e.width_ratio.is_nan());
        let back: Evaluation = serde_json::from_str(&serde_json::to_string(&e).unwrap()).unwrap();
        assert_eq!(serde_json::to_string(&back).unwrap(), serde_json::to_string(&e).unwrap());
        assert!(back.width_ratio.is_nan() && back.novel_psnr == e.novel_psnr);
    }
}

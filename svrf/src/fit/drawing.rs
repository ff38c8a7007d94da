//! `svrf fit --prior <sketch prior> --image drawing.png` as one call: the
//! drawing read from its strokes (`nerf::prior::drawing`), placed where the
//! prior's training cars sat, fed forward, and optionally fine-tuned on its
//! silhouette and fills (never on the strokes as paint); then written as a
//! fit folder like any prior fit.

use crate::error::{ExperimentError, Result};
use crate::output::{write, write_views};
use geometry::metrics::silhouette_iou;
use geometry::rig::Rig;
use nerf::prior::drawing::{Colours, Drawing};
use nerf::prior::finetune::{fine_tune, FineTuneConfig};
use nerf::prior::fitted::PriorFit;
use nerf::prior::sketch::{DrawingInput, InputStyle};
use nerf::render::Render;
use std::path::{Path, PathBuf};

/// What a drawing fit reports (also `fit.json`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct DrawingFitReport {
    pub mode: &'static str,
    pub prior: PathBuf,
    pub pose_deg: f32,
    pub seconds: f64,
    /// `fills` (the drawing's colours) or `neutral` (no colour fills found).
    pub colours: &'static str,
    /// The input view's render against the drawing's silhouette.
    pub silhouette_iou: f64,
    /// `geometry::metrics::width_ratio` of the fit (a car is narrower from the front).
    pub width_ratio: f64,
}

/// `geometry::metrics::width_ratio` of `model`'s renders (narrowest over
/// widest silhouette over 24 ring angles; NaN when one is empty).
pub fn width_ratio(model: &dyn Render) -> f64 {
    nerf::eval::width_ratio_of(&|cam| model.render(cam).image)
}

/// The sketch prior in `prior` applied to `drawing` seen at `pose_deg`,
/// fine-tuned with `fine` when given; the fit, its rig and its input.
pub fn drawing_fit(
    prior: &Path,
    drawing: &Drawing,
    pose_deg: f32,
    fine: Option<&FineTuneConfig>,
) -> Result<(PriorFit, Rig, DrawingInput)> {
    let (model, meta) = nerf::prior::train::load_prior(prior)?;
    if model.cfg.input != InputStyle::Sketch {
        return Err(ExperimentError::Config(format!(
            "{}: this prior takes {} inputs, not drawings; use a sketch prior (models/prior-sketch.safetensors)",
            prior.display(),
            model.cfg.input.name()
        )));
    }
    let rig = Rig::with_out_size(meta.image_size as u32);
    let input = DrawingInput::new(drawing, meta.image_size as u32, meta.drawing_frame);
    let mut fit = PriorFit::new(model, meta, input.image.clone(), pose_deg, &rig)?;
    if let Some(cfg) = fine {
        let render = fit.render(&fit.input.camera).image;
        fit.target = Some(input.fine_tune_target(&render));
        fine_tune(&mut fit, &rig, cfg)?;
    }
    Ok((fit, rig, input))
}

/// [`drawing_fit`] on the drawing in the file `path`, written to the fit
/// folder `out`: the checkpoint (for `svrf render`/`eval`/`export`), the
/// Fig. 8 row, a turntable GIF, the prior's view of the drawing
/// (`drawing_input.png`), its silhouette and `fit.json`.
pub fn fit_drawing(
    prior: &Path,
    path: &Path,
    pose_deg: f32,
    fine: Option<&FineTuneConfig>,
    out: &Path,
) -> Result<DrawingFitReport> {
    let t0 = std::time::Instant::now();
    let drawing = Drawing::read(path)?;
    let (fit, rig, input) = drawing_fit(prior, &drawing, pose_deg, fine)?;
    crate::output::create_dir(out)?;
    fit.save(out)?;
    let seconds = t0.elapsed().as_secs_f64();
    let back = fit.render(&fit.input.camera).image;
    let report = DrawingFitReport {
        mode: if fine.is_some() { "fine-tuned on the silhouette" } else { "feed-forward" },
        prior: prior.into(),
        pose_deg,
        seconds,
        colours: match input.colours {
            Colours::Fills => "fills",
            Colours::Neutral => "neutral",
        },
        silhouette_iou: silhouette_iou(&back, &input.silhouette),
        width_ratio: width_ratio(&fit),
    };
    input.image.save_png(&out.join("drawing_input.png"))?;
    let mut silhouette = input.silhouette.clone();
    silhouette.data.iter_mut().for_each(|p| *p = [p[3], p[3], p[3], 1.0]);
    silhouette.save_png(&out.join("silhouette.png"))?;
    let angles: Vec<f32> = geometry::rig::EVAL_ANGLES.iter().map(|a| a + pose_deg).collect();
    write_views(&fit, &rig, &angles, &out.join("views.png"), true, Some(&out.join("turntable.gif")), 4)?;
    write(&out.join("fit.json"), serde_json::to_string_pretty(&report).expect("serialisable").as_bytes())?;
    Ok(report)
}

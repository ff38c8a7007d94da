//! A prior applied to one image, as an ordinary checkpoint folder: the
//! prior's weights (`param/`), the input image (`input/image`, `(H, W, 4)`)
//! and its pose in the metadata, in `DIR/checkpoint.safetensors` with the
//! format tag `svrf-prior-fit-1`. `svrf render` and `svrf eval` open it
//! like any fit ([`load_renderer`]); rendering encodes the input once and
//! renders the asked camera (feed-forward).

use super::model::{Condition, InputView, PriorModel};
use super::train::PriorMeta;
use super::PriorError;
use crate::checkpoint::FILE;
use crate::model::Rendered;
use crate::render::Render;
use autodiff::io::TensorFile;
use autodiff::Tape;
use geometry::camera::Camera;
use geometry::image::Image;
use geometry::rig::Rig;
use ndarray::{Array2, Array3, ArrayD};
use std::collections::HashMap;
use std::path::Path;

const FORMAT: &str = "svrf-prior-fit-1";

/// A prior conditioned on one input view: feed-forward (the condition is
/// the encoder's), or fine-tuned (weights and condition optimised on the
/// input, `finetune`).
pub struct PriorFit {
    pub model: PriorModel,
    pub meta: PriorMeta,
    pub input: InputView,
    pub pose_deg: f32,
    /// A fine-tuned condition (latent code or projected map), used instead of encoding the input.
    pub condition: Option<ArrayD<f32>>,
    /// What fine-tuning fits at the input pose, when not the input itself
    /// (a drawing's silhouette and fills: `prior::sketch::DrawingInput`); not saved.
    pub target: Option<Image>,
}

impl Render for PriorFit {
    fn render(&self, camera: &Camera) -> Rendered {
        let Some(c) = &self.condition else { return self.model.render(&self.input, camera) };
        let mut tape = Tape::new();
        tape.no_grad(|t| {
            let v = t.constant(c.clone());
            let cond = Condition::of(self.model.cfg.conditioning, v, self.input.camera);
            self.model.render_condition(t, &cond, camera)
        })
    }
    fn query(&self, points: &Array2<f32>, _dirs: &Array2<f32>) -> (Vec<f32>, Vec<[f32; 3]>) {
        let mut tape = Tape::new();
        tape.no_grad(|t| {
            let cond = match &self.condition {
                Some(c) => {
                    let v = t.constant(c.clone());
                    Condition::of(self.model.cfg.conditioning, v, self.input.camera)
                }
                None => self.model.encode(t, std::slice::from_ref(&self.input)).remove(0),
            };
            self.model.query(t, &cond, points)
        })
    }
}

impl PriorFit {
    /// The prior `model` applied to `image` seen at `pose_deg` on `rig`.
    pub fn new(
        model: PriorModel,
        meta: PriorMeta,
        image: Image,
        pose_deg: f32,
        rig: &Rig,
    ) -> Result<PriorFit, PriorError> {
        if (image.width as usize, image.height as usize) != (meta.image_size, meta.image_size) {
            return Err(PriorError::Config(format!(
                "the image is {}×{} px but the prior takes {2}×{2} px inputs",
                image.width, image.height, meta.image_size
            )));
        }
        let camera = rig.camera(pose_deg);
        Ok(PriorFit { model, meta, input: InputView { camera, image }, pose_deg, condition: None, target: None })
    }

    /// Writes `dir/checkpoint.safetensors`.
    pub fn save(&self, dir: &Path) -> Result<(), PriorError> {
        let mut tensors = self.model.params.to_tensors("param/");
        let img = &self.input.image;
        let (w, h) = (img.width as usize, img.height as usize);
        let pixels = Array3::from_shape_fn((h, w, 4), |(y, x, c)| img.data[y * w + x][c]).into_dyn();
        tensors.push(("input/image".into(), pixels));
        if let Some(c) = &self.condition {
            tensors.push(("input/condition".into(), c.clone()));
        }
        let mut metadata = HashMap::new();
        metadata.insert("format".into(), FORMAT.into());
        metadata.insert("prior".into(), serde_json::to_string(&self.meta).expect("serialisable"));
        metadata.insert("pose_deg".into(), self.pose_deg.to_string());
        metadata.insert("camera".into(), serde_json::to_string(&self.input.camera.c2w).expect("serialisable"));
        metadata.insert("fov_x".into(), self.input.camera.fov_x.to_string());
        Ok(TensorFile { tensors, metadata }.save(&dir.join(FILE))?)
    }

    /// Reads a folder written by [`PriorFit::save`].
    pub fn load(dir: &Path) -> Result<PriorFit, PriorError> {
        let path = dir.join(FILE);
        let file = TensorFile::<f32>::load(&path)?;
        let bad = |msg: &str| PriorError::File { path: path.clone(), msg: msg.into() };
        if file.metadata.get("format").map(String::as_str) != Some(FORMAT) {
            return Err(bad("not a prior fit"));
        }
        let meta: PriorMeta = file
            .metadata
            .get("prior")
            .and_then(|m| serde_json::from_str(m).ok())
            .ok_or_else(|| bad("its prior metadata is missing or malformed"))?;
        let mut model = PriorModel::new(meta.config.clone(), meta.image_size, meta.train.seed);
        model.params.load_tensors(&file, "param/", &path)?;
        let pixels: &ArrayD<f32> = file.get("input/image").ok_or_else(|| bad("the input image is missing"))?;
        let s = pixels.shape();
        if s.len() != 3 || s[2] != 4 || s[0] != meta.image_size || s[1] != meta.image_size {
            return Err(bad("the input image has the wrong shape"));
        }
        let (h, w) = (s[0], s[1]);
        let data = (0..h * w).map(|k| [0, 1, 2, 3].map(|c| pixels[[k / w, k % w, c]])).collect();
        let image = Image { width: w as u32, height: h as u32, data };
        let num = |k: &str| file.metadata.get(k).and_then(|v| v.parse::<f32>().ok()).filter(|v| v.is_finite());
        let pose_deg = num("pose_deg").ok_or_else(|| bad("pose_deg is missing or not finite"))?;
        let c2w = file
            .metadata
            .get("camera")
            .and_then(|m| serde_json::from_str::<glam::Mat4>(m).ok())
            .ok_or_else(|| bad("the input camera is missing or malformed"))?;
        let fov_x = num("fov_x").ok_or_else(|| bad("fov_x is missing or not finite"))?;
        let camera = Camera { c2w, width: w as u32, height: h as u32, fov_x, near: geometry::camera::PAPER_NEAR };
        camera.validate().map_err(|e| bad(&format!("the input camera is invalid: {e}")))?;
        let condition = file.get("input/condition").cloned();
        if let Some(c) = &condition {
            let want = model.condition_value(&InputView { camera, image: image.clone() });
            if c.shape() != want.shape() || !c.iter().all(|v| v.is_finite()) {
                return Err(bad("the fine-tuned condition has the wrong shape or non-finite values"));
            }
        }
        Ok(PriorFit { model, meta, input: InputView { camera, image }, pose_deg, condition, target: None })
    }
}

/// The renderer in a checkpoint folder: a prior fit, or any field checkpoint.
pub fn load_renderer(dir: &Path) -> Result<Box<dyn Render>, crate::train::FitError> {
    let (path, file) = crate::checkpoint::open(dir)?;
    if file.metadata.get("format").map(String::as_str) == Some(FORMAT) {
        return PriorFit::load(dir)
            .map(|p| Box::new(p) as Box<dyn Render>)
            .map_err(|e| crate::train::FitError::Checkpoint { path, msg: e.to_string() });
    }
    Ok(Box::new(crate::checkpoint::load_model(dir, None)?))
}

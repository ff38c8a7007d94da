//! The sketch prior's inputs: a drawing redrawn by `drawing` as
//! the prior sees it, for training (the renderer's sketches, as drawn) and
//! for use (a user's drawing, placed where the training cars sat).
//!
//! Each training car has two inputs: its sketch with the fills' colours,
//! and the same sketch in neutral grey; with the grey one, the car's
//! targets are grey too (their luma), so a drawing without colour gives a
//! car in neutral colours rather than a guessed paint (ours).

use super::model::InputView;
use crate::prior::drawing::{Colours, Drawing, Frame, Placement};
use geometry::camera::Camera;
use geometry::image::Image;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// What a prior takes as its input view.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum InputStyle {
    /// A render or photo of the car over black (priors written before this option).
    #[default]
    Photo,
    /// A drawing (`drawing`), redrawn as strokes, fills and silhouette.
    Sketch,
}

impl InputStyle {
    pub fn name(self) -> &'static str {
        match self {
            InputStyle::Photo => "photo",
            InputStyle::Sketch => "sketch",
        }
    }
}

/// A training car's two sketch inputs at `size`²: with its fills' colours, and neutral.
pub fn training_inputs(drawing: &Drawing, camera: Camera, size: u32) -> [InputView; 2] {
    [Colours::Fills, Colours::Neutral].map(|c| InputView { camera, image: drawing.input(size, Placement::AsDrawn, c) })
}

/// The colours a user's drawing is redrawn with: its fills' when it has any.
pub fn colours_of(drawing: &Drawing) -> Colours {
    if drawing.coloured {
        Colours::Fills
    } else {
        Colours::Neutral
    }
}

/// Targets `(R, 3)` made grey: each row its luma (premultiplied stays premultiplied).
pub fn grey(target: &Array2<f32>) -> Array2<f32> {
    let mut out = target.clone();
    for mut row in out.rows_mut() {
        let y = 0.299 * row[0] + 0.587 * row[1] + 0.114 * row[2];
        row.fill(y);
    }
    out
}

/// The mean placement of the training cars' silhouettes, where a user's
/// drawing is put ([`Placement::Fit`]).
pub fn mean_frame(drawings: &[Drawing]) -> Option<Frame> {
    if drawings.is_empty() {
        return None;
    }
    let n = drawings.len() as f32;
    let frames: Vec<Frame> = drawings.iter().map(Drawing::frame).collect();
    Some(Frame {
        height: frames.iter().map(|f| f.height).sum::<f32>() / n,
        bottom: frames.iter().map(|f| f.bottom).sum::<f32>() / n,
        centre_x: frames.iter().map(|f| f.centre_x).sum::<f32>() / n,
    })
}

/// A user's drawing as the prior's input at `size`², placed at `frame`
/// (as drawn when the prior has none), and the silhouette and fill targets
/// the fine-tuning fits.
pub struct DrawingInput {
    pub image: Image,
    pub colours: Colours,
    pub silhouette: Image,
    pub fill: Image,
}

impl DrawingInput {
    pub fn new(drawing: &Drawing, size: u32, frame: Option<Frame>) -> DrawingInput {
        let place = frame.map_or(Placement::AsDrawn, Placement::Fit);
        let colours = colours_of(drawing);
        let (silhouette, fill) = drawing.targets(size, place);
        DrawingInput { image: drawing.input(size, place, colours), colours, silhouette, fill }
    }

    /// The image fine-tuning fits, from the prior's own render `render` of
    /// the input view: the silhouette as alpha; the fills' colours where
    /// known (coloured drawings), the render's colour elsewhere — never the
    /// strokes as paint.
    pub fn fine_tune_target(&self, render: &Image) -> Image {
        let mut out = self.silhouette.clone();
        for (k, p) in out.data.iter_mut().enumerate() {
            let a = p[3];
            let r = render.data[k];
            let own =
                [0, 1, 2].map(|c| if r[3] > 1e-3 { (r[c] / r[3]).min(1.0) } else { crate::prior::drawing::NEUTRAL });
            let f = self.fill.data[k];
            let colour = if self.colours == Colours::Fills && f[3] > 0.5 {
                [0, 1, 2].map(|c| f[c] / f[3])
            } else if self.colours == Colours::Neutral {
                let y = 0.299 * own[0] + 0.587 * own[1] + 0.114 * own[2];
                [y; 3]
            } else {
                own
            };
            *p = [colour[0] * a, colour[1] * a, colour[2] * a, a];
        }
        out
    }
}

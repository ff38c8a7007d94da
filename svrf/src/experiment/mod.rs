//! Experiments built on the trainers: the paper's experiment on K held-out
//! cars ([`paper`]), every method on held-out cars ([`compare`]), the main
//! job ([`demo`]) and the measured accuracy/time sweep ([`sweep`]); with the
//! settings and the errors they share. Their reports are `crate::report`'s.

pub mod compare;
pub mod demo;
pub mod paper;
pub mod sweep;

use gan::config::{AdvConfig, AdvInit};
use nerf::config::Preset;
use std::path::PathBuf;

/// Every setting of the experiment, with its defaults.
#[derive(Clone, Debug)]
pub struct PaperConfig {
    /// Held-out cars to fit (the paper: 1); metrics are averaged over them.
    pub cars: usize,
    /// Held-out cars passed over before the `cars` that are fitted (car k
    /// still uses seed + k): one car of a larger experiment at a time.
    pub skip_cars: usize,
    /// A dataset from `svrf dataset` (None: generate one into OUT/cars).
    pub dataset: Option<PathBuf>,
    /// Cars to generate when no dataset is given (train + held out; the paper: 317).
    pub dataset_cars: usize,
    pub preset: Preset,
    /// Steps of run (a), pixel loss only.
    pub pixel_steps: u64,
    /// Steps of run (b), pixel + adversarial loss.
    pub adv_steps: u64,
    pub adv_init: AdvInit,
    pub adv: AdvConfig,
    pub checkpoint_every: u64,
    /// Random seed (car k uses seed + k).
    pub seed: u64,
    pub out: PathBuf,
}

impl Default for PaperConfig {
    fn default() -> Self {
        PaperConfig {
            cars: 3,
            skip_cars: 0,
            dataset: None,
            dataset_cars: 60,
            preset: Preset::Fast,
            pixel_steps: 2000,
            adv_steps: 400,
            adv_init: AdvInit::Scratch,
            adv: AdvConfig::default(),
            checkpoint_every: 100,
            seed: 0,
            out: PathBuf::from("out/experiment"),
        }
    }
}

/// What can stop an experiment, naming the file or the run.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("{0}")]
    Config(String),
    /// What was being done, in front of what went wrong.
    #[error("{what}")]
    Context {
        what: String,
        #[source]
        source: Box<ExperimentError>,
    },
    #[error("{path}: {msg}")]
    File { path: PathBuf, msg: String },
    #[error("plot: {0}")]
    Plot(String),
    #[error("formatting a report: {0}")]
    Fmt(#[from] std::fmt::Error),
    #[error(transparent)]
    Train(#[from] gan::error::TrainError),
    #[error(transparent)]
    Fit(#[from] nerf::train::FitError),
    #[error(transparent)]
    Run(#[from] nerf::run::RunError),
    #[error(transparent)]
    Dataset(#[from] scene::dataset::DatasetError),
    #[error(transparent)]
    Image(#[from] geometry::image::ImageError),
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    #[error(transparent)]
    View(#[from] nerf::views::ViewError),
    #[error(transparent)]
    Autodiff(#[from] autodiff::Error),
    #[error(transparent)]
    Prior(#[from] nerf::prior::PriorError),
    #[error(transparent)]
    Drawing(#[from] nerf::drawing::DrawingError),
}

impl ExperimentError {
    /// This error with `what` in front, as its cause.
    pub fn context(self, what: impl Into<String>) -> Self {
        ExperimentError::Context { what: what.into(), source: Box::new(self) }
    }
}

/// An experiment's result.
pub type Result<T> = std::result::Result<T, ExperimentError>;

/// Writes `bytes` to `path` atomically.
pub(crate) fn write(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    Ok(autodiff::io::atomic_write(path, bytes)?)
}

/// Creates the folder `dir`.
pub(crate) fn create_dir(dir: &std::path::Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| ExperimentError::File { path: dir.into(), msg: e.to_string() })
}

/// Nearest-neighbour upscale, for viewing 32×32 renders.
pub fn upscale(img: &geometry::image::Image, k: u32) -> geometry::image::Image {
    let mut out = geometry::image::Image::new(img.width * k, img.height * k);
    for y in 0..out.height {
        for x in 0..out.width {
            out.data[(y * out.width + x) as usize] = img.at(x / k, y / k);
        }
    }
    out
}

/// Writes the Fig. 8 row of `model` at `angles` through `rig` (with depth
/// and opacity rows when `depth`) to `out`, and a 36-frame turntable to `gif`
/// (with its frames in one row beside it, `gif` as `.png`, for `report.html`).
pub fn write_views(
    model: &dyn nerf::render::Render,
    rig: &geometry::rig::Rig,
    angles: &[f32],
    out: &std::path::Path,
    depth: bool,
    gif: Option<&std::path::Path>,
    scale: u32,
) -> Result<()> {
    use nerf::model::{depth_image, opacity_image};
    let renders: Vec<_> = angles.iter().map(|&deg| model.render(&rig.camera(deg))).collect();
    let mut tiles: Vec<geometry::image::Image> = renders.iter().map(|r| r.image.clone()).collect();
    if depth {
        let (near, far) = model.bound().near_far(&rig.camera(0.0));
        tiles.extend(renders.iter().map(|r| depth_image(r, near, far)));
        tiles.extend(renders.iter().map(opacity_image));
    }
    let tiles: Vec<_> = tiles.iter().map(|t| upscale(t, scale)).collect();
    geometry::image::Image::grid(&tiles, angles.len()).save_png(out)?;
    if let Some(g) = gif {
        let frames: Vec<_> =
            (0..36).map(|k| upscale(&model.render(&rig.camera(k as f32 * 10.0)).image, scale)).collect();
        geometry::image::Image::save_gif(&frames, g)?;
        // The same frames side by side, for report.html's slider.
        geometry::image::Image::grid(&frames, frames.len()).save_png(&g.with_extension("png"))?;
    }
    Ok(())
}

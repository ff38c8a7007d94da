//! The car dataset that stands in for ShapeNet cars rendered with pbrt
//! (Sec. 2.9.3): procedural cars (and any meshes the user adds), each
//! rendered on the paper's camera ring at random angles, at 256×256, cropped
//! by 30 px a side and area-resized to 32×32 (Sec. 2.9.4) with the field of
//! view of eq. (4).
//!
//! Layout (NeRF-synthetic in every folder):
//! ```text
//! DIR/split.json                     train and held-out car names, the settings
//! DIR/<car>/transforms.json          the car's views at random angles
//! DIR/<car>/canonical/transforms.json  its canonical view (θ = 0), set aside
//! DIR/<car>/eval/transforms.json     held-out cars: ground truth at 0, 45, 90, 180, 225, 270°
//! ```

use super::{nerf_synthetic, DatasetError, View};
use crate::camera::{Camera, PAPER_FOV_DEG, RING_RADIUS};
use crate::scene::config::SceneConfig;
use crate::scene::import::{load_mesh, Front};
use crate::scene::procedural;
use crate::scene::render::{render, PreparedMesh, RenderStats};
use crate::scene::Mesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The angles of the paper's Fig. 8 rows.
pub const EVAL_ANGLES: [f32; 6] = [0.0, 45.0, 90.0, 180.0, 225.0, 270.0];

/// How a view is rendered and shrunk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImagePipeline {
    /// Render size (the paper: 256).
    pub render_size: u32,
    /// Pixels removed from each side (the paper: 30).
    pub crop: u32,
    /// Final size (the paper: 32).
    pub out_size: u32,
}

impl Default for ImagePipeline {
    fn default() -> Self {
        ImagePipeline { render_size: 256, crop: 30, out_size: 32 }
    }
}

impl ImagePipeline {
    /// The camera of the final image at `theta_deg`: the ring camera, cropped
    /// (eq. 4), then resized (same field of view).
    pub fn final_camera(&self, theta_deg: f32) -> Camera {
        Camera::paper(theta_deg, self.render_size).cropped(self.crop).resized(self.out_size, self.out_size)
    }

    /// Renders, crops and resizes one view.
    pub fn view(&self, scene: &PreparedMesh, theta_deg: f32, cfg: &SceneConfig, name: String) -> (View, RenderStats) {
        let cam = Camera::on_ring(theta_deg, 0.0, RING_RADIUS, PAPER_FOV_DEG, self.render_size, self.render_size);
        let r = render(scene, &cam, cfg);
        let img = r.image.crop(self.crop).resize_area(self.out_size, self.out_size);
        let c = self.final_camera(theta_deg);
        (View { name, c2w: c.c2w, fov_x: c.fov_x, width: c.width, height: c.height, image: Some(img) }, r.stats)
    }
}

/// What `svrf dataset` makes.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DatasetConfig {
    pub cars: usize,
    pub views: usize,
    pub seed: u64,
    /// Cars held out of the discriminator's training set (the last ones).
    pub held_out: usize,
    pub pipeline: ImagePipeline,
    #[serde(skip)]
    pub scene: SceneConfig,
    /// Extra meshes (OBJ/glTF), added after the procedural cars.
    pub meshes: Vec<PathBuf>,
    /// Where the extra meshes' front points.
    #[serde(skip)]
    pub front: Front,
}

/// The dataset's default scene: the paper's lights and every effect, but
/// 1×1 samples: the 256 → 196 → 32 area resize already averages ~37
/// rays per final pixel, and measured against 4×4 supersampling the 1×1
/// image differs by 0.39/255 on average where 2×2 costs 3.6× the time for
/// 0.14/255 (README, "What each effect costs").
pub fn dataset_scene() -> SceneConfig {
    SceneConfig { supersample: 1, ..SceneConfig::default() }
}

impl Default for DatasetConfig {
    /// The paper's size: 317 cars × 6 views = 1902 images.
    fn default() -> Self {
        DatasetConfig {
            cars: 317,
            views: 6,
            seed: 0,
            held_out: 1,
            pipeline: ImagePipeline::default(),
            scene: dataset_scene(),
            meshes: Vec::new(),
            front: Front::PlusZ,
        }
    }
}

/// The split file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Split {
    pub train: Vec<String>,
    pub held_out: Vec<String>,
    pub views_per_car: usize,
    pub seed: u64,
    pub pipeline: ImagePipeline,
}

impl Split {
    /// Reads `DIR/split.json`.
    pub fn load(dir: &Path) -> Result<Split, DatasetError> {
        let p = dir.join("split.json");
        serde_json::from_str(&super::read_text(&p)?)
            .map_err(|e| DatasetError::Format { path: p, msg: format!("malformed split file: {e}") })
    }
}

/// What generating cost.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    pub images: usize,
    pub stats: RenderStats,
    pub warnings: Vec<String>,
    pub split: Option<Split>,
}

/// Every model of the dataset: procedural cars, then imported meshes.
fn models(cfg: &DatasetConfig, warnings: &mut Vec<String>) -> Result<Vec<Mesh>, DatasetError> {
    let mut out: Vec<Mesh> = (0..cfg.cars).map(|i| procedural::car(cfg.seed, i).1).collect();
    for p in &cfg.meshes {
        let imported = load_mesh(p, cfg.front)?;
        warnings.extend(imported.warnings);
        out.push(imported.mesh);
    }
    Ok(out)
}

/// Generates the dataset into `out`; `progress(done, total)` is called after
/// every car.
pub fn generate(out: &Path, cfg: &DatasetConfig, progress: impl Fn(usize, usize)) -> Result<Summary, DatasetError> {
    let mut summary = Summary::default();
    let meshes = models(cfg, &mut summary.warnings)?;
    if meshes.is_empty() {
        return Err(DatasetError::Format {
            path: out.into(),
            msg: "no cars to render (--cars 0 and no --mesh)".into(),
        });
    }
    let total = meshes.len();
    let held = cfg.held_out.min(total.saturating_sub(1));
    let mut split = Split {
        train: Vec::new(),
        held_out: Vec::new(),
        views_per_car: cfg.views,
        seed: cfg.seed,
        pipeline: cfg.pipeline.clone(),
    };
    for (k, mesh) in meshes.into_iter().enumerate() {
        let name = mesh.name.clone();
        let dir = out.join(&name);
        let scene = PreparedMesh::new(mesh)?;
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed.wrapping_add(1 + k as u64));
        let mut views = Vec::with_capacity(cfg.views);
        for v in 0..cfg.views {
            let theta = rng.gen_range(0.0f32..360.0);
            let (view, s) = cfg.pipeline.view(&scene, theta, &cfg.scene, format!("r_{v}"));
            summary.stats = summary.stats + s;
            views.push(view);
        }
        nerf_synthetic::write(&dir, &views)?;
        let (canon, s) = cfg.pipeline.view(&scene, 0.0, &cfg.scene, "canonical".into());
        summary.stats = summary.stats + s;
        nerf_synthetic::write(&dir.join("canonical"), &[canon])?;
        summary.images += cfg.views + 1;
        if k >= total - held {
            let mut eval = Vec::new();
            for a in EVAL_ANGLES {
                let (view, s) = cfg.pipeline.view(&scene, a, &cfg.scene, format!("deg_{a:03.0}"));
                summary.stats = summary.stats + s;
                eval.push(view);
            }
            nerf_synthetic::write(&dir.join("eval"), &eval)?;
            summary.images += EVAL_ANGLES.len();
            split.held_out.push(name);
        } else {
            split.train.push(name);
        }
        progress(k + 1, total);
    }
    let json = serde_json::to_string_pretty(&split).expect("serialisable");
    let path = out.join("split.json");
    autodiff::io::atomic_write(&path, json.as_bytes())
        .map_err(|e| DatasetError::Format { path, msg: e.to_string() })?;
    summary.split = Some(split);
    Ok(summary)
}

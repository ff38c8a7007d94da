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
use crate::rig::{Rig, EVAL_ANGLES};
use crate::scene::config::SceneConfig;
use crate::scene::import::{load_mesh, Front};
use crate::scene::procedural;
use crate::scene::render::{render, PreparedMesh, RenderStats};
use crate::scene::Mesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Renders one view of `scene` at `theta_deg` through `rig`: the ring
/// camera's render, cropped (eq. 4) and area-resized, with the final camera.
pub fn render_view(
    rig: &Rig,
    scene: &PreparedMesh,
    theta_deg: f32,
    cfg: &SceneConfig,
    name: String,
) -> (View, RenderStats) {
    let r = render(scene, &rig.render_camera(theta_deg), cfg);
    let img = r.image.crop(rig.crop).resize_area(rig.out_size, rig.out_size);
    let c = rig.camera(theta_deg);
    (View { name, c2w: c.c2w, fov_x: c.fov_x, width: c.width, height: c.height, image: Some(img) }, r.stats)
}

/// What `svrf dataset` makes.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DatasetConfig {
    pub cars: usize,
    pub views: usize,
    pub seed: u64,
    /// Cars held out of the discriminator's training set (the last ones).
    pub held_out: usize,
    #[serde(rename = "pipeline")]
    pub rig: Rig,
    #[serde(skip)]
    pub scene: SceneConfig,
    /// Extra meshes (OBJ/glTF), added after the procedural cars.
    pub meshes: Vec<PathBuf>,
    /// Where the extra meshes' front points.
    #[serde(skip)]
    pub front: Front,
}

/// The dataset's default scene: every effect of the paper's scene, the
/// mirror-symmetric pair of spotlights, one above each side of the car
/// ([`SceneConfig::mirror_symmetric`]), and 1×1 samples.
///
/// * Lights: under Fig. 3's pair (front-left, rear-right) the mirrored
///   canonical view misses the true 180° render by 37.1 dB PSNR on average
///   over 20 cars (min 34.6 dB); under the mirrored pair it is exact
///   (`docs/results/mirror-lights-20261214.json`), so the symmetry
///   assumption supervises the 180° view with its truth. Both rigs are ours.
/// * Samples: the 256 → 196 → 32 area resize already averages ~37 rays per
///   final pixel, and measured against 4×4 supersampling the 1×1 image
///   differs by 0.39/255 on average where 2×2 costs 3.6× the time for
///   0.14/255 (README, "What each effect costs").
pub fn dataset_scene() -> SceneConfig {
    SceneConfig { supersample: 1, ..SceneConfig::mirror_symmetric() }
}

/// The dataset scene before the mirror-symmetric default: Fig. 3's pair of
/// lights, 1×1 samples (`svrf dataset --lights fig3`).
pub fn fig3_dataset_scene() -> SceneConfig {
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
            rig: Rig::default(),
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
    /// The rig every view was rendered with: trainers and evaluators read it here.
    #[serde(rename = "pipeline")]
    pub rig: Rig,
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
pub fn generate(
    out: &Path,
    cfg: &DatasetConfig,
    mut progress: impl FnMut(usize, usize),
) -> Result<Summary, DatasetError> {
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
        rig: cfg.rig.clone(),
    };
    for (k, mesh) in meshes.into_iter().enumerate() {
        let name = mesh.name.clone();
        let dir = out.join(&name);
        let scene = PreparedMesh::new(mesh)?;
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed.wrapping_add(1 + k as u64));
        let mut views = Vec::with_capacity(cfg.views);
        for v in 0..cfg.views {
            let theta = rng.gen_range(0.0f32..360.0);
            let (view, s) = render_view(&cfg.rig, &scene, theta, &cfg.scene, format!("r_{v}"));
            summary.stats = summary.stats + s;
            views.push(view);
        }
        nerf_synthetic::write(&dir, &views)?;
        let (canon, s) = render_view(&cfg.rig, &scene, 0.0, &cfg.scene, "canonical".into());
        summary.stats = summary.stats + s;
        nerf_synthetic::write(&dir.join("canonical"), &[canon])?;
        summary.images += cfg.views + 1;
        if k >= total - held {
            let mut eval = Vec::new();
            for a in EVAL_ANGLES {
                let (view, s) = render_view(&cfg.rig, &scene, a, &cfg.scene, format!("deg_{a:03.0}"));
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

/// The first image of the NeRF-synthetic folder `dir`, or an error naming it.
fn first_image(dir: &Path) -> Result<crate::image::Image, DatasetError> {
    nerf_synthetic::read(dir, true)?
        .into_iter()
        .next()
        .and_then(|v| v.image)
        .ok_or_else(|| DatasetError::Format { path: dir.join("transforms.json"), msg: "no view in this folder".into() })
}

/// A car's canonical view, `DIR/<car>/canonical`.
pub fn canonical_view(dir: &Path, car: &str) -> Result<crate::image::Image, DatasetError> {
    first_image(&dir.join(car).join("canonical"))
}

/// A held-out car's ground truth, `DIR/<car>/eval`, as (camera, image) pairs.
pub fn eval_views(dir: &Path, car: &str) -> Result<Vec<(crate::camera::Camera, crate::image::Image)>, DatasetError> {
    let folder = dir.join(car).join("eval");
    nerf_synthetic::read(&folder, true)?
        .into_iter()
        .map(|v| {
            let cam = v.camera();
            v.image
                .map(|i| (cam, i))
                .ok_or_else(|| DatasetError::Format { path: folder.clone(), msg: "a view has no image".into() })
        })
        .collect()
}

#[cfg(test)]
mod symmetry_tests {
    use super::*;
    use crate::metrics::psnr;

    /// The symmetry assumption in colour, not only in silhouette: under the
    /// dataset's lights the mirrored canonical view *is* the 180° render;
    /// under Fig. 3's lights it is not (so this test can fail).
    #[test]
    fn mirrored_canonical_is_the_180_degree_view_under_the_dataset_lights() {
        let rig = Rig::default();
        for i in [0, 3, 5] {
            let s = PreparedMesh::new(procedural::car(7, i).1).unwrap();
            let gap = |scene: &SceneConfig| {
                let view = |a: f32| render_view(&rig, &s, a, scene, String::new()).0.image.unwrap();
                psnr(&view(0.0).mirrored(), &view(180.0))
            };
            let (mirror, fig3) = (gap(&dataset_scene()), gap(&fig3_dataset_scene()));
            assert!(
                mirror >= 60.0,
                "car {i}: mirrored canonical vs 180° render {mirror:.1} dB under the mirrored lights"
            );
            assert!(fig3 < 45.0, "car {i}: Fig. 3's lights should break the mirror: {fig3:.1} dB");
        }
    }
}

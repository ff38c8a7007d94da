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
//! DIR/<car>/width/transforms.json    held-out cars: the framing views the width ratio is measured on
//! ```

use super::{nerf_synthetic, resume, DatasetError, View};
use crate::config::SceneConfig;
use crate::import::{load_mesh, Front};
use crate::procedural::{self, CarKind};
use crate::render::{render, render_region, PixelRect, PreparedMesh, RenderStats};
use crate::sketch::SketchStyle;
use crate::Mesh;
use geometry::error::FileError;
use geometry::rig::{framing_camera, Rig, EVAL_ANGLES, WIDTH_ANGLES, WIDTH_SIZE};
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
    render_view_at(rig, scene, theta_deg, 0.0, cfg, name)
}

/// [`render_view`] from a camera raised `elevation_deg` above the ring
/// (same radius, still looking at the origin).
pub fn render_view_at(
    rig: &Rig,
    scene: &PreparedMesh,
    theta_deg: f32,
    elevation_deg: f32,
    cfg: &SceneConfig,
    name: String,
) -> (View, RenderStats) {
    let camera = rig.render_camera_at(theta_deg, elevation_deg);
    let r = render_region(scene, &camera, cfg, PixelRect::cropped(&camera, rig.crop));
    let img = r.image.resize_area(rig.out_size, rig.out_size);
    let c = rig.camera_at(theta_deg, elevation_deg);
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
    /// The random views' elevation range in degrees, drawn uniformly per
    /// view (ours); `None` keeps them on the paper's ring (0°). The
    /// canonical and evaluation views stay on the ring either way.
    #[serde(default)]
    pub elevation_deg: Option<[f32; 2]>,
    /// Hold out a whole kind: the held-out cars are the fleet's last
    /// `held_out` cars of this kind, and no other car of it is rendered, so
    /// the train cars are the other six kinds.
    #[serde(default)]
    pub hold_out_kind: Option<CarKind>,
    /// Render only the first N train cars (default: all).
    #[serde(default)]
    pub train_cars: Option<usize>,
    /// Extra input views of the held-out cars, at these ring angles
    /// (`<car>/inputs/`), for fits from an input other than the canonical
    /// view (the paper's future work 2).
    #[serde(default)]
    pub input_poses: Vec<f32>,
    /// Also draw each car's canonical view as a sketch (`<car>/canonical-sketch/`,
    /// `scene::sketch`), its stroke width and waver in final pixels; the other
    /// views stay renders (what a sketch prior learns to produce).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sketch: Option<crate::sketch::SketchStyle>,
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
///   0.14/255 (docs/guide/datasets.md, "What each effect costs").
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
            elevation_deg: None,
            hold_out_kind: None,
            train_cars: None,
            input_poses: Vec::new(),
            sketch: None,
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
    /// The kind no train car has, when the split holds one out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_out_kind: Option<CarKind>,
    /// The random views' elevation range, when not on the ring.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elevation_deg: Option<[f32; 2]>,
    /// The ring angles of the held-out cars' extra input views (`<car>/inputs/`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub input_poses: Vec<f32>,
}

impl Split {
    /// Reads `DIR/split.json`.
    pub fn load(dir: &Path) -> Result<Split, DatasetError> {
        let p = dir.join("split.json");
        let split: Split = serde_json::from_str(&super::read_text(&p)?)
            .map_err(|e| DatasetError::from(FileError::format(&p, format!("malformed split file: {e}"))))?;
        // A car is a folder beside split.json: one plain name.
        if let Some(car) =
            split.train.iter().chain(&split.held_out).find(|c| !super::stays_inside(c) || c.contains(['/', '\\']))
        {
            return Err(DatasetError::from(FileError::format(
                p,
                format!("car {car:?} is not a folder beside this file"),
            )));
        }
        Ok(split)
    }
}

/// What generating cost.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    pub images: usize,
    /// Cars kept as an earlier run into the same folder left them
    /// ([`super::resume`]): not rendered again.
    pub kept: usize,
    pub stats: RenderStats,
    pub warnings: Vec<String>,
    pub split: Option<Split>,
}

/// What a car of the fleet is rendered for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Train,
    HeldOut,
}

/// The fleet's cars (procedural indices `0..cars`, then the meshes) that are
/// rendered, in fleet order, each with its role: the last `held_out` of the
/// fleet are held out (at least one car is left to train on, unless the
/// fleet is meshes only: an evaluation set), or with
/// `hold_out_kind` the last `held_out` of that kind, no other car of it
/// being used; `train_cars` keeps only the first N of the rest. A car's
/// views depend only on (seed, fleet index), so the same car renders the
/// same in every dataset of a seed.
pub fn plan(cfg: &DatasetConfig) -> Vec<(usize, Role)> {
    let total = cfg.cars + cfg.meshes.len();
    let of_held_kind = |k: usize| k < cfg.cars && Some(procedural::kind_of(k)) == cfg.hold_out_kind;
    let held: Vec<usize> = match cfg.hold_out_kind {
        Some(_) => (0..total).rev().filter(|&k| of_held_kind(k)).take(cfg.held_out).collect(),
        None => {
            let keep = usize::from(cfg.cars > 0);
            (0..total).rev().take(cfg.held_out.min(total.saturating_sub(keep))).collect()
        }
    };
    let train = (0..total).filter(|&k| !of_held_kind(k) && !held.contains(&k));
    let mut out: Vec<(usize, Role)> = train
        .take(cfg.train_cars.unwrap_or(usize::MAX))
        .map(|k| (k, Role::Train))
        .chain(held.iter().map(|&k| (k, Role::HeldOut)))
        .collect();
    out.sort_by_key(|&(k, _)| k);
    out
}

/// Checks what `plan` cannot: an elevation range that is finite, ordered
/// and short of the poles, and a held-out kind that the fleet has.
fn validate(out: &Path, cfg: &DatasetConfig) -> Result<(), DatasetError> {
    let bad = |msg: String| Err(DatasetError::from(FileError::format(out, msg)));
    if let Some([lo, hi]) = cfg.elevation_deg {
        if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo > -89.0 && hi < 89.0) {
            return bad(format!("elevation range {lo}:{hi} must be ordered and inside (-89°, 89°)"));
        }
    }
    if cfg.cars + cfg.meshes.len() == 0 {
        return bad("no cars to render (--cars 0 and no --mesh)".into());
    }
    if let Some(a) = cfg.input_poses.iter().find(|a| !a.is_finite()) {
        return bad(format!("input pose {a} is not a finite angle"));
    }
    if let Some(kind) = cfg.hold_out_kind {
        if !(0..cfg.cars).any(|k| procedural::kind_of(k) == kind) {
            return bad(format!("no {} among the first {} cars to hold out", kind.name(), cfg.cars));
        }
    }
    Ok(())
}

/// Renders one car's random views, its canonical view and, when held out,
/// its ground truth at the evaluation angles, into `dir`.
fn render_car(
    dir: &Path,
    cfg: &DatasetConfig,
    fleet_index: usize,
    scene: &PreparedMesh,
    role: Role,
    summary: &mut Summary,
) -> Result<(), DatasetError> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed.wrapping_add(1 + fleet_index as u64));
    // Azimuths first, elevations after, so a raised dataset keeps the ring dataset's azimuths.
    let thetas: Vec<f32> = (0..cfg.views).map(|_| rng.gen_range(0.0f32..360.0)).collect();
    let mut views = Vec::with_capacity(cfg.views);
    for (v, &theta) in thetas.iter().enumerate() {
        let elevation = cfg.elevation_deg.map_or(0.0, |[lo, hi]| rng.gen_range(lo..=hi));
        let (view, s) = render_view_at(&cfg.rig, scene, theta, elevation, &cfg.scene, format!("r_{v}"));
        summary.stats = summary.stats + s;
        views.push(view);
    }
    nerf_synthetic::write(dir, &views)?;
    let (canon, s) = render_view(&cfg.rig, scene, 0.0, &cfg.scene, "canonical".into());
    summary.stats = summary.stats + s;
    nerf_synthetic::write(&dir.join("canonical"), &[canon])?;
    summary.images += cfg.views + 1;
    if let Some(style) = &cfg.sketch {
        let (sketch, s) = draw_canonical_sketch(&cfg.rig, scene, style, &cfg.scene);
        summary.stats = summary.stats + s;
        nerf_synthetic::write(&dir.join("canonical-sketch"), &[sketch])?;
        summary.images += 1;
    }
    if role == Role::HeldOut {
        let mut eval = Vec::new();
        for a in EVAL_ANGLES {
            let (view, s) = render_view(&cfg.rig, scene, a, &cfg.scene, format!("deg_{a:03.0}"));
            summary.stats = summary.stats + s;
            eval.push(view);
        }
        nerf_synthetic::write(&dir.join("eval"), &eval)?;
        summary.images += EVAL_ANGLES.len();
        let (width, s) = render_width_views(scene, &cfg.scene);
        summary.stats = summary.stats + s;
        summary.images += width.len();
        nerf_synthetic::write(&dir.join("width"), &width)?;
        if !cfg.input_poses.is_empty() {
            let mut inputs = Vec::new();
            for &a in &cfg.input_poses {
                let (view, s) = render_view(&cfg.rig, scene, a, &cfg.scene, format!("deg_{a:03.0}"));
                summary.stats = summary.stats + s;
                inputs.push(view);
            }
            nerf_synthetic::write(&dir.join("inputs"), &inputs)?;
            summary.images += inputs.len();
        }
    }
    Ok(())
}

/// The views of `scene` the width ratio is measured on
/// (`geometry::metrics::width_ratio`): every `WIDTH_ANGLES` angle through
/// `framing_camera` at `WIDTH_SIZE` pixels, rendered directly (no crop).
pub fn render_width_views(scene: &PreparedMesh, look: &SceneConfig) -> (Vec<View>, RenderStats) {
    let mut stats = RenderStats::default();
    let views = WIDTH_ANGLES
        .iter()
        .map(|&a| {
            let c = framing_camera(a, WIDTH_SIZE);
            let r = render(scene, &c, look);
            stats = stats + r.stats;
            let name = format!("deg_{a:03.0}");
            View { name, c2w: c.c2w, fov_x: c.fov_x, width: c.width, height: c.height, image: Some(r.image) }
        })
        .collect();
    (views, stats)
}

/// Generates the dataset into `out`; `progress(done, total)` is called after
/// every car.
pub fn generate(
    out: &Path,
    cfg: &DatasetConfig,
    mut progress: impl FnMut(usize, usize),
) -> Result<Summary, DatasetError> {
    validate(out, cfg)?;
    let mut summary = Summary::default();
    let mut imported = Vec::with_capacity(cfg.meshes.len());
    for p in &cfg.meshes {
        let m = load_mesh(p, cfg.front)?;
        summary.warnings.extend(m.warnings);
        imported.push(Some(m.mesh));
    }
    let plan = plan(cfg);
    let mut split = Split {
        train: Vec::new(),
        held_out: Vec::new(),
        views_per_car: cfg.views,
        seed: cfg.seed,
        rig: cfg.rig.clone(),
        held_out_kind: cfg.hold_out_kind,
        elevation_deg: cfg.elevation_deg,
        input_poses: cfg.input_poses.clone(),
    };
    for (done, &(k, role)) in plan.iter().enumerate() {
        let mesh: Mesh = match k.checked_sub(cfg.cars) {
            None => procedural::car(cfg.seed, k).1,
            Some(m) => imported[m].take().expect("each mesh is planned once"),
        };
        let name = mesh.name.clone();
        let fingerprint = resume::fingerprint(cfg, k, role, &mesh);
        let dir = out.join(&name);
        if resume::is_done(&dir, &fingerprint) {
            summary.kept += 1;
        } else {
            let scene = PreparedMesh::new(mesh)?;
            render_car(&dir, cfg, k, &scene, role, &mut summary)?;
            resume::mark_done(&dir, &fingerprint)?;
        }
        match role {
            Role::Train => split.train.push(name),
            Role::HeldOut => split.held_out.push(name),
        }
        progress(done + 1, plan.len());
    }
    let json = serde_json::to_string_pretty(&split).expect("serialisable");
    let path = out.join("split.json");
    autodiff::io::atomic_write(&path, json.as_bytes())
        .map_err(|e| DatasetError::from(FileError::format(path, e.to_string())))?;
    summary.split = Some(split);
    Ok(summary)
}

/// The first image of the NeRF-synthetic folder `dir`, or an error naming it.
fn first_image(dir: &Path) -> Result<geometry::image::Image, DatasetError> {
    nerf_synthetic::read(dir, true)?
        .into_iter()
        .next()
        .and_then(|v| v.image)
        .ok_or_else(|| DatasetError::from(FileError::format(dir.join("transforms.json"), "no view in this folder")))
}

/// A car's canonical view, `DIR/<car>/canonical`.
pub fn canonical_view(dir: &Path, car: &str) -> Result<geometry::image::Image, DatasetError> {
    first_image(&dir.join(car).join("canonical"))
}

/// The sketch style of the shipped sketch prior's dataset (`svrf dataset
/// --sketch --sketch-fills`: 1-px lines with a 0.3-px waver, flat fills).
pub fn dataset_sketch(seed: u64) -> SketchStyle {
    SketchStyle { stroke_px: 1.0, wobble_px: 0.3, fills: true, seed, ..SketchStyle::default() }
}

/// Sketches are written at this many times the dataset's size (ours): a
/// line drawing at 32 px is mostly anti-aliasing, and `drawing` reads any
/// size down to the prior's.
pub const SKETCH_SCALE: u32 = 4;

/// The rig of the canonical sketch: the dataset's camera at
/// [`SKETCH_SCALE`] times its size (at most the cropped render's).
pub fn sketch_rig(rig: &Rig) -> Rig {
    Rig { out_size: (rig.out_size * SKETCH_SCALE).min(rig.render_size - 2 * rig.crop), ..rig.clone() }
}

/// The canonical view of `scene` drawn as a sketch in `style` (stroke and
/// waver in the dataset's pixels), at [`sketch_rig`]'s size: what `svrf
/// dataset --sketch` writes.
pub fn draw_canonical_sketch(
    rig: &Rig,
    scene: &PreparedMesh,
    style: &SketchStyle,
    look: &SceneConfig,
) -> (View, RenderStats) {
    // The rig renders at 256 px and shrinks to the final size: strokes are
    // drawn at the render's scale, their width given in the dataset's pixels.
    let k = (rig.render_size - 2 * rig.crop) as f32 / rig.out_size as f32;
    let style = SketchStyle { stroke_px: style.stroke_px * k, wobble_px: style.wobble_px * k, ..style.clone() };
    let look = SceneConfig { supersample: 2, sketch: Some(style), ..look.clone() };
    render_view(&sketch_rig(rig), scene, 0.0, &look, "canonical".into())
}

/// A car's canonical view drawn as a sketch, `DIR/<car>/canonical-sketch`
/// (`svrf dataset --sketch`).
pub fn canonical_sketch(dir: &Path, car: &str) -> Result<geometry::image::Image, DatasetError> {
    first_image(&dir.join(car).join("canonical-sketch"))
}

/// A held-out car's input view at ring angle `pose_deg`: the canonical view
/// at 0°, else the view at that angle in `DIR/<car>/inputs` (written by
/// `svrf dataset --input-poses`), or an error that says how to make it.
pub fn input_view(dir: &Path, car: &str, pose_deg: f32) -> Result<geometry::image::Image, DatasetError> {
    if pose_deg.rem_euclid(360.0).abs() < 1e-3 {
        return canonical_view(dir, car);
    }
    let folder = dir.join(car).join("inputs");
    let missing = || {
        DatasetError::from(FileError::format(
            folder.join("transforms.json"),
            format!("no input view at {pose_deg}°; make the dataset with `svrf dataset --input-poses {pose_deg}`"),
        ))
    };
    if !folder.join("transforms.json").is_file() {
        return Err(missing());
    }
    nerf_synthetic::read(&folder, true)?
        .into_iter()
        .find(|v| {
            let d = (geometry::rig::ring_angle(&v.camera()) - pose_deg).rem_euclid(360.0);
            d.min(360.0 - d) < 0.5
        })
        .and_then(|v| v.image)
        .ok_or_else(missing)
}

/// A held-out car's width views, `DIR/<car>/width` ([`render_width_views`]),
/// or None for a dataset made before they were written.
pub fn width_views(dir: &Path, car: &str) -> Result<Option<Vec<geometry::image::Image>>, DatasetError> {
    let folder = dir.join(car).join("width");
    if !folder.join("transforms.json").is_file() {
        return Ok(None);
    }
    let views = nerf_synthetic::read(&folder, true)?;
    views
        .into_iter()
        .map(|v| v.image.ok_or_else(|| DatasetError::from(FileError::format(&folder, "a view has no image"))))
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// A held-out car's ground truth, `DIR/<car>/eval`, as (camera, image) pairs.
pub fn eval_views(
    dir: &Path,
    car: &str,
) -> Result<Vec<(geometry::camera::Camera, geometry::image::Image)>, DatasetError> {
    let folder = dir.join(car).join("eval");
    nerf_synthetic::read(&folder, true)?
        .into_iter()
        .map(|v| {
            let cam = v.camera();
            v.image
                .map(|i| (cam, i))
                .ok_or_else(|| DatasetError::from(FileError::format(&folder, "a view has no image")))
        })
        .collect()
}

#[cfg(test)]
mod symmetry_tests {
    use super::*;
    use geometry::metrics::psnr;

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

    /// Away from 0° the mirror image is the view at 180° − θ, not θ + 180°
    /// (`rig::mirror_pose`): checked on renders at 30° and 45°.
    #[test]
    fn the_mirror_of_a_view_at_theta_is_the_view_at_180_minus_theta() {
        let rig = Rig::default();
        let s = PreparedMesh::new(procedural::car(7, 2).1).unwrap();
        let view = |a: f32| render_view(&rig, &s, a, &dataset_scene(), String::new()).0.image.unwrap();
        for theta in [30.0, 45.0] {
            let mirrored = view(theta).mirrored();
            let right = psnr(&mirrored, &view(geometry::rig::mirror_pose(theta)));
            let wrong = psnr(&mirrored, &view(theta + 180.0));
            assert!(right >= 60.0 && wrong < 30.0, "{theta}°: 180°−θ {right:.1} dB, θ+180° {wrong:.1} dB");
        }
    }
}

#[cfg(test)]
mod plan_tests {
    use super::*;

    fn cfg(cars: usize, held_out: usize) -> DatasetConfig {
        DatasetConfig { cars, held_out, ..DatasetConfig::default() }
    }

    fn of(plan: &[(usize, Role)], role: Role) -> Vec<usize> {
        plan.iter().filter(|p| p.1 == role).map(|p| p.0).collect()
    }

    #[test]
    fn the_default_split_holds_out_the_last_cars_and_keeps_one_to_train() {
        let p = plan(&cfg(10, 3));
        assert_eq!((of(&p, Role::Train), of(&p, Role::HeldOut)), ((0..7).collect(), vec![7, 8, 9]));
        assert_eq!(of(&plan(&cfg(2, 5)), Role::Train), vec![0]);
    }

    #[test]
    fn a_held_out_kind_trains_on_the_other_six_and_tests_on_its_last_cars() {
        let c = DatasetConfig { hold_out_kind: Some(CarKind::Van), ..cfg(40, 3) };
        let p = plan(&c);
        let (train, held) = (of(&p, Role::Train), of(&p, Role::HeldOut));
        assert_eq!(held, vec![19, 26, 33], "the last three vans of 40 cars");
        assert!(held.iter().all(|&k| procedural::kind_of(k) == CarKind::Van));
        assert!(train.iter().all(|&k| procedural::kind_of(k) != CarKind::Van));
        assert_eq!(train.len(), 40 - 5, "every non-van trains; no other van (5, 12) is rendered");
    }

    #[test]
    fn train_cars_keeps_the_first_ones_and_the_same_held_out_cars() {
        let c = DatasetConfig { train_cars: Some(4), ..cfg(20, 2) };
        let p = plan(&c);
        assert_eq!((of(&p, Role::Train), of(&p, Role::HeldOut)), (vec![0, 1, 2, 3], vec![18, 19]));
    }

    #[test]
    fn bad_elevations_and_a_missing_kind_are_errors_naming_the_folder() {
        let out = Path::new("/tmp/nowhere");
        for e in [[30.0, 10.0], [0.0, 90.0], [f32::NAN, 1.0]] {
            let err = validate(out, &DatasetConfig { elevation_deg: Some(e), ..cfg(3, 1) }).unwrap_err();
            assert!(err.to_string().contains("/tmp/nowhere") && err.to_string().contains("elevation"), "{err}");
        }
        let err = validate(out, &DatasetConfig { hold_out_kind: Some(CarKind::Wagon), ..cfg(6, 1) }).unwrap_err();
        assert!(err.to_string().contains("no wagon among the first 6 cars"), "{err}");
    }

    /// Random elevations stay in range, the canonical view stays on the
    /// ring, and the azimuths are those of the ring-only dataset (the same
    /// seed gives the same cars and angles).
    #[test]
    fn random_elevations_lie_in_range_and_keep_the_azimuths() {
        let dir = std::env::temp_dir().join(format!("svrf-elev-{}", std::process::id()));
        let small = Rig { render_size: 64, crop: 8, out_size: 8 };
        let base = DatasetConfig { cars: 2, views: 4, held_out: 1, rig: small, ..DatasetConfig::default() };
        let raised = DatasetConfig { elevation_deg: Some([10.0, 40.0]), ..base.clone() };
        generate(&dir.join("ring"), &base, |_, _| {}).unwrap();
        generate(&dir.join("raised"), &raised, |_, _| {}).unwrap();
        let car = procedural::car(0, 0).1.name;
        let read = |d: &str, sub: &str| nerf_synthetic::read(&dir.join(d).join(&car).join(sub), false).unwrap();
        for (ring, up) in read("ring", "").iter().zip(read("raised", "")) {
            let (p, q) = (ring.camera().position(), up.camera().position());
            let elevation = (q.y / q.length()).asin().to_degrees();
            assert!((10.0 - 1e-3..=40.0 + 1e-3).contains(&elevation), "elevation {elevation}");
            assert!((p.x.atan2(p.z) - q.x.atan2(q.z)).abs() < 1e-4, "azimuth changed");
        }
        assert!(read("raised", "canonical")[0].camera().position().y.abs() < 1e-4);
        assert_eq!(Split::load(&dir.join("raised")).unwrap().elevation_deg, Some([10.0, 40.0]));
        std::fs::remove_dir_all(&dir).ok();
    }

    /// `--sketch` adds an opaque line drawing of the canonical view beside
    /// the render: the same pose, ink where the render's silhouette edge is,
    /// paper where the render is empty.
    #[test]
    fn a_sketch_dataset_draws_the_canonical_view_beside_its_render() {
        let dir = std::env::temp_dir().join(format!("svrf-sketchset-{}", std::process::id()));
        let cfg = DatasetConfig {
            cars: 1,
            views: 1,
            held_out: 0,
            rig: Rig { render_size: 160, crop: 10, out_size: 32 },
            sketch: Some(SketchStyle::default()),
            ..DatasetConfig::default()
        };
        let s = generate(&dir, &cfg, |_, _| {}).unwrap();
        assert_eq!(s.images, 3, "one view, the canonical render and its sketch");
        let car = procedural::car(0, 0).1.name;
        let (render, sketch) = (canonical_view(&dir, &car).unwrap(), canonical_sketch(&dir, &car).unwrap());
        assert_eq!((sketch.width, sketch.height), (128, 128), "drawn at SKETCH_SCALE × 32 px");
        assert!(sketch.data.iter().all(|p| p[3] == 1.0), "a drawing is an opaque page");
        let sketch = sketch.resize_area(32, 32);
        let ink = |p: &[f32; 4]| p[0] < 0.6;
        let empty: Vec<usize> = (0..render.data.len()).filter(|&k| render.data[k][3] == 0.0).collect();
        let on_paper = empty.iter().filter(|&&k| !ink(&sketch.data[k])).count() as f64 / empty.len() as f64;
        assert!(on_paper > 0.9, "{on_paper:.2} of the empty render is bare paper");
        assert!(sketch.data.iter().filter(|p| ink(p)).count() > 20, "the car is drawn");
        std::fs::remove_dir_all(&dir).ok();
    }
}

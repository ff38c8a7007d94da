//! Stand-ins for pixelNeRF's real-car demo: we have no
//! car photos offline, so each real third-party GLB car is rendered by our
//! renderer at seeded random ring angles on a **white** background, saved as
//! a plain RGB PNG (no alpha: a "photo"), and given to the prior exactly as
//! `svrf fit --prior PRIOR --image photo.png --pose P [--fine-tune]` takes
//! it (`input::prepare_image` with the prior's kept framing, then
//! `fit_with_prior`). Each fit is scored against the car's true renders at
//! the evaluation angles, leaving out any within 20° of the input or its
//! mirror.
//!
//! ```text
//! cargo run --release -p svrf --features examples --example photo_standins -- \
//!     ../shared/data/real/kenney_racing_vehicles models/prior.safetensors out/photo-standins
//! ```
//! Writes `OUT/summary.json`, `OUT/grid.png` (per photo: the photo, then
//! truth, feed-forward and fine-tuned rows) and the photos.

use geometry::image::Image;
use geometry::rig::{mirror_pose, Rig, EVAL_ANGLES};
use nerf::eval::evaluate_with;
use nerf::prior::finetune::FineTuneConfig;
use nerf::prior::fitted::PriorFit;
use nerf::render::Render;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::import::{load_mesh, Front};
use scene::render::PreparedMesh;
use serde_json::json;
use std::path::{Path, PathBuf};
use svrf::fit::prior::fit_with_prior;
use svrf::input::photo::{prepare_image, Framing};
use svrf::output::upscale;

/// Photos per car.
const POSES_PER_CAR: usize = 2;
/// The photos' size (the prior sees them area-resized to its 32×32).
const PHOTO_SIZE: u32 = 128;

type Error = Box<dyn std::error::Error>;

fn gap(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// A white-background RGB render of `scene` at `pose`, saved to `path`.
fn photo(scene: &PreparedMesh, pose: f32, path: &Path) -> Result<Image, Error> {
    let rig = Rig::with_out_size(PHOTO_SIZE);
    let img = render_view(&rig, scene, pose, &dataset_scene(), String::new()).0.image.expect("rendered");
    let mut white = img.over([1.0; 3]);
    white.data.iter_mut().for_each(|p| p[3] = 1.0);
    white.save_png(path)?;
    Ok(white)
}

/// Fits one photo (feed-forward, or fine-tuned) and scores it.
fn fit_and_score(
    prior: &Path,
    photo: &Path,
    pose: f32,
    fine: Option<&FineTuneConfig>,
    truth: &[(geometry::camera::Camera, Image)],
    out: &Path,
) -> Result<(serde_json::Value, Vec<Image>), Error> {
    let (input, _) = prepare_image(photo, 32, Framing::Keep)?;
    let report = fit_with_prior(prior, input, pose, fine, None, out)?;
    let fit = PriorFit::load(out)?;
    let near: Vec<f32> =
        EVAL_ANGLES.iter().copied().filter(|&a| gap(a, pose) < 20.0 || gap(a, mirror_pose(pose)) < 20.0).collect();
    let e = evaluate_with(&|cam| fit.render(cam).image, truth, None, &near);
    let row = truth.iter().map(|(cam, _)| upscale(&fit.render(cam).image, 4)).collect();
    let json = json!({"novel_psnr": e.novel_psnr, "novel_ssim": e.novel_ssim, "novel_iou": e.novel_iou,
        "width_ratio": e.width_ratio, "truth_width_ratio": e.true_width_ratio, "seconds": report.seconds,
        "left_out_deg": near});
    Ok((json, row))
}

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [cars, prior, out] = args.as_slice() else {
        return Err("usage: photo_standins GLB_FOLDER PRIOR OUT".into());
    };
    let (prior, out) = (PathBuf::from(prior), PathBuf::from(out));
    std::fs::create_dir_all(&out)?;
    let mut glbs: Vec<PathBuf> = std::fs::read_dir(cars)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "glb"))
        .collect();
    glbs.sort();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (mut rows, mut tiles) = (Vec::new(), Vec::new());
    let blank = Image::new(128, 128);
    for glb in &glbs {
        let mesh = load_mesh(glb, Front::PlusZ)?.mesh;
        let name = mesh.name.clone();
        let scene = PreparedMesh::new(mesh)?;
        let truth: Vec<_> = EVAL_ANGLES
            .iter()
            .map(|&a| {
                let v = render_view(&Rig::default(), &scene, a, &dataset_scene(), String::new()).0;
                (v.camera(), v.image.expect("rendered"))
            })
            .collect();
        for _ in 0..POSES_PER_CAR {
            let pose = rng.gen_range(0.0f32..360.0).round();
            let path = out.join(format!("{name}-{pose:03.0}.png"));
            let shot = photo(&scene, pose, &path)?;
            let fine = FineTuneConfig::default();
            let (ff, ff_row) =
                fit_and_score(&prior, &path, pose, None, &truth, &out.join(format!("{name}-{pose:03.0}-ff")))?;
            let (ft, ft_row) =
                fit_and_score(&prior, &path, pose, Some(&fine), &truth, &out.join(format!("{name}-{pose:03.0}-ft")))?;
            println!("{name} at {pose}°: IoU feed-forward {:.3}, fine-tuned {:.3}", ff["novel_iou"], ft["novel_iou"]);
            rows.push(json!({"car": name, "pose_deg": pose, "feedforward": ff, "finetune": ft}));
            tiles.push(shot.resize_area(128, 128));
            tiles.extend(truth.iter().map(|(_, i)| upscale(&i.over([0.0; 3]), 4)));
            for row in [ff_row, ft_row] {
                tiles.push(blank.clone());
                tiles.extend(row);
            }
        }
    }
    let mean = |mode: &str, key: &str| {
        let v: Vec<f64> = rows.iter().filter_map(|r| r[mode][key].as_f64()).filter(|x| x.is_finite()).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let means = json!({
        "feedforward": {"novel_psnr": mean("feedforward", "novel_psnr"), "novel_iou": mean("feedforward", "novel_iou")},
        "finetune": {"novel_psnr": mean("finetune", "novel_psnr"), "novel_iou": mean("finetune", "novel_iou"),
                     "seconds": mean("finetune", "seconds")},
    });
    let summary = json!({"prior": prior, "photos": rows.len(), "photo_size": PHOTO_SIZE, "background": "white",
        "framing": "keep", "seed": 0, "mean": means, "photos_detail": rows});
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&summary)?)?;
    Image::grid(&tiles, 1 + EVAL_ANGLES.len()).save_png(&out.join("grid.png"))?;
    println!("{}", serde_json::to_string_pretty(&summary["mean"])?);
    Ok(())
}

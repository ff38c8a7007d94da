//! `svrf dataset`: renders the car dataset (procedural cars plus any
//! meshes given) in the NeRF-synthetic layout, with a progress bar.

use anyhow::{Context, Result};
use scene::config::SceneConfig;
use scene::dataset::cars::{dataset_scene, generate, DatasetConfig};
use scene::import::Front;
use scene::procedural::CarKind;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Number of procedural cars.
    #[arg(long, default_value_t = 317)]
    cars: usize,
    /// Random views per car (the canonical view comes on top).
    #[arg(long, default_value_t = 6)]
    views: usize,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Scene file (TOML or JSON) declaring lights and effects; default: the paper's effects, the --lights pair of spotlights, 1×1 samples.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Extra meshes (OBJ, glTF, GLB) to add after the procedural cars.
    #[arg(long = "mesh")]
    meshes: Vec<PathBuf>,
    /// Where the extra meshes' front points: +z, -z, +x or -x.
    #[arg(long, default_value = "+z")]
    front: Front,
    /// Cars held out of the training split (the last ones).
    #[arg(long, default_value_t = 1)]
    held_out: usize,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Render size before the crop.
    #[arg(long, default_value_t = 256)]
    render_size: u32,
    /// Pixels cropped from each side.
    #[arg(long, default_value_t = 30)]
    crop: u32,
    /// Final image size.
    #[arg(long, default_value_t = 32)]
    size: u32,
    /// The two spotlights when no --scene is given: `mirror` (default; the
    /// mirrored canonical view is then exactly the 180° view) or `fig3`
    /// (front-left and rear-right, symmetric only under a 180° turn). Both ours.
    #[arg(long, value_enum, default_value_t = Lights::Mirror)]
    lights: Lights,
    /// Random views' elevation range in degrees, MIN:MAX (e.g. 0:30), drawn
    /// per view; the canonical and evaluation views stay on the ring (ours).
    #[arg(long, value_parser = parse_range)]
    elevation: Option<[f32; 2]>,
    /// Hold out a whole kind: train on the other six, and hold out the last
    /// --held-out cars of this kind.
    #[arg(long, value_enum)]
    hold_out_kind: Option<CarKind>,
    /// Render only the first N train cars (the held-out cars stay the same).
    #[arg(long)]
    train_cars: Option<usize>,
    /// Extra input views of the held-out cars at these ring angles (e.g. 30,45),
    /// for `svrf experiment compare --input-pose`.
    #[arg(long, value_delimiter = ',')]
    input_poses: Vec<f32>,
    /// Also draw each car's canonical view as a sketch (`<car>/canonical-sketch/`):
    /// outline, creases and part edges on white.
    #[arg(long)]
    sketch: bool,
    /// With --sketch: line width in final pixels.
    #[arg(long, default_value_t = 1.0)]
    sketch_stroke: f32,
    /// With --sketch: the lines' hand-drawn waver in final pixels (0: straight).
    #[arg(long, default_value_t = 0.3)]
    sketch_wobble: f32,
    /// With --sketch: fill each part with its flat colour (a coloured drawing).
    #[arg(long)]
    sketch_fills: bool,
}

/// `MIN:MAX` as two numbers.
fn parse_range(s: &str) -> Result<[f32; 2], String> {
    let (lo, hi) = s.split_once(':').ok_or_else(|| format!("expected MIN:MAX, got {s:?}"))?;
    let num = |t: &str| t.trim().parse::<f32>().map_err(|e| format!("{t:?}: {e}"));
    Ok([num(lo)?, num(hi)?])
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Lights {
    Mirror,
    Fig3,
}

pub fn run(a: &Args) -> Result<()> {
    anyhow::ensure!(a.render_size > 2 * a.crop, "--crop {} leaves nothing of a {}-pixel render", a.crop, a.render_size);
    anyhow::ensure!(a.size >= 1 && a.views >= 1, "--size and --views must be at least 1");
    let scene = match &a.scene {
        Some(p) => SceneConfig::load(p)?,
        None if a.lights == Lights::Fig3 => scene::dataset::cars::fig3_dataset_scene(),
        None => dataset_scene(),
    };
    let cfg = DatasetConfig {
        cars: a.cars,
        views: a.views,
        seed: a.seed,
        held_out: a.held_out,
        rig: geometry::rig::Rig { render_size: a.render_size, crop: a.crop, out_size: a.size },
        scene,
        meshes: a.meshes.clone(),
        front: a.front,
        elevation_deg: a.elevation,
        hold_out_kind: a.hold_out_kind,
        train_cars: a.train_cars,
        input_poses: a.input_poses.clone(),
        sketch: a.sketch.then(|| scene::sketch::SketchStyle {
            stroke_px: a.sketch_stroke,
            wobble_px: a.sketch_wobble,
            fills: a.sketch_fills,
            seed: a.seed,
            ..Default::default()
        }),
    };
    if let Some(style) = &cfg.sketch {
        style.validate().map_err(|e| anyhow::anyhow!("--sketch: {e}"))?;
    }
    let bar = crate::progress::bar(scene::dataset::cars::plan(&cfg).len() as u64, "cars");
    let t0 = Instant::now();
    let _lock = svrf::lock::OutLock::acquire(&a.out)?;
    let summary = generate(&a.out, &cfg, |done, _| bar.set_position(done as u64))
        .with_context(|| format!("writing the dataset to {}", a.out.display()))?;
    bar.finish_and_clear();
    let secs = t0.elapsed().as_secs_f64();
    for w in &summary.warnings {
        eprintln!("warning: {w}");
    }
    let rays = summary.stats.primary_rays + summary.stats.shadow_rays;
    println!(
        "wrote {} images of {} cars to {} in {secs:.1} s ({:.0} images/s, {:.2} M rays/s; {} primary + {} shadow rays)",
        summary.images,
        summary.split.as_ref().map_or(0, |s| s.train.len() + s.held_out.len()),
        a.out.display(),
        summary.images as f64 / secs,
        rays as f64 / secs / 1e6,
        summary.stats.primary_rays,
        summary.stats.shadow_rays
    );
    if summary.kept > 0 {
        println!(
            "kept {} cars an earlier run had finished with these settings (remove the folder to render them afresh)",
            summary.kept
        );
    }
    println!("split: {}", a.out.join("split.json").display());
    Ok(())
}

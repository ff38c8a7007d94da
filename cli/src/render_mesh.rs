//! `svrf render-mesh`: previews a mesh file or a procedural car
//! (`procedural:N`) as a PNG grid at the given angles (`svrf::preview`).

use anyhow::{Context, Result};
use scene::config::SceneConfig;
use scene::import::Front;
use std::path::PathBuf;
use svrf::preview::{preview_mesh, MeshSource, PreviewConfig};

#[derive(clap::Args)]
pub struct Args {
    /// A mesh (.obj, .gltf, .glb) or `procedural:N` for the N-th procedural car.
    mesh: String,
    /// Angles about the y axis, degrees (0 sees the car's side, 90 its front).
    #[arg(long, value_delimiter = ',', default_value = "0,45,90,180,225,270")]
    angles: Vec<f32>,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Size of each view.
    #[arg(long, default_value_t = 256)]
    size: u32,
    /// Camera elevation above the xz-plane, degrees.
    #[arg(long, default_value_t = 0.0)]
    elevation: f32,
    /// Scene file (TOML or JSON).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Where the mesh's front points: +z, -z, +x or -x.
    #[arg(long, default_value = "+z")]
    front: Front,
    /// Seed of the procedural fleet.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Render the file as it is (no turn to front +x, no normalisation), with
    /// the cameras `svrf render` uses: for files in a field's frame, such as
    /// `svrf export`'s, so the two compare like with like.
    #[arg(long, conflicts_with = "front")]
    no_normalize: bool,
    /// No lights, full ambient: each surface shows its own colour (for
    /// `svrf export`'s files, whose colours carry the field's lighting).
    #[arg(long, conflicts_with = "scene")]
    unlit: bool,
    /// Draw a line drawing on white instead (`[sketch]` in a scene file sets
    /// every option): silhouette, creases and part edges.
    #[arg(long)]
    sketch: bool,
    /// With --sketch: line width, output pixels.
    #[arg(long, requires = "sketch")]
    stroke: Option<f32>,
    /// With --sketch: hand-drawn waver, output pixels.
    #[arg(long, requires = "sketch")]
    wobble: Option<f32>,
    /// With --sketch: flat material colours inside the lines.
    #[arg(long, requires = "sketch")]
    fills: bool,
}

pub fn run(a: &Args) -> Result<()> {
    anyhow::ensure!(!a.angles.is_empty() && a.angles.iter().all(|x| x.is_finite()), "--angles needs finite numbers");
    anyhow::ensure!((1..=4096).contains(&a.size), "--size must be 1..=4096");
    let scene_cfg = match &a.scene {
        Some(p) => SceneConfig::load(p)?,
        None if a.unlit => SceneConfig::unlit(),
        None => SceneConfig::default(),
    };
    let mut scene_cfg = scene_cfg;
    if a.sketch {
        let d = scene_cfg.sketch.take().unwrap_or_default();
        let style = scene::sketch::SketchStyle {
            stroke_px: a.stroke.unwrap_or(d.stroke_px),
            wobble_px: a.wobble.unwrap_or(d.wobble_px),
            fills: a.fills || d.fills,
            ..d
        };
        style.validate().map_err(|e| anyhow::anyhow!("--sketch: {e}"))?;
        scene_cfg.sketch = Some(style);
        scene_cfg.supersample = scene_cfg.supersample.max(2);
    }
    let source = if let Some(n) = a.mesh.strip_prefix("procedural:") {
        let index: usize = n.parse().with_context(|| format!("procedural:N needs a number, got {n:?}"))?;
        MeshSource::Procedural { seed: a.seed, index }
    } else if a.no_normalize {
        MeshSource::FileAsIs(PathBuf::from(&a.mesh))
    } else {
        MeshSource::File { path: PathBuf::from(&a.mesh), front: a.front }
    };
    let cfg =
        PreviewConfig { source, angles: a.angles.clone(), elevation: a.elevation, size: a.size, scene: scene_cfg };
    let preview = preview_mesh(&cfg)?;
    for w in &preview.warnings {
        eprintln!("warning: {w}");
    }
    preview.image.save_png(&a.out)?;
    println!("{}: {} views at {:?}° → {}", preview.name, preview.views, a.angles, a.out.display());
    Ok(())
}

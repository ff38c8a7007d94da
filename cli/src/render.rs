//! `svrf render`: renders a fitted radiance field at given angles as a PNG
//! row (the paper's Fig. 8), optionally with depth and opacity rows, and a
//! GIF turntable.

use anyhow::{Context, Result};
use nerf::dataset::cars::ImagePipeline;
use nerf::fit::{depth_image, opacity_image, Trainer};
use nerf::image::Image;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Folder holding checkpoint.safetensors.
    #[arg(long)]
    checkpoint: PathBuf,
    /// Angles on the ring, degrees.
    #[arg(long, value_delimiter = ',', default_value = "0,45,90,180,225,270")]
    angles: Vec<f32>,
    /// Output PNG grid.
    #[arg(long)]
    out: PathBuf,
    /// Add a depth row and an opacity row.
    #[arg(long)]
    depth: bool,
    /// Also write a turntable GIF here (36 frames).
    #[arg(long)]
    gif: Option<PathBuf>,
    /// Pixel scale of the output (32×32 renders are tiny).
    #[arg(long, default_value_t = 4)]
    scale: u32,
}

/// Nearest-neighbour upscale, for viewing.
pub fn upscale(img: &Image, k: u32) -> Image {
    let mut out = Image::new(img.width * k, img.height * k);
    for y in 0..out.height {
        for x in 0..out.width {
            out.data[(y * out.width + x) as usize] = img.at(x / k, y / k);
        }
    }
    out
}

/// Writes the Fig. 8 row of `model` at `angles` (with depth and opacity
/// rows when `depth`) to `out`, and a 36-frame turntable to `gif`.
pub fn write_views(
    model: &nerf::fit::Model,
    angles: &[f32],
    out: &std::path::Path,
    depth: bool,
    gif: Option<&std::path::Path>,
    scale: u32,
) -> Result<()> {
    let pipe = ImagePipeline::default();
    let renders: Vec<_> = angles.iter().map(|&deg| model.render(&pipe.final_camera(deg))).collect();
    let mut tiles: Vec<Image> = renders.iter().map(|r| r.image.clone()).collect();
    if depth {
        let (near, far) = nerf::volume::bounds_for(&pipe.final_camera(0.0));
        tiles.extend(renders.iter().map(|r| depth_image(r, near, far)));
        tiles.extend(renders.iter().map(opacity_image));
    }
    let tiles: Vec<Image> = tiles.iter().map(|t| upscale(t, scale)).collect();
    Image::grid(&tiles, angles.len()).save_png(out)?;
    if let Some(g) = gif {
        let frames: Vec<Image> =
            (0..36).map(|k| upscale(&model.render(&pipe.final_camera(k as f32 * 10.0)).image, scale)).collect();
        Image::save_gif(&frames, g)?;
    }
    Ok(())
}

pub fn run(a: &Args) -> Result<()> {
    anyhow::ensure!(!a.angles.is_empty() && a.angles.iter().all(|v| v.is_finite()), "--angles needs finite numbers");
    anyhow::ensure!((1..=64).contains(&a.scale), "--scale must be 1..=64");
    let model = Trainer::load(&a.checkpoint).with_context(|| format!("loading {}", a.checkpoint.display()))?.model;
    write_views(&model, &a.angles, &a.out, a.depth, a.gif.as_deref(), a.scale)?;
    println!("{} views at {:?}° → {}", a.angles.len(), a.angles, a.out.display());
    if let Some(g) = &a.gif {
        println!("turntable → {}", g.display());
    }
    Ok(())
}

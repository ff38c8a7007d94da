//! `svrf render`: renders a fitted radiance field at given angles as a PNG
//! row (the paper's Fig. 8), optionally with depth and opacity rows, and a
//! GIF turntable (`svrf::output::render_checkpoint`).

use anyhow::Result;
use geometry::rig::Rig;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Folder holding checkpoint.safetensors (a fit, an adversarial run, or `svrf fit --prior`).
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
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=64))]
    scale: u32,
    /// Final image size of the rig's cameras.
    #[arg(long, default_value_t = Rig::default().out_size, value_parser = clap::value_parser!(u32).range(1..=4096))]
    size: u32,
}

pub fn run(a: &Args) -> Result<()> {
    anyhow::ensure!(!a.angles.is_empty() && a.angles.iter().all(|v| v.is_finite()), "--angles needs finite numbers");
    svrf::output::render_checkpoint(&a.checkpoint, a.size, &a.angles, &a.out, a.depth, a.gif.as_deref(), a.scale)?;
    println!("{} views at {:?}° → {}", a.angles.len(), a.angles, a.out.display());
    if let Some(g) = &a.gif {
        println!("turntable → {}", g.display());
    }
    Ok(())
}

//! Quick drawings our renderer did not make (`scene::doodle`) to
//! cars with a sketch prior, each as `svrf fit --prior
//! PRIOR --image doodle-N.png [--fine-tune]` runs it (`fit_drawing`),
//! feed-forward and fine-tuned; and the README's opening picture: the first
//! drawing beside its fine-tuned car's turntable.
//!
//! ```text
//! cargo run --release -p svrf --features examples --example drawings -- models/prior-sketch.safetensors 12 out/drawings
//! ```
//! Writes `OUT/summary.json` (per drawing: its look, the width ratio
//! (narrowest ÷ widest over the ring), the side view's silhouette IoU and the seconds, both
//! ways), `OUT/doodle-N/` fit folders and `OUT/drawing-to-car.png`.

use geometry::image::Image;
use nerf::prior::finetune::FineTuneConfig;
use scene::doodle::Doodle;
use serde_json::json;
use std::path::{Path, PathBuf};
use svrf::fit::drawing::fit_drawing;

type Error = Box<dyn std::error::Error>;

/// The drawing (scaled to `height`) beside every 60° of its turntable strip.
fn figure(drawing: &Image, strip: &Image, height: u32) -> Image {
    let w = (drawing.width as f32 * height as f32 / drawing.height as f32).round() as u32;
    let page = drawing.resize_area(w, height);
    let frame = strip.height;
    let frames: Vec<Image> = (0..6)
        .map(|k| {
            let mut t = Image::new(frame, frame);
            for y in 0..frame {
                for x in 0..frame {
                    t.data[(y * frame + x) as usize] = strip.at(k * 6 * frame + x, y);
                }
            }
            t.resize_area(height, height)
        })
        .collect();
    let mut out = Image::new(w + 6 * height + 8, height);
    for (k, p) in out.data.iter_mut().enumerate() {
        let (x, y) = (k as u32 % out.width, k as u32 / out.width);
        *p = if x < w {
            page.at(x, y)
        } else if x < w + 8 {
            [1.0; 4]
        } else {
            let f = (x - w - 8) / height;
            let mut q = frames[f as usize].at((x - w - 8) % height, y);
            q[3] = 1.0;
            q
        };
    }
    out
}

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(prior), Some(n), Some(out)) = (args.get(1), args.get(2), args.get(3)) else {
        return Err("usage: drawings PRIOR N OUT".into());
    };
    let (prior, n, out) = (PathBuf::from(prior), n.parse::<u64>()?, PathBuf::from(out));
    // As `svrf` sets itself up: one pool on every core, and freed buffers kept (2× faster here).
    autodiff::set_threads_to_cores();
    std::fs::create_dir_all(&out)?;
    let mut rows = Vec::new();
    for seed in 0..n {
        let look = Doodle::random(seed);
        let path = out.join(format!("doodle-{seed}.png"));
        look.draw(seed).save_png(&path)?;
        let ff = fit_drawing(&prior, &path, 0.0, None, &out.join(format!("doodle-{seed}-feedforward")))?;
        let ft =
            fit_drawing(&prior, &path, 0.0, Some(&FineTuneConfig::default()), &out.join(format!("doodle-{seed}")))?;
        println!(
            "doodle-{seed}: feed-forward ratio {:.2} IoU {:.3} ({:.2} s); fine-tuned ratio {:.2} IoU {:.3} ({:.1} s)",
            ff.width_ratio, ff.silhouette_iou, ff.seconds, ft.width_ratio, ft.silhouette_iou, ft.seconds
        );
        rows.push(json!({
            "drawing": format!("doodle-{seed}"),
            "size": [look.width, look.height], "stroke_px": look.stroke_px, "fill": look.fill,
            "shade": look.shade, "aspect": look.aspect, "colours": ft.colours,
            "feedforward": {"width_ratio": ff.width_ratio, "silhouette_iou": ff.silhouette_iou, "seconds": ff.seconds},
            "finetuned": {"width_ratio": ft.width_ratio, "silhouette_iou": ft.silhouette_iou, "seconds": ft.seconds},
        }));
    }
    let strip = Image::load(&out.join("doodle-0").join("turntable.png"))?;
    figure(&Image::load(&out.join("doodle-0.png"))?, &strip, 128).save_png(&out.join("drawing-to-car.png"))?;
    let summary = json!({
        "command": format!("cargo run --release -p svrf --features examples --example drawings -- {} {n} {}", prior.display(), out.display()),
        "seed": "doodle N: Doodle::random(N), drawn with seed N",
        "commit": std::env::var("SVRF_COMMIT").unwrap_or_default(),
        "date": std::env::var("SVRF_DATE").unwrap_or_default(),
        "prior": prior,
        "drawings": rows,
    });
    autodiff::io::atomic_write(
        &Path::new(&out).join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(())
}

//! A user's image made into a training view: an image already at the rig's
//! size with alpha is used as is; otherwise the object is found (from the
//! alpha channel, or against the background colour read off the border),
//! cropped to a square with a 20 % margin, resized and put on black with
//! its mask as alpha.

use crate::image::{Image, ImageError};
use std::path::Path;

/// Prepares a user image: if it is not already a 32×32 render with alpha,
/// the background is taken from the border (or the alpha channel), the
/// object is cropped to a square with a 20 % margin, resized to 32×32 and
/// put on black with its mask as alpha. Returns the image and what was done.
pub fn prepare_image(path: &Path, size: u32) -> Result<(Image, Vec<String>), ImageError> {
    let img = Image::load(path)?;
    let has_alpha = img.data.iter().any(|p| p[3] < 0.99);
    if (img.width, img.height) == (size, size) && has_alpha {
        return Ok((img, vec![format!("used {} as is ({size}×{size} with alpha)", path.display())]));
    }
    let mut notes = Vec::new();
    let (w, h) = (img.width, img.height);
    let mask: Vec<bool> = if has_alpha {
        notes.push("object mask from the alpha channel".into());
        img.data.iter().map(|p| p[3] > 0.5).collect()
    } else {
        let mut border: Vec<[f32; 4]> = Vec::new();
        for x in 0..w {
            border.push(img.at(x, 0));
            border.push(img.at(x, h - 1));
        }
        for y in 0..h {
            border.push(img.at(0, y));
            border.push(img.at(w - 1, y));
        }
        let median = |c: usize| {
            let mut v: Vec<f32> = border.iter().map(|p| p[c]).collect();
            v.sort_by(f32::total_cmp);
            v[v.len() / 2]
        };
        let bg = [median(0), median(1), median(2)];
        notes.push(format!("background colour {:.2} {:.2} {:.2} detected from the border", bg[0], bg[1], bg[2]));
        img.data.iter().map(|p| (0..3).map(|c| (p[c] - bg[c]).abs()).fold(0.0, f32::max) > 0.08).collect()
    };
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    let mut count = 0;
    for y in 0..h {
        for x in 0..w {
            if mask[(y * w + x) as usize] {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                count += 1;
            }
        }
    }
    if count < 16 {
        return Err(ImageError::NoObject { path: path.into() });
    }
    // A square crop around the object with a 20 % margin, clamped to the image.
    let side = ((x1 - x0 + 1).max(y1 - y0 + 1) as f32 * 1.2).ceil() as u32;
    let side = side.min(w.max(h));
    let cx = (x0 + x1) / 2;
    let cy = (y0 + y1) / 2;
    let mut sq = Image::new(side, side);
    for y in 0..side {
        for x in 0..side {
            let (sx, sy) = ((cx + x) as i64 - (side / 2) as i64, (cy + y) as i64 - (side / 2) as i64);
            if sx >= 0 && sy >= 0 && (sx as u32) < w && (sy as u32) < h {
                let k = (sy as u32 * w + sx as u32) as usize;
                let p = img.data[k];
                sq.data[(y * side + x) as usize] = if mask[k] { [p[0], p[1], p[2], 1.0] } else { [0.0; 4] };
            }
        }
    }
    notes.push(format!("cropped to the object: {side}×{side} px around ({cx}, {cy}) with a 20 % margin, resized to {size}×{size}, on black"));
    Ok((sq.resize_area(size, size), notes))
}

//! A user's image made into a training view: an image already at the rig's
//! size with alpha is used as is; otherwise the object is found (from the
//! alpha channel, the user's mask, a plain background's colour read off the
//! border, or GrabCut on any other background: `segment`), framed, resized
//! and put on black with its mask as alpha.

use crate::input::segment::{segment, Seed, SegmentConfig};
use geometry::image::{Image, ImageError};
use std::path::{Path, PathBuf};

/// What the user says about where the object is.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Hint {
    /// Nothing: alpha if the image has it, else found automatically.
    #[default]
    None,
    /// The object lies in `[x0, x1) × [y0, y1)` (GrabCut's box).
    Box([u32; 4]),
    /// A mask image of the photo's size: the object is where it is bright (or opaque).
    Mask(PathBuf),
}

/// How a user's image is framed before it is resized to the rig's size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Framing {
    /// Crop a square around the object with a 20 % margin (per-scene fits:
    /// the object fills the view whatever the photo's framing).
    Object,
    /// Keep the photo's framing, padded to a square about its centre: for a
    /// prior, whose training views frame a car at the ring's distance, the
    /// object's size in the frame tells its distance (ours).
    Keep,
}

/// Prepares a user image: if it is not already a `size`×`size` render with
/// alpha, the object is found (from the alpha channel, or automatically),
/// framed by `framing`, resized to `size`×`size` and put on black with its
/// mask as alpha. Returns the image and what was done.
pub fn prepare_image(path: &Path, size: u32, framing: Framing) -> Result<(Image, Vec<String>), ImageError> {
    prepare_image_with(path, size, framing, &Hint::None).map(|p| (p.image, p.notes))
}

/// A prepared input: the view, what was done, and the mask used at the
/// photo's resolution (None when the image was used as is).
pub struct Prepared {
    pub image: Image,
    pub notes: Vec<String>,
    pub mask: Option<Image>,
}

/// [`prepare_image`] with the user's `hint` of where the object is.
pub fn prepare_image_with(path: &Path, size: u32, framing: Framing, hint: &Hint) -> Result<Prepared, ImageError> {
    let img = Image::load(path)?;
    let has_alpha = img.data.iter().any(|p| p[3] < 0.99);
    if (img.width, img.height) == (size, size) && has_alpha && *hint == Hint::None {
        let notes = vec![format!("used {} as is ({size}×{size} with alpha)", path.display())];
        return Ok(Prepared { image: img, notes, mask: None });
    }
    let mut notes = Vec::new();
    let mask = object_mask(path, &img, has_alpha, hint, &mut notes)?;
    let (w, h) = (img.width, img.height);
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
    let mut mask_image = Image::new(w, h);
    mask_image.data.iter_mut().zip(&mask).for_each(|(p, &m)| *p = if m { [1.0; 4] } else { [0.0, 0.0, 0.0, 1.0] });
    let (side, cx, cy) = match framing {
        // A square crop around the object with a 20 % margin, clamped to the image.
        Framing::Object => {
            let side = ((x1 - x0 + 1).max(y1 - y0 + 1) as f32 * 1.2).ceil() as u32;
            (side.min(w.max(h)), (x0 + x1) / 2, (y0 + y1) / 2)
        }
        Framing::Keep => (w.max(h), w / 2, h / 2),
    };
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
    notes.push(match framing {
        Framing::Object => format!("cropped to the object: {side}×{side} px around ({cx}, {cy}) with a 20 % margin, resized to {size}×{size}, on black"),
        Framing::Keep => format!("kept the framing: {side}×{side} px about the centre, resized to {size}×{size}, on black"),
    });
    Ok(Prepared { image: sq.resize_area(size, size), notes, mask: Some(mask_image) })
}

/// Border pixels may differ from their median by this much in each channel
/// for the background to count as plain (and be keyed out by colour).
const PLAIN: f32 = 0.08;

/// The object's pixels: the user's mask, else alpha > ½ when the image has
/// alpha; else, on a plain background (95 % of the border within 0.08 of
/// its median colour in every channel), the pixels that differ from that
/// colour by more than 0.08; on any other background (or with a box),
/// GrabCut (`segment`).
fn object_mask(
    path: &Path,
    img: &Image,
    has_alpha: bool,
    hint: &Hint,
    notes: &mut Vec<String>,
) -> Result<Vec<bool>, ImageError> {
    let (w, h) = (img.width, img.height);
    let fail = |msg: String| ImageError::Object { path: path.into(), msg };
    match hint {
        Hint::Mask(m) => {
            let mask = Image::load_sized(m, w, h)?;
            let opaque = mask.data.iter().any(|p| p[3] < 0.99);
            let on: Vec<bool> =
                mask.data.iter().map(|p| if opaque { p[3] > 0.5 } else { (p[0] + p[1] + p[2]) / 3.0 > 0.5 }).collect();
            if !on.iter().any(|&b| b) {
                return Err(ImageError::Object {
                    path: m.clone(),
                    msg: "the mask is empty (no pixel is bright or opaque)".into(),
                });
            }
            notes.push(format!("object mask from {}", m.display()));
            return Ok(on);
        }
        Hint::Box([x0, y0, x1, y1]) => {
            let seed = Seed::Box { x0: *x0, y0: *y0, x1: *x1, y1: *y1 };
            notes.push(format!("object found by GrabCut inside the box ({x0}, {y0})–({x1}, {y1})"));
            return segment(img, seed, &SegmentConfig::default()).map_err(|e| fail(e.to_string()));
        }
        Hint::None if has_alpha => {
            notes.push("object mask from the alpha channel".into());
            return Ok(img.data.iter().map(|p| p[3] > 0.5).collect());
        }
        Hint::None => {}
    }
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
    let differs = |p: &[f32; 4]| (0..3).map(|c| (p[c] - bg[c]).abs()).fold(0.0, f32::max) > PLAIN;
    let plain = border.iter().filter(|p| !differs(p)).count() as f32 >= 0.95 * border.len() as f32;
    if plain {
        notes.push(format!("plain background colour {:.2} {:.2} {:.2} detected from the border", bg[0], bg[1], bg[2]));
        return Ok(img.data.iter().map(differs).collect());
    }
    notes.push("background not plain: object found by GrabCut from the border".into());
    segment(img, Seed::Border, &SegmentConfig::default()).map_err(|e| fail(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 64×48 white photo with a dark 20×8 box at (10, 20).
    fn photo(dir: &Path) -> std::path::PathBuf {
        let mut img = Image::new(64, 48);
        for (k, p) in img.data.iter_mut().enumerate() {
            let (x, y) = (k % 64, k / 64);
            let inside = (10..30).contains(&x) && (20..28).contains(&y);
            *p = if inside { [0.2, 0.1, 0.1, 1.0] } else { [1.0, 1.0, 1.0, 1.0] };
        }
        let path = dir.join("photo.png");
        img.save_png(&path).unwrap();
        path
    }

    fn coverage(img: &Image) -> f32 {
        img.data.iter().map(|p| p[3]).sum::<f32>() / img.data.len() as f32
    }

    /// Object framing fills the view with the box; kept framing keeps its
    /// share of the (padded) photo: 160 of 64² pixels. Both put it on black.
    #[test]
    fn object_framing_fills_the_view_and_kept_framing_keeps_the_scale() {
        let dir = std::env::temp_dir().join(format!("svrf-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = photo(&dir);
        let (object, _) = prepare_image(&path, 32, Framing::Object).unwrap();
        let (kept, notes) = prepare_image(&path, 32, Framing::Keep).unwrap();
        assert!(notes.iter().any(|n| n.contains("plain background colour 1.00 1.00 1.00")), "{notes:?}");
        assert!((coverage(&kept) - 160.0 / 4096.0).abs() < 0.01, "kept: {}", coverage(&kept));
        assert!(coverage(&object) > 0.25, "object: {}", coverage(&object));
        assert!(kept.data.iter().all(|p| p[3] > 0.5 || p[..3] == [0.0; 3]), "background not black");
        std::fs::remove_dir_all(&dir).ok();
    }
}

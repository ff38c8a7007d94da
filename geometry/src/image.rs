//! RGBA float images: crop, area resize, mirror, grids, and PNG files
//! (written atomically).

use crate::error::FileError;
use std::path::{Path, PathBuf};

/// An image problem, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("{path}: not a readable image ({msg})")]
    Decode { path: PathBuf, msg: String },
    #[error("{path}: image is {got_w}×{got_h}, expected {want_w}×{want_h}")]
    WrongSize { path: PathBuf, got_w: u32, got_h: u32, want_w: u32, want_h: u32 },
    #[error("{path}: no object found (it looks like a plain background)")]
    NoObject { path: PathBuf },
    #[error("{path}: {msg}")]
    Object { path: PathBuf, msg: String },
    #[error("{path}: could not encode image ({msg})")]
    Encode { path: PathBuf, msg: String },
}

/// The most pixels an image may have to be read (ours): a 40-megapixel
/// photo, whose f32 copy is 640 MB.
pub const MAX_PIXELS: u64 = 40_000_000;

/// The most memory the decoder may take for one image: 40 megapixels of
/// 16-bit RGBA.
pub const MAX_DECODE_BYTES: u64 = MAX_PIXELS * 8;

/// The most 8-bit RGBA bytes a file may decode to per byte of its own
/// (ours): zlib, under PNG, compresses at most about 1032:1, and a JPEG
/// of flat colour stays well under that. A few bytes that declare a huge
/// image are damage, refused before the decoder allocates for it.
pub const MAX_RATIO: u64 = 1100;

/// Row-major RGBA, values in [0, 1] (colour display-encoded, alpha linear).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub data: Vec<[f32; 4]>,
}

impl Image {
    /// A blank (transparent black) image.
    pub fn new(width: u32, height: u32) -> Self {
        Image { width, height, data: vec![[0.0; 4]; (width * height) as usize] }
    }

    /// The pixel at (x, y).
    pub fn at(&self, x: u32, y: u32) -> [f32; 4] {
        self.data[(y * self.width + x) as usize]
    }

    /// Removes `c` pixels from every side (Sec. 2.9.4).
    pub fn crop(&self, c: u32) -> Image {
        self.window(c, c, self.width.saturating_sub(2 * c), self.height.saturating_sub(2 * c))
    }

    /// The `w × h` pixels from column `x0`, row `y0` on.
    pub fn window(&self, x0: u32, y0: u32, w: u32, h: u32) -> Image {
        let mut out = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                out.data[(y * w + x) as usize] = self.at(x + x0, y + y0);
            }
        }
        out
    }

    /// Area-average resize: each output pixel is the mean of the input area
    /// it covers (exact box filter, fractional pixel weights), so a 196→32
    /// shrink keeps every pixel's footprint, matching the resized camera.
    pub fn resize_area(&self, w: u32, h: u32) -> Image {
        let sx = self.width as f64 / w as f64;
        let sy = self.height as f64 / h as f64;
        let mut out = Image::new(w, h);
        for oy in 0..h {
            let (y0, y1) = (oy as f64 * sy, (oy + 1) as f64 * sy);
            for ox in 0..w {
                let (x0, x1) = (ox as f64 * sx, (ox + 1) as f64 * sx);
                let mut acc = [0.0f64; 4];
                let mut total = 0.0;
                for iy in y0.floor() as u32..(y1.ceil() as u32).min(self.height) {
                    let wy = (y1.min(iy as f64 + 1.0) - y0.max(iy as f64)).max(0.0);
                    for ix in x0.floor() as u32..(x1.ceil() as u32).min(self.width) {
                        let wx = (x1.min(ix as f64 + 1.0) - x0.max(ix as f64)).max(0.0);
                        let p = self.at(ix, iy);
                        for k in 0..4 {
                            acc[k] += wx * wy * p[k] as f64;
                        }
                        total += wx * wy;
                    }
                }
                out.data[(oy * w + ox) as usize] = acc.map(|v| (v / total) as f32);
            }
        }
        out
    }

    /// The image (colours over black, with alpha) composited over `bg`:
    /// `rgb + (1 − α)·bg`, alpha kept.
    pub fn over(&self, bg: [f32; 3]) -> Image {
        let data = self.data.iter().map(|p| [0, 1, 2].map(|c| p[c] + (1.0 - p[3]) * bg[c])).zip(&self.data);
        Image { width: self.width, height: self.height, data: data.map(|(c, p)| [c[0], c[1], c[2], p[3]]).collect() }
    }

    /// The image mirrored left–right (the symmetry assumption, Sec. 2.8).
    pub fn mirrored(&self) -> Image {
        let mut out = self.clone();
        for y in 0..self.height {
            for x in 0..self.width {
                out.data[(y * self.width + x) as usize] = self.at(self.width - 1 - x, y);
            }
        }
        out
    }

    /// Images side by side in rows of `cols`, on black.
    pub fn grid(images: &[Image], cols: usize) -> Image {
        let (w, h) =
            (images.iter().map(|i| i.width).max().unwrap_or(0), images.iter().map(|i| i.height).max().unwrap_or(0));
        let cols = cols.max(1);
        let rows = images.len().div_ceil(cols);
        let mut out = Image::new(w * cols as u32, h * rows as u32);
        for (k, img) in images.iter().enumerate() {
            let (ox, oy) = ((k % cols) as u32 * w, (k / cols) as u32 * h);
            for y in 0..img.height {
                for x in 0..img.width {
                    let mut p = img.at(x, y);
                    p[3] = 1.0;
                    out.data[((oy + y) * out.width + ox + x) as usize] = p;
                }
            }
        }
        out
    }

    /// Encodes as 8-bit RGBA.
    pub fn to_rgba8(&self) -> image::RgbaImage {
        let bytes = self.data.iter().flat_map(|p| p.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)).collect();
        image::RgbaImage::from_raw(self.width, self.height, bytes).expect("sized")
    }

    /// Writes a PNG atomically (temporary file, then rename).
    pub fn save_png(&self, path: &Path) -> Result<(), ImageError> {
        let mut bytes = Vec::new();
        self.to_rgba8()
            .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
            .map_err(|e| ImageError::Encode { path: path.into(), msg: e.to_string() })?;
        autodiff::io::atomic_write(path, &bytes).map_err(|e| match e {
            autodiff::Error::Io { path, source } => FileError::io(path, source).into(),
            other => ImageError::Encode { path: path.into(), msg: other.to_string() },
        })
    }

    /// Writes a looping GIF (80 ms a frame, on black) atomically.
    pub fn save_gif(frames: &[Image], path: &Path) -> Result<(), ImageError> {
        let enc_err = |e: image::ImageError| ImageError::Encode { path: path.into(), msg: e.to_string() };
        let mut bytes = Vec::new();
        {
            let mut enc = image::codecs::gif::GifEncoder::new_with_speed(&mut bytes, 10);
            enc.set_repeat(image::codecs::gif::Repeat::Infinite).map_err(enc_err)?;
            for f in frames {
                let mut rgba = f.to_rgba8();
                rgba.pixels_mut().for_each(|p| p.0[3] = 255);
                enc.encode_frame(image::Frame::from_parts(rgba, 0, 0, image::Delay::from_numer_denom_ms(80, 1)))
                    .map_err(enc_err)?;
            }
        }
        autodiff::io::atomic_write(path, &bytes)
            .map_err(|e| ImageError::Encode { path: path.into(), msg: e.to_string() })
    }

    /// Reads any PNG/JPEG the `image` crate decodes; missing alpha is 1.
    /// Images over [`MAX_PIXELS`], or larger than their file could hold
    /// ([`MAX_RATIO`]), are refused from their header, and the decoder is
    /// held to [`MAX_DECODE_BYTES`]: a file that declares huge dimensions
    /// costs an error, not the memory it asks for.
    pub fn load(path: &Path) -> Result<Image, ImageError> {
        let bytes = std::fs::read(path).map_err(|source| FileError::io(path, source))?;
        let decode = |msg: String| ImageError::Decode { path: path.into(), msg };
        let reader = || {
            image::ImageReader::new(std::io::Cursor::new(&bytes))
                .with_guessed_format()
                .map_err(|e| decode(e.to_string()))
        };
        let (w, h) = reader()?.into_dimensions().map_err(|e| decode(e.to_string()))?;
        let pixels = w as u64 * h as u64;
        if pixels > MAX_PIXELS {
            return Err(decode(format!(
                "{w}×{h} is {:.0} megapixels; svrf reads up to {} (shrink it first)",
                pixels as f64 / 1e6,
                MAX_PIXELS / 1_000_000
            )));
        }
        if 4 * pixels > MAX_RATIO * bytes.len() as u64 + (1 << 16) {
            return Err(decode(format!(
                "it declares {w}×{h} pixels, more than {} bytes can hold: it is damaged",
                bytes.len()
            )));
        }
        let mut reader = reader()?;
        let mut limits = image::Limits::default();
        limits.max_alloc = Some(MAX_DECODE_BYTES);
        reader.limits(limits);
        let img = reader.decode().map_err(|e| decode(e.to_string()))?;
        let rgba = img.to_rgba8();
        let data = rgba.pixels().map(|p| p.0.map(|v| v as f32 / 255.0)).collect();
        Ok(Image { width: rgba.width(), height: rgba.height(), data })
    }

    /// Reads an image that must be `w`×`h`.
    pub fn load_sized(path: &Path, w: u32, h: u32) -> Result<Image, ImageError> {
        let img = Image::load(path)?;
        if (img.width, img.height) != (w, h) {
            return Err(ImageError::WrongSize {
                path: path.into(),
                got_w: img.width,
                got_h: img.height,
                want_w: w,
                want_h: h,
            });
        }
        Ok(img)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_resize_preserves_means_and_crop_removes_borders() {
        let mut img = Image::new(196, 196);
        for (k, p) in img.data.iter_mut().enumerate() {
            let v = ((k * 7919) % 97) as f32 / 96.0;
            *p = [v, 1.0 - v, 0.5, 1.0];
        }
        let small = img.resize_area(32, 32);
        let mean = |i: &Image, c: usize| i.data.iter().map(|p| p[c] as f64).sum::<f64>() / i.data.len() as f64;
        assert!((mean(&img, 0) - mean(&small, 0)).abs() < 1e-5);
        let c = img.crop(30);
        assert_eq!((c.width, c.height), (136, 136));
        assert_eq!(c.at(0, 0), img.at(30, 30));
    }

    #[test]
    fn png_round_trip_and_bad_files() {
        let dir = std::env::temp_dir().join(format!("svrf-img-{}", std::process::id()));
        let p = dir.join("a.png");
        let mut img = Image::new(3, 2);
        img.data[4] = [1.0, 0.0, 0.5, 1.0];
        img.save_png(&p).unwrap();
        let back = Image::load_sized(&p, 3, 2).unwrap();
        assert_eq!(back.at(1, 1)[0], 1.0);
        assert!((back.at(1, 1)[2] - 0.5).abs() < 0.003);
        let e = Image::load_sized(&p, 4, 4).unwrap_err().to_string();
        assert!(e.contains("a.png") && e.contains("3×2") && e.contains("4×4"), "{e}");
        std::fs::write(&p, b"not a png").unwrap();
        assert!(Image::load(&p).unwrap_err().to_string().contains("not a readable image"));
        assert!(Image::load(&dir.join("missing.png")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

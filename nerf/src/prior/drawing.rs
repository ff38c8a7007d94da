//! A drawing read as a car: the strokes, the colour fills and the
//! silhouette they enclose, found from the marks on the page, not from alpha
//! — a drawing is an opaque page, scanned or photographed.
//!
//! The steps (all ours):
//! 1. **Work size.** The page is area-shrunk so its long side is at most
//!    [`WORK_SIZE`] pixels, over white where it has alpha.
//! 2. **The page's colour**, per pixel: a quadratic surface in x and y per
//!    channel, fitted by least squares to the pixels that look like paper,
//!    three times, starting from the border's median colour. Uneven light on
//!    photographed paper is a slow gradient; the quadratic takes it out.
//! 3. **Marks**: a pixel whose colour, divided by the page's there, is darker
//!    than [`MARK`] in some channel (black ink, coloured pens, paint).
//! 4. **Strokes and fills**: marks that survive an opening (erosion, then
//!    dilation) by [`STROKE_RADIUS`] are fills; the thin rest are strokes.
//! 5. **Silhouette**: the marks dilated by [`GAP`] (closing small gaps in an
//!    outline); the page reached from the border through the rest is outside;
//!    all else, eroded back by [`GAP`], is the car.
//!
//! What the prior sees ([`Drawing::input`]) is the drawing redrawn the same
//! way for every source — the renderer's sketches when a prior is trained,
//! a user's drawing when it is applied: white page, strokes as solid black
//! lines at least [`STROKE_OUT`] wide, and
//! inside the silhouette either the fills' colours on white ([`Colours::Fills`])
//! or neutral grey, fills and all ([`Colours::Neutral`]: a pencil drawing's
//! hatching or a filled-in tyre is not a colour, and a prior trained on the
//! renderer's filled tyres must not need them).

use geometry::image::{Image, ImageError};
use std::path::{Path, PathBuf};

/// The long side of the working page, in pixels.
pub const WORK_SIZE: u32 = 256;
/// A mark is at least this much darker than the page in some channel.
pub const MARK: f32 = 0.25;
/// Marks wider than twice this (at the work size) are fills, not strokes.
pub const STROKE_RADIUS: usize = 3;
/// Gaps in an outline up to twice this wide (at the work size) are closed.
pub const GAP: usize = 2;
/// A fill is coloured when its channels spread at least this much.
pub const CHROMA: f32 = 0.15;
/// Strokes reach the prior at least this wide, in pixels of its input drawn
/// at 4× (one pixel of a 32-px input: the renderer's sketches' width).
pub const STROKE_OUT: f32 = 4.0;
/// The grey inside a drawing without colour fills.
pub const NEUTRAL: f32 = 0.75;

/// A drawing problem, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum DrawingError {
    #[error(transparent)]
    Image(#[from] ImageError),
    #[error("{path}: nothing is drawn on this page (no strokes or colour found)")]
    EmptyPage { path: PathBuf },
    #[error("{path}: the strokes enclose no region (an open line or scribble?): close the car's outline")]
    NoClosedRegion { path: PathBuf },
    #[error(
        "{path}: the strokes leave nothing to fill: the closed region is {percent:.0} % strokes \
         (hatching or a scribble?); draw the car's outline around blank paper or colour"
    )]
    NothingToFill { path: PathBuf, percent: f64 },
}

/// How the silhouette's inside is redrawn for the prior.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Colours {
    /// The fills' own colours, blank paper white.
    Fills,
    /// Neutral grey inside, fills included; the strokes on it.
    Neutral,
}

/// A drawing at the work size, read.
#[derive(Clone, Debug)]
pub struct Drawing {
    pub width: usize,
    pub height: usize,
    /// How dark each stroke pixel is (0 elsewhere), in [0, 1].
    pub stroke: Vec<f32>,
    /// Marks at least half dark (ink, pen, a filled tyre, dark paint).
    pub dark: Vec<bool>,
    /// The fill's colour (divided by the page's) where a fill is.
    pub fill: Vec<Option<[f32; 3]>>,
    pub silhouette: Vec<bool>,
    /// The silhouette's bounds, `[x0, y0, x1, y1)`.
    pub bbox: [usize; 4],
    /// Whether the drawing has colour fills (≥ 2 % of the silhouette).
    pub coloured: bool,
}

/// Where a drawing lands in the prior's frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Frame {
    /// Silhouette height, bottom edge and horizontal centre, as fractions of the frame.
    pub height: f32,
    pub bottom: f32,
    pub centre_x: f32,
}

/// How the drawing maps into the output square.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Placement {
    /// The page is the camera's frame (the renderer's sketches).
    AsDrawn,
    /// The silhouette is scaled and moved to `Frame` (a user's drawing),
    /// shrunk further if it would be wider than 94 % of the frame.
    Fit(Frame),
}

fn luma(c: [f32; 3]) -> f32 {
    0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]
}

/// Per-channel least-squares quadratic `a + bx + cy + dx² + exy + fy²`
/// through the `(x, y, colour)` samples; None when they are too few.
fn fit_quadratic(samples: &[(f32, f32, [f32; 3])]) -> Option<[[f64; 6]; 3]> {
    if samples.len() < 24 {
        return None;
    }
    let basis = |x: f32, y: f32| [1.0, x as f64, y as f64, (x * x) as f64, (x * y) as f64, (y * y) as f64];
    let (mut ata, mut atb) = ([[0.0f64; 6]; 6], [[0.0f64; 6]; 3]);
    for &(x, y, c) in samples {
        let b = basis(x, y);
        for i in 0..6 {
            for j in 0..6 {
                ata[i][j] += b[i] * b[j];
            }
            for k in 0..3 {
                atb[k][i] += b[i] * c[k] as f64;
            }
        }
    }
    let mut out = [[0.0; 6]; 3];
    for k in 0..3 {
        out[k] = solve6(ata, atb[k])?;
    }
    Some(out)
}

/// Gaussian elimination with partial pivoting (6 unknowns), with a small ridge.
fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
    for (i, row) in a.iter_mut().enumerate() {
        row[i] += 1e-9;
    }
    for col in 0..6 {
        let piv = (col..6).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let (top, below) = a.split_at_mut(col + 1);
        let pivot_row = &top[col];
        for (k, row) in below.iter_mut().enumerate() {
            let f = row[col] / pivot_row[col];
            for (x, p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
            b[col + 1 + k] -= f * b[col];
        }
    }
    let mut x = [0.0; 6];
    for r in (0..6).rev() {
        let s: f64 = (r + 1..6).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// Counts of `mask` in the (2r+1)² window around each pixel (out of bounds counts 0).
fn window_counts(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<u32> {
    let mut sat = vec![0u32; (w + 1) * (h + 1)];
    for y in 0..h {
        for x in 0..w {
            sat[(y + 1) * (w + 1) + x + 1] =
                mask[y * w + x] as u32 + sat[y * (w + 1) + x + 1] + sat[(y + 1) * (w + 1) + x] - sat[y * (w + 1) + x];
        }
    }
    let mut out = vec![0; w * h];
    for y in 0..h {
        let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
            out[y * w + x] =
                sat[y1 * (w + 1) + x1] + sat[y0 * (w + 1) + x0] - sat[y0 * (w + 1) + x1] - sat[y1 * (w + 1) + x0];
        }
    }
    out
}

fn dilate(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    window_counts(mask, w, h, r).into_iter().map(|c| c > 0).collect()
}

fn erode(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let full = ((2 * r + 1) * (2 * r + 1)) as u32;
    window_counts(mask, w, h, r).into_iter().map(|c| c == full).collect()
}

/// Pixels reachable from the border through `open` (4-connected).
fn reach_from_border(open: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut seen = vec![false; w * h];
    let mut stack: Vec<usize> =
        (0..w).flat_map(|x| [x, (h - 1) * w + x]).chain((0..h).flat_map(|y| [y * w, y * w + w - 1])).collect();
    while let Some(k) = stack.pop() {
        if seen[k] || !open[k] {
            continue;
        }
        seen[k] = true;
        let (x, y) = (k % w, k / w);
        if x > 0 {
            stack.push(k - 1);
        }
        if x + 1 < w {
            stack.push(k + 1);
        }
        if y > 0 {
            stack.push(k - w);
        }
        if y + 1 < h {
            stack.push(k + w);
        }
    }
    seen
}

/// The page's colour at every pixel (step 2).
fn page_colour(px: &[[f32; 3]], w: usize, h: usize) -> Vec<[f32; 3]> {
    let mut border: Vec<[f32; 3]> = (0..w)
        .flat_map(|x| [px[x], px[(h - 1) * w + x]])
        .chain((0..h).flat_map(|y| [px[y * w], px[y * w + w - 1]]))
        .collect();
    border.sort_by(|a, b| luma(*a).total_cmp(&luma(*b)));
    let mut page = vec![border[border.len() / 2]; w * h];
    let norm = |x: usize, n: usize| 2.0 * x as f32 / n.max(2) as f32 - 1.0;
    for _ in 0..3 {
        let samples: Vec<(f32, f32, [f32; 3])> = (0..w * h)
            .filter(|&k| (0..3).all(|c| (px[k][c] - page[k][c]).abs() < 0.12))
            .step_by(3)
            .map(|k| (norm(k % w, w), norm(k / w, h), px[k]))
            .collect();
        let Some(q) = fit_quadratic(&samples) else { break };
        for (k, p) in page.iter_mut().enumerate() {
            let (x, y) = (norm(k % w, w) as f64, norm(k / w, h) as f64);
            let b = [1.0, x, y, x * x, x * y, y * y];
            *p = [0, 1, 2].map(|c| (b.iter().zip(&q[c]).map(|(u, v)| u * v).sum::<f64>() as f32).clamp(0.02, 1.0));
        }
    }
    page
}

impl Drawing {
    /// Reads the drawing in the image file `path`.
    pub fn read(path: &Path) -> Result<Drawing, DrawingError> {
        Drawing::of(&Image::load(path)?, path)
    }

    /// Reads `img`, naming `path` in its errors.
    pub fn of(img: &Image, path: &Path) -> Result<Drawing, DrawingError> {
        // Shrunk, never enlarged: enlarging would thicken strokes into fills.
        let s = (WORK_SIZE as f32 / img.width.max(img.height) as f32).min(1.0);
        let (w, h) =
            (((img.width as f32 * s).round() as usize).max(1), ((img.height as f32 * s).round() as usize).max(1));
        let work = img.resize_area(w as u32, h as u32);
        // Over white: transparency is blank paper.
        let px: Vec<[f32; 3]> = work.data.iter().map(|p| [0, 1, 2].map(|c| p[c] * p[3] + 1.0 - p[3])).collect();
        let page = page_colour(&px, w, h);
        let reflect: Vec<[f32; 3]> =
            px.iter().zip(&page).map(|(p, q)| [0, 1, 2].map(|c| (p[c] / q[c]).min(1.0))).collect();
        let darkness: Vec<f32> = reflect.iter().map(|r| 1.0 - r[0].min(r[1]).min(r[2])).collect();
        let marks: Vec<bool> = darkness.iter().map(|&d| d >= MARK).collect();
        let empty = || DrawingError::EmptyPage { path: path.into() };
        if marks.iter().filter(|&&m| m).count() < (w * h / 5000).max(8) {
            return Err(empty());
        }
        let fills = dilate(&erode(&marks, w, h, STROKE_RADIUS), w, h, STROKE_RADIUS);
        let fills: Vec<bool> = fills.iter().zip(&marks).map(|(f, m)| *f && *m).collect();
        let closed = dilate(&marks, w, h, GAP);
        let open: Vec<bool> = closed.iter().map(|c| !c).collect();
        let outside = reach_from_border(&open, w, h);
        let inside: Vec<bool> = outside.iter().map(|o| !o).collect();
        let silhouette: Vec<bool> = erode(&inside, w, h, GAP).iter().zip(&marks).map(|(s, m)| *s || *m).collect();
        let silhouette: Vec<bool> = silhouette.iter().zip(&inside).map(|(s, i)| *s && *i).collect();
        let area = silhouette.iter().filter(|&&s| s).count();
        let (xs, ys): (Vec<usize>, Vec<usize>) = (0..w * h).filter(|&k| silhouette[k]).map(|k| (k % w, k / w)).unzip();
        let bbox = [
            *xs.iter().min().ok_or_else(empty)?,
            *ys.iter().min().ok_or_else(empty)?,
            xs.iter().max().ok_or_else(empty)? + 1,
            ys.iter().max().ok_or_else(empty)? + 1,
        ];
        let box_area = (bbox[2] - bbox[0]) * (bbox[3] - bbox[1]);
        let strokes: Vec<bool> = marks.iter().zip(&fills).map(|(m, f)| *m && !*f).collect();
        let interior = (0..w * h).filter(|&k| silhouette[k] && !strokes[k]).count();
        if (interior as f64) < 0.01 * box_area as f64 {
            return Err(DrawingError::NoClosedRegion { path: path.into() });
        }
        if (interior as f64) < 0.25 * area as f64 {
            let percent = 100.0 * (1.0 - interior as f64 / area as f64);
            return Err(DrawingError::NothingToFill { path: path.into(), percent });
        }
        let stroke = (0..w * h).map(|k| if strokes[k] { darkness[k] } else { 0.0 }).collect();
        let fill: Vec<Option<[f32; 3]>> =
            (0..w * h).map(|k| (fills[k] && silhouette[k]).then_some(reflect[k])).collect();
        let chroma = |c: &[f32; 3]| c[0].max(c[1]).max(c[2]) - c[0].min(c[1]).min(c[2]);
        let coloured_px = fill.iter().flatten().filter(|c| chroma(c) >= CHROMA).count();
        let coloured = coloured_px as f64 >= 0.02 * area as f64;
        let dark = darkness.iter().map(|&d| d >= 0.5).collect();
        Ok(Drawing { width: w, height: h, stroke, dark, fill, silhouette, bbox, coloured })
    }

    /// The silhouette's bounds as fractions of the page: height, bottom, centre x.
    pub fn frame(&self) -> Frame {
        let [x0, y0, x1, y1] = self.bbox;
        Frame {
            height: (y1 - y0) as f32 / self.height as f32,
            bottom: y1 as f32 / self.height as f32,
            centre_x: (x0 + x1) as f32 / 2.0 / self.width as f32,
        }
    }

    /// Maps output pixel centres (in a `size`² square) to work pixels; and
    /// the scale, output pixels per work pixel.
    fn mapping(&self, size: u32, place: Placement) -> (impl Fn(f32, f32) -> Option<usize> + '_, f32) {
        let (w, h) = (self.width as f32, self.height as f32);
        let n = size as f32;
        // work = a·out + b per axis.
        let (ax, bx, ay, by) = match place {
            Placement::AsDrawn => (w / n, 0.0, h / n, 0.0),
            Placement::Fit(f) => {
                let [x0, y0, x1, y1] = self.bbox.map(|v| v as f32);
                let mut k = f.height * n / (y1 - y0); // output px per work px
                k = k.min(0.94 * n / (x1 - x0));
                let a = 1.0 / k;
                (a, (x0 + x1) / 2.0 - a * f.centre_x * n, a, y1 - a * f.bottom * n)
            }
        };
        let at = move |ox: f32, oy: f32| {
            let (x, y) = (ax * ox + bx, ay * oy + by);
            (x >= 0.0 && y >= 0.0 && x < w && y < h).then(|| y as usize * self.width + x as usize)
        };
        (at, 1.0 / ax.max(ay))
    }

    /// The lines the prior sees, as solid ink: the strokes, and the rim of
    /// every dark region (a filled tyre or window becomes its outline, so
    /// a drawing without fills and one with them share their lines), all at
    /// least [`STROKE_OUT`] output pixels wide at `scale` (output px per work
    /// px): a fine pen, a pencil and the renderer's lines reach the prior as
    /// the same line.
    fn ink(&self, scale: f32) -> Vec<bool> {
        let (w, h) = (self.width, self.height);
        let band = (STROKE_OUT / scale).round().max(1.0) as usize;
        let core = erode(&self.dark, w, h, band);
        let rims: Vec<bool> = self.dark.iter().zip(&core).map(|(d, c)| *d && !*c).collect();
        let strokes: Vec<bool> = self.stroke.iter().map(|&v| v > 0.0).collect();
        let total = strokes.iter().filter(|&&v| v).count().max(1);
        // The strokes' width, 2r + 1: the largest erosion that keeps a tenth of them.
        let mut r = 0;
        while r < 8 && erode(&strokes, w, h, r + 1).iter().filter(|&&v| v).count() * 10 >= total {
            r += 1;
        }
        let grow = ((STROKE_OUT / scale - (2 * r + 1) as f32) / 2.0).round().max(0.0) as usize;
        let lines = if grow == 0 { strokes } else { dilate(&strokes, w, h, grow) };
        lines.iter().zip(&rims).map(|(l, r)| *l || *r).collect()
    }

    /// What a prior sees: the drawing redrawn at `size`² (drawn at 4× and
    /// area-shrunk), placed by `place`, its inside by `colours`; opaque.
    pub fn input(&self, size: u32, place: Placement, colours: Colours) -> Image {
        let big = size * 4;
        let (at, scale) = self.mapping(big, place);
        let ink = self.ink(scale);
        let mut img = Image::new(big, big);
        for (k, p) in img.data.iter_mut().enumerate() {
            let (ox, oy) = ((k as u32 % big) as f32 + 0.5, (k as u32 / big) as f32 + 0.5);
            let c = match at(ox, oy) {
                None => [1.0; 3],
                Some(i) if ink[i] => [0.0; 3],
                Some(i) if !self.silhouette[i] => [1.0; 3],
                Some(i) => match (self.fill[i], colours) {
                    (Some(c), Colours::Fills) => c,
                    (None, Colours::Fills) => [1.0; 3],
                    (_, Colours::Neutral) => [NEUTRAL; 3],
                },
            };
            *p = [c[0], c[1], c[2], 1.0];
        }
        img.resize_area(size, size)
    }

    /// The silhouette at `size`² as alpha (coverage), its colour the fills'
    /// (premultiplied; black where no fill is) and a second alpha-like map of
    /// where a fill colour is known: `(silhouette, fill)`.
    pub fn targets(&self, size: u32, place: Placement) -> (Image, Image) {
        let big = size * 4;
        let (at, _) = self.mapping(big, place);
        let (mut sil, mut fill) = (Image::new(big, big), Image::new(big, big));
        for k in 0..(big * big) as usize {
            let (ox, oy) = ((k as u32 % big) as f32 + 0.5, (k as u32 / big) as f32 + 0.5);
            if let Some(i) = at(ox, oy).filter(|&i| self.silhouette[i]) {
                sil.data[k] = [0.0, 0.0, 0.0, 1.0];
                if let Some(c) = self.fill[i].filter(|_| self.stroke[i] == 0.0) {
                    fill.data[k] = [c[0], c[1], c[2], 1.0];
                }
            }
        }
        (sil.resize_area(size, size), fill.resize_area(size, size))
    }
}

#[cfg(test)]
#[path = "drawing_tests.rs"]
mod tests;

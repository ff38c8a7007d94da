//! Finding the object in a photo whatever its background: GrabCut (Rother,
//! Kolmogorov & Blake, SIGGRAPH 2004), a classical method with no learned
//! model. The object and the background each get a colour mixture
//! ([`gmm`]); a graph cut ([`maxflow`]) labels every pixel by minimising
//!
//! E = Σ_p −log p(c_p | label_p) + γ Σ_{p~q} [label_p ≠ label_q] e^{−β‖c_p − c_q‖²} / dist(p, q),
//!
//! with β = 1 / (2⟨‖c_p − c_q‖²⟩) over neighbours (8-connected) and γ = 25
//! (ours: half the paper's 50, which on our composite test merged a car
//! into stripes of its own colours; γ = 25 scores mean/worst mask IoU
//! 0.944/0.900 there, and 0.947/0.905 and 0.946/0.853 on two other seed
//! sets of 20, against 0.903/0.206, 0.947/0.894 and 0.943/0.852 at 50); the
//! mixtures are re-fitted to the labels and the cut redone, five times. The seed is a box the object lies in (outside it is
//! background for certain) or, without one, the image's border band.
//! The photo is segmented at most 160 px a side (ours, for speed), the mask
//! scaled back up, and only its large connected parts kept, holes filled.

pub mod gmm;
pub mod maxflow;

use geometry::image::Image;
use glam::Vec3;
use gmm::Gmm;
use maxflow::Graph;

/// Where the background is known to be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Seed {
    /// The image's border band (3 % of its shorter side, at least 2 px).
    Border,
    /// Outside this box `[x0, x1) × [y0, y1)` in image pixels.
    Box { x0: u32, y0: u32, x1: u32, y1: u32 },
}

/// GrabCut's settings.
#[derive(Clone, Debug)]
pub struct SegmentConfig {
    pub iterations: usize,
    pub components: usize,
    pub gamma: f32,
    /// Longest side the cut runs at.
    pub work_size: u32,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        SegmentConfig { iterations: 5, components: 5, gamma: 25.0, work_size: 160 }
    }
}

/// Why no mask came out.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum SegmentError {
    #[error("the box {0:?} is not inside the {1}×{2} image (x0 < x1 ≤ width, y0 < y1 ≤ height)")]
    BadBox([u32; 4], u32, u32),
    #[error("no object found: every pixel looks like the background")]
    NoObject,
    #[error("the object touches the border on all four sides, so nothing shows the background: give --box or --mask")]
    TouchesAllSides,
}

/// The object's pixels (row-major, at `img`'s resolution).
pub fn segment(img: &Image, seed: Seed, cfg: &SegmentConfig) -> Result<Vec<bool>, SegmentError> {
    let (w, h) = (img.width, img.height);
    if let Seed::Box { x0, y0, x1, y1 } = seed {
        if !(x0 < x1 && y0 < y1 && x1 <= w && y1 <= h) {
            return Err(SegmentError::BadBox([x0, y0, x1, y1], w, h));
        }
    }
    let scale = (cfg.work_size as f32 / w.max(h) as f32).min(1.0);
    let (ww, wh) = (((w as f32 * scale).round() as u32).max(4), ((h as f32 * scale).round() as u32).max(4));
    let work = if (ww, wh) == (w, h) { img.clone() } else { img.resize_area(ww, wh) };
    let colours: Vec<Vec3> = work.data.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
    let known_bg = background_seed(seed, (w, h), (ww, wh));
    let mut fg: Vec<bool> = known_bg.iter().map(|b| !b).collect();
    for _ in 0..cfg.iterations {
        let pick =
            |want: bool| colours.iter().zip(&fg).filter(|(_, &f)| f == want).map(|(c, _)| *c).collect::<Vec<_>>();
        let (fg_colours, bg_colours) = (pick(true), pick(false));
        if fg_colours.is_empty() || bg_colours.is_empty() {
            break;
        }
        let (fg_model, bg_model) = (Gmm::fit(&fg_colours, cfg.components), Gmm::fit(&bg_colours, cfg.components));
        fg = cut(&colours, (ww as usize, wh as usize), &known_bg, &fg_model, &bg_model, cfg.gamma);
    }
    let fg = fill_holes(&largest_component(&fg, ww as usize, wh as usize), ww as usize, wh as usize);
    if fg.iter().filter(|&&f| f).count() < 4 {
        return Err(SegmentError::NoObject);
    }
    if touches_all_sides(&fg, ww as usize, wh as usize) && seed == Seed::Border {
        return Err(SegmentError::TouchesAllSides);
    }
    // Back to the photo's resolution (each pixel takes its work pixel's label).
    Ok((0..(w * h) as usize)
        .map(|k| {
            let (x, y) = ((k as u32 % w) as f32, (k as u32 / w) as f32);
            let (wx, wy) = (((x + 0.5) * ww as f32 / w as f32) as usize, ((y + 0.5) * wh as f32 / h as f32) as usize);
            fg[wy.min(wh as usize - 1) * ww as usize + wx.min(ww as usize - 1)]
        })
        .collect())
}

/// The work image's pixels that are background for certain.
fn background_seed(seed: Seed, (w, h): (u32, u32), (ww, wh): (u32, u32)) -> Vec<bool> {
    let (sx, sy) = (ww as f32 / w as f32, wh as f32 / h as f32);
    let band = ((0.03 * ww.min(wh) as f32).round() as u32).max(2);
    (0..(ww * wh))
        .map(|k| {
            let (x, y) = (k % ww, k / ww);
            match seed {
                Seed::Border => x < band || y < band || x >= ww - band || y >= wh - band,
                Seed::Box { x0, y0, x1, y1 } => {
                    let (fx, fy) = ((x as f32 + 0.5) / sx, (y as f32 + 0.5) / sy);
                    fx < x0 as f32 || fy < y0 as f32 || fx >= x1 as f32 || fy >= y1 as f32
                }
            }
        })
        .collect()
}

/// One graph cut: the object's side of the minimum cut.
fn cut(colours: &[Vec3], (w, h): (usize, usize), known_bg: &[bool], fg: &Gmm, bg: &Gmm, gamma: f32) -> Vec<bool> {
    let n = w * h;
    let (s, t) = (n, n + 1);
    let neighbours: [(isize, isize, f32); 4] =
        [(1, 0, 1.0), (0, 1, 1.0), (1, 1, 0.5f32.sqrt()), (-1, 1, 0.5f32.sqrt())];
    let pairs = |f: &mut dyn FnMut(usize, usize, f32)| {
        for y in 0..h {
            for x in 0..w {
                for &(dx, dy, inv_dist) in &neighbours {
                    let (nx, ny) = (x as isize + dx, y as isize + dy);
                    if nx >= 0 && (nx as usize) < w && (ny as usize) < h {
                        f(y * w + x, ny as usize * w + nx as usize, inv_dist);
                    }
                }
            }
        }
    };
    let (mut sum, mut count) = (0.0f64, 0usize);
    pairs(&mut |p, q, _| {
        sum += colours[p].distance_squared(colours[q]) as f64;
        count += 1;
    });
    let beta = if sum > 0.0 { (count as f64 / (2.0 * sum)) as f32 } else { 0.0 };
    let mut g = Graph::new(n + 2);
    // A known-background pixel can never be the object: more than all its smoothness edges.
    let certain = 1.0 + 8.0 * gamma;
    for p in 0..n {
        if known_bg[p] {
            g.add_edge(p, t, certain, 0.0);
            continue;
        }
        // Cutting s→p labels p background; cutting p→t labels it the object.
        let (cost_bg, cost_fg) = (-bg.log_density(colours[p]), -fg.log_density(colours[p]));
        let m = cost_bg.min(cost_fg);
        g.add_edge(s, p, cost_bg - m, 0.0);
        g.add_edge(p, t, cost_fg - m, 0.0);
    }
    pairs(&mut |p, q, inv_dist| {
        let v = gamma * inv_dist * (-beta * colours[p].distance_squared(colours[q])).exp();
        g.add_edge(p, q, v, v);
    });
    g.max_flow(s, t);
    let side = g.source_side(s);
    (0..n).map(|p| side[p]).collect()
}

/// Labels of the 4-connected components of `mask`'s `want` pixels.
fn components(mask: &[bool], w: usize, h: usize, want: bool) -> Vec<Vec<usize>> {
    let mut seen = vec![false; mask.len()];
    let mut out = Vec::new();
    for start in 0..mask.len() {
        if mask[start] != want || seen[start] {
            continue;
        }
        let (mut part, mut stack) = (Vec::new(), vec![start]);
        seen[start] = true;
        while let Some(p) = stack.pop() {
            part.push(p);
            let (x, y) = (p % w, p / w);
            let mut visit = |q: usize| {
                if mask[q] == want && !seen[q] {
                    seen[q] = true;
                    stack.push(q);
                }
            };
            if x > 0 {
                visit(p - 1);
            }
            if x + 1 < w {
                visit(p + 1);
            }
            if y > 0 {
                visit(p - w);
            }
            if y + 1 < h {
                visit(p + w);
            }
        }
        out.push(part);
    }
    out
}

/// The object's large connected parts: the largest, and any at least a
/// fifth of its size (a car cut in two by a stripe of the background's
/// colour keeps both halves; specks go).
fn largest_component(mask: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut out = vec![false; mask.len()];
    let parts = components(mask, w, h, true);
    let big = parts.iter().map(Vec::len).max().unwrap_or(0);
    for part in parts.into_iter().filter(|p| 5 * p.len() >= big) {
        part.into_iter().for_each(|p| out[p] = true);
    }
    out
}

/// Background parts that do not reach the border are holes: filled.
fn fill_holes(mask: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut out = mask.to_vec();
    for part in components(mask, w, h, false) {
        let on_border = part.iter().any(|&p| p % w == 0 || p % w == w - 1 || p / w == 0 || p / w == h - 1);
        if !on_border {
            part.into_iter().for_each(|p| out[p] = true);
        }
    }
    out
}

fn touches_all_sides(mask: &[bool], w: usize, h: usize) -> bool {
    let any = |f: &dyn Fn(usize) -> usize, len: usize| (0..len).any(|i| mask[f(i)]);
    any(&|x| x, w) && any(&|x| (h - 1) * w + x, w) && any(&|y| y * w, h) && any(&|y| y * w + w - 1, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A blue disc with a red patch, on stripes of that red and a pale yellow.
    #[test]
    fn a_disc_on_stripes_of_its_own_colour_is_found() {
        let (w, h) = (96u32, 72u32);
        let mut img = Image::new(w, h);
        let mut truth = Vec::new();
        for (k, p) in img.data.iter_mut().enumerate() {
            let (x, y) = ((k as u32 % w) as f32, (k as u32 / w) as f32);
            let inside = (x - 50.0).powi(2) + (y - 36.0).powi(2) < 20.0f32.powi(2);
            truth.push(inside);
            let stripe = ((x / 6.0) as u32).is_multiple_of(2);
            let band = (30.0..38.0).contains(&y) && (40.0..60.0).contains(&x);
            *p = match (inside, band, stripe) {
                (true, true, _) => [0.8, 0.1, 0.1, 1.0],
                (true, false, _) => [0.1, 0.1, 0.7, 1.0],
                (false, _, true) => [0.8, 0.1, 0.1, 1.0],
                (false, _, false) => [0.9, 0.9, 0.6, 1.0],
            };
        }
        let mask = segment(&img, Seed::Border, &SegmentConfig::default()).unwrap();
        let inter = mask.iter().zip(&truth).filter(|(a, b)| **a && **b).count();
        let union = mask.iter().zip(&truth).filter(|(a, b)| **a || **b).count();
        let iou = inter as f64 / union as f64;
        assert!(iou > 0.9, "IoU {iou:.3}");
    }

    #[test]
    fn a_plain_image_has_no_object_and_a_bad_box_is_refused() {
        let img = Image::new(40, 30);
        assert_eq!(segment(&img, Seed::Border, &SegmentConfig::default()), Err(SegmentError::NoObject));
        let b = Seed::Box { x0: 10, y0: 5, x1: 50, y1: 20 };
        assert!(matches!(segment(&img, b, &SegmentConfig::default()), Err(SegmentError::BadBox(..))));
    }
}

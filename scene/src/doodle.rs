//! Quick car drawings that our renderer did not make: a body
//! polygon with a cabin, circles for wheels, a window, at random
//! proportions and stroke widths, drawn with `imageproc` on white or
//! paper-coloured pages, optionally with colour fills and uneven light.
//! They test that a sketch prior reads drawings, not our renderer's style.

use geometry::image::Image;
use imageproc::drawing::{draw_filled_circle_mut, draw_polygon_mut};
use imageproc::point::Point;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What a doodle looks like; everything is drawn from `seed`.
#[derive(Clone, Debug, PartialEq)]
pub struct Doodle {
    pub width: u32,
    pub height: u32,
    pub stroke_px: f32,
    pub paper: [u8; 3],
    /// The body's fill colour, when coloured.
    pub fill: Option<[u8; 3]>,
    /// How much the light falls off across the page (0: even).
    pub shade: f32,
    /// Body length over body height (lower body plus cabin).
    pub aspect: f32,
}

impl Doodle {
    /// A random doodle's look from `seed`.
    pub fn random(seed: u64) -> Doodle {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x646f_6f64);
        let papers = [[255, 255, 255], [246, 240, 226], [238, 236, 230]];
        let fills = [[200, 40, 40], [40, 90, 190], [240, 200, 40], [60, 150, 80]];
        Doodle {
            width: rng.gen_range(280..720),
            height: rng.gen_range(220..520),
            stroke_px: rng.gen_range(1.5f32..7.0),
            paper: papers[rng.gen_range(0..papers.len())],
            fill: rng.gen_bool(0.5).then(|| fills[rng.gen_range(0..fills.len())]),
            shade: if rng.gen_bool(0.4) { rng.gen_range(0.1f32..0.4) } else { 0.0 },
            aspect: rng.gen_range(2.0f32..3.6),
        }
    }

    /// Draws it (the shapes' proportions drawn from `seed` too).
    pub fn draw(&self, seed: u64) -> Image {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6361_7273);
        let (w, h) = (self.width as f32, self.height as f32);
        let mut page = image::RgbImage::from_pixel(self.width, self.height, image::Rgb(self.paper));
        // The car: length a fraction of the page, height by the aspect.
        let length = (rng.gen_range(0.55f32..0.85) * w).min(0.8 * h * self.aspect);
        let body_h = length / self.aspect;
        let (x0, bottom) = ((w - length) / 2.0 + rng.gen_range(-0.05..0.05) * w, h * rng.gen_range(0.6f32..0.75));
        let x1 = x0 + length;
        let lower = body_h * rng.gen_range(0.45f32..0.6);
        let belt = bottom - lower;
        let roof = bottom - body_h;
        let (c0, c1) = (x0 + length * rng.gen_range(0.15f32..0.3), x1 - length * rng.gen_range(0.15f32..0.35));
        let (r0, r1) = (c0 + length * rng.gen_range(0.08f32..0.15), c1 - length * rng.gen_range(0.05f32..0.12));
        let body = [
            (x0, bottom),
            (x0, belt + 0.15 * lower),
            (c0, belt),
            (r0, roof),
            (r1, roof),
            (c1, belt),
            (x1, belt + 0.1 * lower),
            (x1, bottom),
        ];
        if let Some(fill) = self.fill {
            let pts: Vec<Point<i32>> = body.iter().map(|&(x, y)| Point::new(x as i32, y as i32)).collect();
            draw_polygon_mut(&mut page, &pts, image::Rgb(fill));
        }
        let ink = image::Rgb([20, 20, 25]);
        let t = self.stroke_px;
        polyline(&mut page, &body, true, t, ink);
        // A window inside the cabin.
        let inset = 0.25 * (belt - roof);
        let window = [
            (c0 + inset * 1.2, belt - inset * 0.4),
            (r0 + inset * 0.5, roof + inset),
            (r1 - inset * 0.5, roof + inset),
            (c1 - inset * 1.2, belt - inset * 0.4),
        ];
        polyline(&mut page, &window, true, t, ink);
        // Wheels on the bottom line, as circles.
        let radius = length * rng.gen_range(0.08f32..0.13);
        for cx in [x0 + length * rng.gen_range(0.16f32..0.24), x1 - length * rng.gen_range(0.16f32..0.24)] {
            draw_filled_circle_mut(&mut page, (cx as i32, bottom as i32), radius as i32, image::Rgb(self.paper));
            circle(&mut page, (cx, bottom), radius, t, ink);
            circle(&mut page, (cx, bottom), radius * 0.35, t, ink);
        }
        let mut img = Image::new(self.width, self.height);
        for (k, p) in page.pixels().enumerate() {
            let light = 1.0 - self.shade * (k as u32 % self.width) as f32 / w;
            let [r, g, b] = p.0.map(|v| (v as f32 / 255.0 * light).clamp(0.0, 1.0));
            img.data[k] = [r, g, b, 1.0];
        }
        img
    }
}

/// A stroke `t` wide along the points (closed: back to the first), as
/// discs stamped every half pixel.
fn polyline(page: &mut image::RgbImage, pts: &[(f32, f32)], closed: bool, t: f32, ink: image::Rgb<u8>) {
    let n = if closed { pts.len() } else { pts.len() - 1 };
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
        let steps = ((b.0 - a.0).hypot(b.1 - a.1) * 2.0).ceil().max(1.0) as usize;
        for s in 0..=steps {
            let f = s as f32 / steps as f32;
            stamp(page, (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)), t, ink);
        }
    }
}

fn circle(page: &mut image::RgbImage, c: (f32, f32), r: f32, t: f32, ink: image::Rgb<u8>) {
    let steps = (std::f32::consts::TAU * r * 2.0).ceil().max(8.0) as usize;
    for s in 0..steps {
        let a = std::f32::consts::TAU * s as f32 / steps as f32;
        stamp(page, (c.0 + r * a.cos(), c.1 + r * a.sin()), t, ink);
    }
}

fn stamp(page: &mut image::RgbImage, p: (f32, f32), t: f32, ink: image::Rgb<u8>) {
    draw_filled_circle_mut(page, (p.0.round() as i32, p.1.round() as i32), (t / 2.0).round().max(0.0) as i32, ink);
}

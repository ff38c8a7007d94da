//! Automatic segmentation (`svrf::input::segment`, GrabCut from the border) on
//! photo-like composites: our procedural cars and the Kenney GLB cars of
//! `../shared/data/real`, rendered at seeded random angles, scales and
//! positions, pasted onto noise, gradients, stripes, sky-and-road bands and
//! backgrounds in the car's own colours. The mask must match the render's
//! alpha: mean IoU ≥ 0.9 and worst ≥ 0.8 over 20 composites.

use geometry::camera::Camera;
use geometry::image::Image;
use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scene::config::SceneConfig;
use scene::import::{load_mesh, Front};
use scene::procedural;
use scene::render::{render, PreparedMesh};
use std::path::Path;
use svrf::input::segment::{segment, Seed, SegmentConfig};

const KENNEY: [&str; 4] = ["vehicle-truck-green", "vehicle-truck-purple", "vehicle-truck-red", "vehicle-truck-yellow"];

/// The car's render at `size` px (colour premultiplied over black, alpha = coverage).
fn car_render(k: usize, rng: &mut ChaCha8Rng, size: u32) -> Image {
    let mesh = if k % 4 == 3 {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/real/kenney_racing_vehicles");
        load_mesh(&dir.join(format!("{}.glb", KENNEY[(k / 4) % 4])), Front::PlusZ).unwrap().mesh
    } else {
        procedural::car(7, k).1
    };
    let scene = PreparedMesh::new(mesh).unwrap();
    let camera = Camera::on_ring(rng.gen_range(0.0..360.0), rng.gen_range(0.0..25.0), 3.0, 22.0, size, size);
    render(&scene, &camera, &SceneConfig::mirror_symmetric()).image
}

fn mix(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    a + (b - a) * t
}

/// Background `kind` at pixel (x, y) of a w×h photo; `paint` is the car's mean colour.
fn background(kind: usize, w: u32, h: u32, paint: Vec3, rng: &mut ChaCha8Rng) -> Vec<Vec3> {
    let colour = |rng: &mut ChaCha8Rng| Vec3::new(rng.gen(), rng.gen(), rng.gen());
    let (c0, c1) = (colour(rng), colour(rng));
    let period = rng.gen_range(6.0..20.0f32);
    let angle = rng.gen_range(0.0..std::f32::consts::PI);
    let horizon = rng.gen_range(0.45..0.7) * h as f32;
    let mut noise = ChaCha8Rng::seed_from_u64(rng.gen());
    (0..w * h)
        .map(|k| {
            let (x, y) = ((k % w) as f32, (k / w) as f32);
            match kind {
                // Grain around a random colour.
                0 => (c0 + Vec3::new(noise.gen(), noise.gen(), noise.gen()) * 0.3 - 0.15).clamp(Vec3::ZERO, Vec3::ONE),
                // A linear gradient.
                1 => mix(c0, c1, x / w as f32 * 0.7 + y / h as f32 * 0.3),
                // Stripes at a random angle.
                2 => {
                    let u = x * angle.cos() + y * angle.sin();
                    if (u / period).rem_euclid(2.0) < 1.0 {
                        c0
                    } else {
                        c1
                    }
                }
                // Sky above, road below.
                3 => {
                    if y < horizon {
                        mix(Vec3::new(0.45, 0.65, 0.95), Vec3::new(0.85, 0.9, 1.0), y / horizon)
                    } else {
                        Vec3::splat(0.3 + 0.1 * (x / w as f32)) + Vec3::splat(noise.gen_range(-0.03..0.03))
                    }
                }
                // The car's own colour, in stripes with another.
                _ => {
                    let u = x * angle.cos() + y * angle.sin();
                    if (u / period).rem_euclid(2.0) < 1.0 {
                        paint
                    } else {
                        c1
                    }
                }
            }
        })
        .collect()
}

/// A composite photo and its true mask.
fn composite(k: usize) -> (Image, Vec<bool>) {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + k as u64);
    let (w, h) = (160u32, 120u32);
    let size = rng.gen_range(70..112u32);
    let car = car_render(k, &mut rng, size);
    let covered: Vec<_> = car.data.iter().filter(|p| p[3] > 0.5).collect();
    let paint = covered.iter().map(|p| Vec3::new(p[0], p[1], p[2])).sum::<Vec3>() / covered.len().max(1) as f32;
    let bg = background(k % 5, w, h, paint, &mut rng);
    // Anywhere with the car's own square at least 4 px from every edge.
    let (ox, oy) = (rng.gen_range(4..w - size - 3), rng.gen_range(4..h - size.min(h - 8) - 3));
    let mut img = Image::new(w, h);
    let mut truth = vec![false; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let mut c = bg[i];
            if (ox..ox + size).contains(&x) && (oy..oy + size).contains(&y) {
                let p = car.at(x - ox, y - oy);
                c = Vec3::new(p[0], p[1], p[2]) + c * (1.0 - p[3]);
                truth[i] = p[3] > 0.5;
            }
            img.data[i] = [c.x, c.y, c.z, 1.0];
        }
    }
    (img, truth)
}

#[test]
fn grabcut_finds_cars_on_photo_like_backgrounds() {
    autodiff::set_threads_to_cores();
    let mut ious = Vec::new();
    let dir = std::env::temp_dir().join(format!("svrf-composites-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for k in 0..20 {
        let (img, truth) = composite(k);
        let mask =
            segment(&img, Seed::Border, &SegmentConfig::default()).unwrap_or_else(|e| panic!("composite {k}: {e}"));
        let inter = mask.iter().zip(&truth).filter(|(a, b)| **a && **b).count();
        let union = mask.iter().zip(&truth).filter(|(a, b)| **a || **b).count();
        ious.push(inter as f64 / union.max(1) as f64);
        if std::env::var_os("SVRF_KEEP_COMPOSITES").is_some() {
            img.save_png(&dir.join(format!("c{k:02}.png"))).unwrap();
            let mut m = img.clone();
            m.data.iter_mut().zip(&mask).for_each(|(p, &f)| {
                if !f {
                    *p = [0.0, 0.0, 0.0, 1.0]
                }
            });
            m.save_png(&dir.join(format!("c{k:02}-mask.png"))).unwrap();
        }
    }
    let mean = ious.iter().sum::<f64>() / ious.len() as f64;
    let worst = ious.iter().copied().fold(1.0, f64::min);
    println!("mask IoU per composite: {ious:.3?}; mean {mean:.3}, worst {worst:.3}");
    assert!(mean >= 0.9 && worst >= 0.8, "mean {mean:.3}, worst {worst:.3}: {ious:.3?}");
}

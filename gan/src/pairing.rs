//! What one D step sees: the (view, condition, pose) triples judged real,
//! and those judged fake, under each [`Pairing`].
//!
//! The fix for D's condition shortcut is matching-aware pairing (GAN-CLS,
//! Reed et al. 2016, "Generative adversarial text to image synthesis"):
//! a real pair is a view *with its own car's* canonical view, a mismatched
//! pair (a train car's view with another car's canonical view) is a
//! negative beside the generated views, and every canonical view, the
//! target's included, also appears paired with itself as a real. So each
//! condition image is seen on both sides, and D has to judge whether the
//! view fits its condition, not which condition it is. The D loss is then
//! GAN-CLS's: `softplus(−z_real) + ½ softplus(z_fake) + ½ softplus(z_mismatch)`.

use crate::config::Pairing;
use crate::reals::RealView;
use geometry::image::Image;
use ndarray::ArrayD;
use rand::Rng;

/// A stack of (view, condition, pose) triples.
#[derive(Clone, Debug)]
pub struct Triples {
    pub views: ArrayD<f32>,
    pub conditions: ArrayD<f32>,
    pub thetas: Vec<f32>,
}

impl Triples {
    pub fn len(&self) -> usize {
        self.thetas.len()
    }
    pub fn is_empty(&self) -> bool {
        self.thetas.is_empty()
    }
    fn from_parts(parts: Vec<(ArrayD<f32>, ArrayD<f32>, f32)>) -> Triples {
        let views: Vec<ArrayD<f32>> = parts.iter().map(|p| p.0.clone()).collect();
        let conds: Vec<ArrayD<f32>> = parts.iter().map(|p| p.1.clone()).collect();
        Triples { views: stack(&views), conditions: stack(&conds), thetas: parts.iter().map(|p| p.2).collect() }
    }
}

/// An image as `(1, 3, H, W)` in [−1, 1].
pub fn to_nchw(img: &Image) -> ArrayD<f32> {
    let (w, h) = (img.width as usize, img.height as usize);
    ArrayD::from_shape_fn(vec![1, 3, h, w], |ix| 2.0 * img.data[ix[2] * w + ix[3]][ix[1]] - 1.0)
}

/// Stacks `(1, 3, H, W)` images into `(N, 3, H, W)`.
pub fn stack(images: &[ArrayD<f32>]) -> ArrayD<f32> {
    let views: Vec<_> = images.iter().map(|a| a.view()).collect();
    ndarray::concatenate(ndarray::Axis(0), &views).expect("same shapes")
}

/// The real and negative triples of one D step, beside the pending fakes.
pub struct DBatch {
    pub real: Triples,
    /// Mismatched pairs (matching-aware pairing only).
    pub mismatched: Option<Triples>,
}

/// Draws `b` reals (and, for [`Pairing::Matching`], `b` mismatched pairs)
/// from `reals`. `target` is the target's canonical view `(1, 3, H, W)`.
pub fn draw(pairing: Pairing, b: usize, reals: &[RealView], target: &ArrayD<f32>, rng: &mut impl Rng) -> DBatch {
    match pairing {
        Pairing::OwnCar | Pairing::LiteralEq3 => {
            let picks: Vec<usize> = (0..b).map(|_| rng.gen_range(0..reals.len())).collect();
            let parts = picks
                .iter()
                .map(|&k| {
                    let cond = if pairing == Pairing::OwnCar { to_nchw(&reals[k].canonical) } else { target.clone() };
                    (to_nchw(&reals[k].image), cond, reals[k].theta_deg)
                })
                .collect();
            DBatch { real: Triples::from_parts(parts), mismatched: None }
        }
        Pairing::Matching => matching(b, reals, target, rng),
    }
}

/// Matching-aware pairs. The first real slot is the target's canonical view
/// with itself (its only matched pair), so its condition is on the real
/// side in every step, as it is on the fake side; the others are drawn from
/// the train cars' views and their canonical views with themselves.
fn matching(b: usize, reals: &[RealView], target: &ArrayD<f32>, rng: &mut impl Rng) -> DBatch {
    let cars = reals.iter().map(|r| r.car).max().map_or(0, |m| m + 1);
    let canonical_of: Vec<Option<usize>> = (0..cars).map(|c| reals.iter().position(|r| r.car == c)).collect();
    let mut real = vec![(target.clone(), target.clone(), 0.0)];
    // The pool: every view, plus every car's canonical view once.
    let pool = reals.len() + cars;
    while real.len() < b {
        let k = rng.gen_range(0..pool);
        if k < reals.len() {
            real.push((to_nchw(&reals[k].image), to_nchw(&reals[k].canonical), reals[k].theta_deg));
        } else if let Some(i) = canonical_of[k - reals.len()] {
            let c = to_nchw(&reals[i].canonical);
            real.push((c.clone(), c, 0.0));
        }
    }
    real.truncate(b);
    let mut mismatched = Vec::with_capacity(b);
    while mismatched.len() < b && cars > 1 {
        let k = rng.gen_range(0..reals.len());
        let other = rng.gen_range(0..cars);
        let Some(j) = canonical_of[other].filter(|_| other != reals[k].car) else { continue };
        mismatched.push((to_nchw(&reals[k].image), to_nchw(&reals[j].canonical), reals[k].theta_deg));
    }
    DBatch {
        real: Triples::from_parts(real),
        mismatched: (!mismatched.is_empty()).then(|| Triples::from_parts(mismatched)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::image::Image;
    use rand::SeedableRng;

    fn flat(v: f32) -> Image {
        let mut img = Image::new(4, 4);
        img.data.iter_mut().for_each(|p| *p = [v, v, v, 1.0]);
        img
    }

    /// Under matching-aware pairing every condition image appears among the
    /// reals and among the negatives, and no mismatched pair is matched.
    #[test]
    fn matching_puts_every_condition_on_both_sides() {
        let reals: Vec<RealView> = (0..3)
            .flat_map(|c| {
                (0..2).map(move |v| RealView {
                    image: flat(0.1 * (c * 2 + v) as f32),
                    canonical: flat(0.5 + 0.1 * c as f32),
                    car: c,
                    theta_deg: 40.0 * v as f32,
                })
            })
            .collect();
        let target = to_nchw(&flat(0.95));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        // Back from [−1, 1] to the flat images' values, in hundredths.
        let key =
            |a: &ArrayD<f32>, k: usize| ((a.index_axis(ndarray::Axis(0), k)[[0, 0, 0]] + 1.0) * 50.0).round() as i32;
        let (mut real_conds, mut neg_conds) = (std::collections::HashSet::new(), std::collections::HashSet::new());
        for _ in 0..50 {
            let d = draw(Pairing::Matching, 8, &reals, &target, &mut rng);
            assert_eq!(key(&d.real.views, 0), 95, "the target's self pair leads every real batch");
            for k in 0..d.real.len() {
                real_conds.insert(key(&d.real.conditions, k));
            }
            let m = d.mismatched.expect("three cars give mismatched pairs");
            for k in 0..m.len() {
                let view_car = (key(&m.views, k) / 10) / 2;
                let cond_car = key(&m.conditions, k) / 10 - 5;
                assert_ne!(view_car, cond_car, "a mismatched pair is never the view's own car");
                neg_conds.insert(key(&m.conditions, k));
            }
        }
        // Fakes carry the target's condition (95); the train cars' are 50, 60, 70.
        neg_conds.insert(95);
        assert_eq!(real_conds, [50, 60, 70, 95].into_iter().collect());
        assert_eq!(neg_conds, real_conds);
    }
}

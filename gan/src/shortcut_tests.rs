//! Does D judge views, or only their conditions? "Perfect fakes" — true
//! renders of the target's own car at G's poses, made the way G's fakes are
//! made (one ray per pixel through the 32-px camera), paired with the
//! target's canonical view — take the place of G's views, and D trains on
//! them for a few dozen steps. A D that can still tell them from reals
//! has found a shortcut: nothing in the images is wrong.

use super::*;
use crate::config::{AdvConfig, Pairing};
use crate::discriminator::Norm;
use crate::pairing::to_nchw;
use geometry::rig::Rig;
use nerf::config::Preset;
use scene::dataset::cars::{dataset_scene, render_view};
use scene::procedural::car;
use scene::render::{render, PreparedMesh};

const TARGET: usize = 0;
/// D steps a setting; accuracy is counted over the last half. Every
/// setting separates the fakes within ten steps (docs/experiments/discriminator.md), so 40 steps
/// show the same as 100.
const STEPS: usize = 40;

/// Train cars 1..=6, four views each at the dataset's angles.
fn train_reals() -> Vec<RealView> {
    let rig = Rig::default();
    (1..=6)
        .flat_map(|i| {
            let s = PreparedMesh::new(car(11, i).1).unwrap();
            let view = |a: f32| render_view(&rig, &s, a, &dataset_scene(), String::new()).0.image.unwrap();
            let canonical = view(0.0);
            [35.0, 110.0, 200.0, 290.0].map(|a| RealView {
                image: view(a),
                canonical: canonical.clone(),
                car: i - 1,
                theta_deg: a,
            })
        })
        .collect()
}

/// The target car rendered directly at the 32-px camera, one ray per pixel.
fn perfect_fakes(thetas: &[f32]) -> Vec<Image> {
    let rig = Rig::default();
    let s = PreparedMesh::new(car(11, TARGET).1).unwrap();
    thetas.iter().map(|&a| render(&s, &rig.camera(a), &dataset_scene()).image).collect()
}

/// D's accuracy on perfect fakes (the share judged fake, chance 0.5) over the last half of
/// `steps` D steps, each on a fresh draw of `batch` poses G could render.
fn accuracy_on_perfect_fakes(pairing: Pairing, norm: Norm, joint: bool, steps: usize) -> f32 {
    let mut adv = AdvConfig { batch: 8, pairing, joint_d_batch: joint, ..AdvConfig::default() };
    adv.disc.norm = norm;
    let mut tr = AdversarialTrainer::new(nerf::config::FitConfig::preset(Preset::Fast), adv).unwrap();
    let reals = train_reals();
    let canonical = perfect_fakes(&[0.0]).remove(0);
    tr.prepare_supervised(&canonical).unwrap();
    let pool: Vec<f32> = (0..72).map(|k| 5.0 * k as f32).filter(|&a| a % 180.0 >= 20.0 && a % 180.0 <= 160.0).collect();
    let images = perfect_fakes(&pool);
    let cond = tr.supervised.as_ref().unwrap().condition.clone();
    let (mut judged_fake, mut seen) = (0usize, 0usize);
    for step in 0..steps {
        let picks: Vec<usize> = (0..8).map(|_| tr.rng.gen_range(0..pool.len())).collect();
        let fakes = Triples {
            views: stack(&picks.iter().map(|&k| to_nchw(&images[k])).collect::<Vec<_>>()),
            conditions: stack(&vec![cond.clone(); picks.len()]),
            thetas: picks.iter().map(|&k| pool[k]).collect(),
        };
        let s = tr.d_step(&fakes, &reals).unwrap();
        if step >= steps / 2 {
            judged_fake += s.fakes_judged_fake;
            seen += picks.len();
        }
    }
    judged_fake as f32 / seen as f32
}

/// The finding (docs/experiments/discriminator.md): with every fake showing one
/// car, D separates perfect fakes from reals within ten steps under every
/// pairing and normalisation: the old own-car pairing (by the condition
/// alone), matching-aware pairing in one batch-norm batch, instance norm,
/// and eq. (3) read literally (where the condition carries nothing, by the
/// car's look). Removing the condition shortcut does not remove the
/// single-car one; a fake side with many cars (the prior) does, as
/// `prior/across_cars_shortcut_tests.rs` shows on the CS236 D step. This test
/// fails the day a D setting stays near chance here.
#[test]
fn every_pairing_separates_perfect_fakes_of_a_single_car() {
    autodiff::set_threads_to_cores();
    let mut rows = Vec::new();
    for (name, pairing, norm, joint) in [
        ("own-car pairing, separate batches", Pairing::OwnCar, Norm::Batch, false),
        ("matching-aware, one batch-norm batch", Pairing::Matching, Norm::Batch, true),
        ("matching-aware, instance norm", Pairing::Matching, Norm::Instance, false),
        ("literal eq. (3), one batch", Pairing::LiteralEq3, Norm::Batch, true),
    ] {
        let acc = accuracy_on_perfect_fakes(pairing, norm, joint, STEPS);
        eprintln!("{name}: accuracy on perfect fakes {acc:.3}");
        rows.push(format!("{{\"setting\": \"{name}\", \"accuracy_on_perfect_fakes\": {acc}}}"));
        assert!(acc >= 0.9, "{name}: D stays near chance ({acc}): the single-car shortcut is gone; update docs/experiments/discriminator.md");
    }
    if let Some(path) = std::env::var_os("SVRF_SHORTCUT_RESULT") {
        std::fs::write(path, format!("[\n  {}\n]\n", rows.join(",\n  "))).unwrap();
    }
}

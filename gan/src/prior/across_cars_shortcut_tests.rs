//! The shortcut test where the fake side spans many cars, as it does when
//! the generator is a prior (the CS236 variant, Sec. 2.10). "Perfect
//! fakes" — true renders of each batch car at G's poses, made the way
//! [`generate_view`] makes G's views (one ray per pixel through the 32-px
//! camera, over black) — take the place of G's views, and the shipping D
//! step ([`AcrossCars::d_step_with`]) trains on them. Nothing in them is wrong,
//! so a D that can still tell them from the reals has found a shortcut.
//!
//! With each perfect fake paired with its own car's canonical view
//! (matching-aware pairing), D must stay near chance. Paired the old way,
//! with one car's canonical view that no real pair carries, D must find
//! the condition shortcut: so the test can fail.
//!
//! Why not one car (`gan/src/train.rs`'s shortcut test)? There every fake
//! shows the target car, and the only real pair with the target's condition
//! is its canonical view with itself. The two sides then have disjoint
//! support — no real pair is a non-canonical view of the target — so a D
//! that can memorise one car separates them whatever the pairing.

use super::*;
use nerf::prior::data::{PriorData, Subset};
use scene::config::SceneConfig;
use scene::dataset::cars::{dataset_scene, generate, render_view, DatasetConfig};
use scene::procedural::car;
use scene::render::{render, PreparedMesh};

const SEED: u64 = 23;
const CARS: usize = 24;
const BATCH: usize = 8;
const STEPS: usize = 100;
/// D's calls are counted over this many final steps.
const LAST: usize = 50;

/// The train cars (24 procedural cars × 6 random ring views, 32 px), their
/// meshes in `PriorData` order, and the held-out car's canonical view
/// `(1, 3, H, W)`: a condition no real pair carries.
struct Cars {
    data: PriorData,
    meshes: Vec<PreparedMesh>,
    unseen: ArrayD<f32>,
}

fn cars() -> Cars {
    let dir = std::env::temp_dir().join(format!("svrf-cs236-shortcut-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = DatasetConfig { cars: CARS, views: 6, held_out: 1, seed: SEED, ..DatasetConfig::default() };
    let split = generate(&dir, &cfg, |_, _| {}).unwrap().split.unwrap();
    let data = PriorData::train_cars(&dir, Subset::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let mesh_of = |name: &str| {
        let k = (0..=CARS).find(|&k| car(SEED, k).1.name == name).expect("a procedural car");
        PreparedMesh::new(car(SEED, k).1).unwrap()
    };
    let meshes = data.cars.iter().map(|c| mesh_of(&c.name)).collect();
    let view = render_view(&data.rig, &mesh_of(&split.held_out[0]), 0.0, &dataset_scene(), String::new()).0;
    let unseen = to_nchw(&view.image.expect("rendered").over([0.0; 3]));
    Cars { data, meshes, unseen }
}

/// Where the perfect fakes are posed, and how they are paired.
#[derive(Clone, Copy, Debug)]
struct Setting {
    /// Each fake at the ring angle of one of its car's real views (otherwise
    /// anywhere on the ring away from 0° and 180°, as [`AcrossCars::pose`] draws).
    at_real_poses: bool,
    /// Each fake with the held-out car's canonical view (otherwise its own car's).
    old_pairing: bool,
    /// Rays per pixel along each side (1 is how G renders).
    supersample: u32,
}

/// The true render of `mesh` at ring angle `theta`, as G's views are made.
fn perfect_fake(mesh: &PreparedMesh, rig: &Rig, theta: f32, supersample: u32) -> ArrayD<f32> {
    let scene = SceneConfig { supersample, ..dataset_scene() };
    to_nchw(&render(mesh, &rig.camera(theta), &scene).image.over([0.0; 3]))
}

/// Over the last [`LAST`] of [`STEPS`] D steps: the share of perfect fakes
/// judged fake, and the balanced accuracy (its mean with the share of real
/// pairs judged real, so a D that calls everything real scores 0.5).
fn accuracy_on_perfect_fakes(c: &Cars, s: Setting) -> (f32, f32) {
    let mut cs = AcrossCars::new(AdversarialPrior::default(), &c.data, 0).unwrap();
    let (mut fakes_right, mut reals_right) = (0, 0);
    for step in 0..STEPS {
        let batch = rand::seq::index::sample(&mut cs.rng, c.meshes.len(), BATCH).into_vec();
        let thetas: Vec<f32> = batch
            .iter()
            .map(|&i| match s.at_real_poses {
                true => cs.cars[i].views[cs.rng.gen_range(0..cs.cars[i].views.len())].1,
                false => cs.pose(),
            })
            .collect();
        let views: Vec<_> =
            batch.iter().zip(&thetas).map(|(&i, &t)| perfect_fake(&c.meshes[i], &cs.rig, t, s.supersample)).collect();
        let conds: Vec<_> = match s.old_pairing {
            true => vec![c.unseen.clone(); BATCH],
            false => batch.iter().map(|&i| cs.cars[i].canonical.clone()).collect(),
        };
        cs.d_step_with(&batch, &stack(&views), &conds, &thetas).unwrap();
        if step >= STEPS - LAST {
            fakes_right += cs.last.fakes_judged_fake;
            reals_right += cs.last.reals_judged_real;
        }
    }
    let n = (LAST * BATCH) as f32;
    (fakes_right as f32 / n, (fakes_right + reals_right) as f32 / (2.0 * n))
}

/// The finding (docs/experiments/discriminator.md): with perfect fakes at the
/// poses of the real views, D stays near chance under matching-aware
/// pairing and finds the condition shortcut at once under the old one.
/// `SVRF_SHORTCUT_MANY_RESULT=<file>` also measures fakes anywhere on the
/// ring (with one and 2×2 rays a pixel) and writes every row.
#[test]
fn with_many_cars_on_the_fake_side_matching_aware_pairing_leaves_d_at_chance() {
    autodiff::set_threads_to_cores();
    let c = cars();
    let at_real = Setting { at_real_poses: true, old_pairing: false, supersample: 1 };
    let matching = accuracy_on_perfect_fakes(&c, at_real);
    let old = accuracy_on_perfect_fakes(&c, Setting { old_pairing: true, ..at_real });
    eprintln!("matching-aware: {matching:?}; old pairing (one unseen condition): {old:?}");
    if let Some(path) = std::env::var_os("SVRF_SHORTCUT_MANY_RESULT") {
        let ring = Setting { at_real_poses: false, ..at_real };
        let mut rows = vec![(at_real, matching), (Setting { old_pairing: true, ..at_real }, old)];
        for s in [ring, Setting { supersample: 2, ..ring }] {
            rows.push((s, accuracy_on_perfect_fakes(&c, s)));
        }
        let json: Vec<String> = rows
            .iter()
            .map(|(s, (share, balanced))| {
                format!(
                    "{{\"fakes_at_real_view_poses\": {}, \"old_pairing\": {}, \"rays_per_pixel_side\": {}, \"share_of_perfect_fakes_judged_fake\": {share}, \"balanced_accuracy\": {balanced}}}",
                    s.at_real_poses, s.old_pairing, s.supersample
                )
            })
            .collect();
        std::fs::write(path, format!("[\n  {}\n]\n", json.join(",\n  "))).unwrap();
    }
    assert!(matching.0 <= 0.6 && matching.1 <= 0.6, "matching-aware pairing: D separates perfect fakes {matching:?}");
    assert!(old.0 >= 0.9 && old.1 >= 0.75, "old pairing: D missed the condition shortcut {old:?}");
}

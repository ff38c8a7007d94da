//! The held-out evaluation tells a prior that reads its input from one that
//! draws a template car (`svrf::experiment::heldout`): on a few validation
//! cars the shipped prior must beat `shuffled-input` (itself, given another
//! car's input) by a margin, and the same prior with its encoder zeroed —
//! which renders one car whatever it is shown — must not.

use autodiff::io::TensorFile;
use std::path::{Path, PathBuf};
use svrf::experiment::compare::Method;
use svrf::experiment::heldout::fleet::Fleet;
use svrf::experiment::heldout::sets::{SetConfig, SetKind, SetSplit};
use svrf::experiment::heldout::{run_heldout_on, training_fleet, HeldOutConfig, HeldOutSummary, Pose, PriorPaths};

/// The least novel-IoU margin over `shuffled-input` that counts as reading
/// the input: the target every later prior is held to (ours). On these 4
/// cars the shipped prior's margin is 0.22; a prior that ignores its input
/// has none.
const MARGIN: f64 = 0.10;
const CARS: usize = 4;

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

/// The held-out run of `prior` on the first validation cars into `out`.
fn config(prior: &Path, out: &Path) -> HeldOutConfig {
    let paths = PriorPaths { global: prior.into(), pixel: prior.into(), cs236: prior.into(), default: prior.into() };
    HeldOutConfig {
        set: SetConfig {
            kind: SetKind::Procedural,
            split: SetSplit::Validation,
            cars: Some(CARS),
            seed: 0,
            held_out_kind: scene::procedural::CarKind::Van,
            mesh_list: PathBuf::new(),
            real_data: PathBuf::new(),
        },
        poses: vec![Pose::CANONICAL],
        methods: vec![Method::PriorGlobalFeedforward, Method::ShuffledInput],
        priors: paths,
        finetune: Default::default(),
        out: out.into(),
        command: "test".into(),
    }
}

/// `prior`'s novel IoU over `shuffled-input`'s on the first validation
/// cars; `fleet` is the cars it trained on (both priors here share them).
fn margin(prior: &Path, out: &Path, fleet: &Fleet) -> (f64, HeldOutSummary) {
    let s = run_heldout_on(&config(prior, out), Some(fleet), &mut nerf::run::Silent).unwrap();
    let iou = |m: Method| s.at(0, m).unwrap().mean.novel_iou;
    (iou(Method::PriorGlobalFeedforward) - iou(Method::ShuffledInput), s)
}

#[test]
fn a_prior_that_ignores_its_input_loses_the_margin_over_shuffled_inputs() {
    autodiff::set_threads_to_cores();
    let dir = std::env::temp_dir().join(format!("svrf-heldout-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let shipped = models().join("prior.safetensors");
    let fleet = training_fleet(&config(&shipped, &dir)).unwrap();
    let (reads, s) = margin(&shipped, &dir.join("shipped"), &fleet);
    // The same prior, its encoder zeroed: one latent for every input, one template car.
    let mut file = TensorFile::<f32>::load(&shipped).unwrap();
    for (name, t) in file.tensors.iter_mut() {
        if name.starts_with("param/encoder") {
            t.fill(0.0);
        }
    }
    let lazy = dir.join("lazy.safetensors");
    file.save(&lazy).unwrap();
    let (ignores, l) = margin(&lazy, &dir.join("lazy"), &fleet);
    // A fleet of other cars is refused, never silently used.
    let few = Fleet::procedural(0, &fleet.names[..2], &geometry::rig::Rig::with_out_size(32)).unwrap();
    assert!(run_heldout_on(&config(&shipped, &dir.join("few")), Some(&few), &mut nerf::run::Silent).is_err());
    let iou = |s: &HeldOutSummary| s.at(0, Method::PriorGlobalFeedforward).unwrap().mean.novel_iou;
    println!(
        "margin over shuffled-input: shipped {reads:.3} (IoU {:.3}), zeroed encoder {ignores:.3} (IoU {:.3}); nearest training car IoU {:.3}",
        iou(&s),
        iou(&l),
        s.mean_nearest_train_iou
    );
    assert!(reads >= MARGIN, "the shipped prior reads its input by {reads:.3} < {MARGIN}");
    assert!(ignores.abs() < 1e-9, "a prior that ignores its input scores the same on shuffled inputs ({ignores})");
    assert!(ignores < MARGIN);
    // The set's cars are held out, but close to the training fleet (a car is one of 7 kinds).
    assert!(s.mean_nearest_train_iou > 0.8 && s.mean_nearest_train_iou < 1.0, "{}", s.mean_nearest_train_iou);
    std::fs::remove_dir_all(&dir).unwrap();
}

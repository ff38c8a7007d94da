//! `svrf experiment compare --set …` refuses what it cannot measure
//! honestly, with a named error and before any rendering: a kind the priors
//! trained on, a per-scene method, a missing mesh list, a pose that is not
//! a number.

use crate::common;
use crate::common::{fails, s, svrf};

#[test]
fn the_held_out_sets_refuse_what_they_cannot_measure() {
    let d = common::tmp("heldout-cli", "refuse");
    let out = d.join("out");
    let compare = |extra: &[&str]| {
        let mut args = vec!["experiment", "compare", "--out", s(&out)];
        args.extend_from_slice(extra);
        svrf(&args)
    };
    // Every shipped prior saw every kind, so none of them is held out on vans.
    fails(
        &compare(&["--set", "kinds", "--kind", "van"]),
        "a van; use a prior trained with `svrf dataset --hold-out-kind van`",
    );
    fails(&compare(&["--set", "procedural", "--methods", "pixel"]), "pixel runs only without --set");
    let missing = d.join("nowhere.toml");
    fails(&compare(&["--set", "meshes", "--mesh-list", s(&missing)]), "nowhere.toml");
    fails(&compare(&["--set", "procedural", "--poses", "30:up"]), "\"up\" is not a number");
    fails(&compare(&["--set", "procedural", "--split", "ood"]), "--split ood is for --set meshes");
    std::fs::remove_dir_all(&d).unwrap();
}

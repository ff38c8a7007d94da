//! svrf's cross-crate tests live in `tests/tests/`: the redesign's pins
//! (`pinned_before_redesign.rs`: the same seed gives bit-identical fit and
//! adversarial checkpoints, and a pre-redesign checkpoint still loads,
//! renders and resumes) and a user's run from dataset to metrics
//! (`dataset_fit_render_eval.rs`). Their data: `tests/data/`.

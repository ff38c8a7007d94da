//! The svrf-tests crate's integration tests, one module a file, built as one
//! binary (`--test integration`): each test binary links and optimises the
//! whole library stack again, so one binary a crate compiles far faster
//! than one a file. Run one file's tests with
//! `cargo test --release -p svrf-tests --test integration <file>::`.

mod dataset_fit_render_eval;
mod docs_hard_cases;
mod drawings;
mod export_round_trip;
mod heldout_baselines;
mod peer_disc_fixtures;
mod peer_fields_fixtures;
mod pinned_before_redesign;
mod prior_learns;
mod segment_composites;
mod shipped_priors;
mod sketch_prior_learns;

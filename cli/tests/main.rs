//! The svrf-cli crate's integration tests, one module a file, built as one
//! binary (`--test integration`): each test binary links and optimises the
//! whole library stack again, so one binary a crate compiles far faster
//! than one a file. Run one file's tests with
//! `cargo test --release -p svrf-cli --test integration <file>::`.

mod adversarial_cli;
mod common;
mod dataset_cli;
mod docs_commands;
mod export_cli;
mod fit_cli;
mod gradcheck;
mod heldout_cli;
mod lock_cli;
mod photo_cli;
mod posed_views_cli;
mod prior_cli;
mod sketch_cli;
mod sweep_cli;

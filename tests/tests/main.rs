//! The svrf-tests crate's integration tests, one module a file, built as one
//! binary (`--test integration`): each test binary links and optimises the
//! whole library stack again, so one binary a crate compiles far faster
//! than one a file. Run one file's tests with
//! `cargo test --release -p svrf-tests --test integration <file>::`.

mod dataset_fit_render_eval;
mod docs_hard_cases;
mod drawings;
mod export_round_trip;
mod pinned_before_redesign;
mod prior_learns;
mod readme_ci;
mod readme_dead_rows;
mod readme_demo_rerun;
mod readme_numbers;
mod readme_paper_idle;
mod readme_paper_rowpass;
mod readme_paper_wide;
mod readme_prior;
mod readme_speed;
mod readme_speed_avx2;
mod readme_speed_col2im;
mod readme_speed_fused;
mod readme_speed_packed;
mod readme_speed_packed_avx2;
mod readme_standing;
mod readme_sweep;
mod readme_volume_op;
mod shipped_priors;
mod sketch_prior_learns;

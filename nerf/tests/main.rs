//! The nerf crate's integration tests, one module a file, built as one
//! binary (`--test integration`): each test binary links and optimises the
//! whole library stack again, so one binary a crate compiles far faster
//! than one a file. Run one file's tests with
//! `cargo test --release -p nerf --test integration <file>::`.

mod datasets;
mod fit;
mod hard_cases;
mod peer_fixtures;
mod scenes;
mod segment_composites;

/// Sets the test process up the way `svrf`'s CLI sets up its own
/// (`autodiff::set_threads`): one rayon pool over every core, and glibc
/// keeping freed activation buffers instead of mapping them afresh each
/// step. Measured on `fit::single_view_fit_replicates_the_canonical_view`
/// (Zen 1, 2 cores): 75.8 s → 66.1 s, system time 27.1 s → 11.8 s. The
/// long tests call it first; it changes no result, only where buffers live.
pub(crate) fn compute_process() {
    autodiff::set_threads(std::thread::available_parallelism().map_or(1, |n| n.get()));
}

//! The nerf crate's integration tests, one module a file, built as one
//! binary (`--test integration`): each test binary links and optimises the
//! whole library stack again, so one binary a crate compiles far faster
//! than one a file. Run one file's tests with
//! `cargo test --release -p nerf --test integration <file>::`.

mod fit;
mod hard_cases;

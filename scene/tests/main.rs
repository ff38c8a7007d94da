//! The scene crate's integration tests, one module a file, built as one
//! binary: the renderer's declared effects and the dataset formats.

mod datasets;
mod scenes;

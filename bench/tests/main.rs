//! The bench crate's integration tests, built as one binary: the
//! workloads, started from the peers' exact weights and inputs, reproduce
//! the peers' first losses.

mod disc_fixtures;
mod fields_fixtures;

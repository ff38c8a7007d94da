//! One process-wide choice between the fast kernels and their reference
//! forms (the oracles they are tested against): `gemm_thin` or
//! matrixmultiply alone for thin products, and the f32 positional
//! encoding's f64 doubling recurrence or f32 `sin`/`cos` of every 2ᵏx.
//!
//! The reference forms are the arithmetic the shipped priors were trained
//! with, so their replay test (`tests/tests/shipped_priors.rs`) runs on
//! them; benchmarks time both side by side.

use std::sync::atomic::{AtomicBool, Ordering};

static REFERENCE: AtomicBool = AtomicBool::new(false);

/// Selects the reference kernels (`true`) or the fast ones (the default)
/// for every thread of the process.
pub fn set_reference(on: bool) {
    REFERENCE.store(on, Ordering::Relaxed);
}

/// Whether the reference kernels are selected.
pub fn reference() -> bool {
    REFERENCE.load(Ordering::Relaxed)
}

static NO_PACKED: AtomicBool = AtomicBool::new(false);

/// Leaves the packed path (`gemm_thin::packed_eligible`) out (`false`)
/// or lets it take its products (the default), for every thread: its
/// results are matrixmultiply's bits, so a benchmark can alternate the two
/// step by step in one training run (`gan/examples/packed_step_ab.rs`).
pub fn set_packed(on: bool) {
    NO_PACKED.store(!on, Ordering::Relaxed);
}

/// Whether the packed path may take products.
pub fn packed() -> bool {
    !NO_PACKED.load(Ordering::Relaxed)
}

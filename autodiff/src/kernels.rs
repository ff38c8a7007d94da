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

/// A fast kernel that gives its fallback's bits, so that it can be left
/// out and put back between two steps of one run: a benchmark then
/// alternates the two step by step (`bench/examples/kernel_step_ab.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fast {
    /// Our packed products (`gemm_thin::packed_eligible`); the fallback is
    /// matrixmultiply.
    Packed,
    /// col2im as an AVX-512 gather (`ops::conv`); the fallback is the
    /// scatter-add.
    Col2imGather,
    /// A field's heads inside its trunk's node (`Tape::mlp_heads`, taken by
    /// `nerf::field`); the fallback is a `linear` node a head.
    FusedHeads,
    /// Thin products that finish their sums as they store them (a dense
    /// layer's bias and activation, or its backward mask:
    /// `gemm_thin::sgemm_thin_finished`); the fallback is the product,
    /// then a pass over C.
    FinishedStores,
    /// The backward over only the rows that carry a gradient, in the fused
    /// trunk (`ops/mlp/live.rs`) and in wide `linear` nodes
    /// (`ops/linear_live.rs`); the fallback takes every row.
    DeadRows,
    /// Volume rendering as one op (`Tape::volume_render`, taken by
    /// `nerf::composite`); the fallback is the chain of ops it equals.
    FusedComposite,
    /// A dense layer on a concatenation without forming it
    /// (`Tape::linear_cat`: the NeRF trunk's skip and view layers); the
    /// fallback is `concat`, then `linear`.
    SplitConcat,
    /// The wide backward's row pass: the mask, the bias sums and the
    /// dead-row scan in one pass over ∂z, live rows gathered by copying
    /// whole rows, and mostly-live k blocks of ∂W taken in place
    /// (`ops/linear_live.rs`); the fallback is three passes, ndarray's
    /// `select`, and every k block with a dead row gathered.
    OneRowPass,
}

impl std::str::FromStr for Fast {
    type Err = String;

    /// The names the A/B examples take: `packed`, `col2im`, `heads`, `finish`, `dead`, `composite`, `cat`, `rowpass`.
    fn from_str(name: &str) -> Result<Fast, String> {
        match name {
            "packed" => Ok(Fast::Packed),
            "col2im" => Ok(Fast::Col2imGather),
            "heads" => Ok(Fast::FusedHeads),
            "finish" => Ok(Fast::FinishedStores),
            "dead" => Ok(Fast::DeadRows),
            "composite" => Ok(Fast::FusedComposite),
            "cat" => Ok(Fast::SplitConcat),
            "rowpass" => Ok(Fast::OneRowPass),
            other => {
                Err(format!("unknown kernel {other:?}: packed, col2im, heads, finish, dead, composite, cat, rowpass"))
            }
        }
    }
}

static LEFT_OUT: [AtomicBool; 8] = [const { AtomicBool::new(false) }; 8];

/// Lets `kernel` run where it applies (`true`, the default) or leaves it
/// out (`false`), for every thread of the process.
pub fn set_fast(kernel: Fast, on: bool) {
    LEFT_OUT[kernel as usize].store(!on, Ordering::Relaxed);
}

/// Whether `kernel` may run.
pub fn fast(kernel: Fast) -> bool {
    !LEFT_OUT[kernel as usize].load(Ordering::Relaxed)
}

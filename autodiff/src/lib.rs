//! # autodiff — svrf's own reverse-mode automatic differentiation
//!
//! A tape ([`Tape`]) of `ndarray` arrays, generic over f32 and f64 through
//! one trait ([`Float`]): training runs in f32, gradient checks in f64, and
//! the same code serves both.
//!
//! * [`ops`] — every differentiable op, one family a file, each with its
//!   formula, derivative and tests side by side.
//! * [`params`] — the named parameter store (the core: the tape enters its
//!   parameters as leaves; `nn` re-exports it).
//! * [`nn`] — layers (Linear, MLP with skip, Conv2d, BatchNorm2d,
//!   InstanceNorm2d, LeakyReLU), initialisers and the named parameter store
//!   that saves to safetensors.
//! * [`optim`] — Adam, SGD with momentum, learning-rate schedules.
//! * [`check`] — the public gradient checker and the suite `svrf gradcheck` runs.
//!
//! ```
//! use autodiff::Tape;
//! use ndarray::arr1;
//! let mut t = Tape::<f64>::new();
//! let x = t.leaf(arr1(&[1.0, 2.0]).into_dyn());
//! let y = t.mul(x, x); // y = x²
//! let s = t.sum(y);
//! let g = t.backward(s);
//! assert_eq!(g.get(x).unwrap().as_slice().unwrap(), &[2.0, 4.0]); // 2x
//! ```
//! docs/design/autodiff.md walks through the design with a worked example.

pub mod check;
pub mod float;
pub mod gemm_thin;
pub mod higher;
pub mod io;
pub mod kernels;
pub mod nn;
pub mod ops;
pub mod optim;
pub mod params;
pub mod profile;
pub mod tape;

pub use float::Float;
pub use higher::GraphCtx;
pub use ops::linear::Activation;
pub use tape::{BackwardCtx, Gradients, InputGrads, Tape, Var};

use std::path::PathBuf;

/// Errors the library reports (bad shapes from user data, files).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Shapes that do not fit an op or a layer.
    #[error("{0}")]
    Shape(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is wrong.
    #[error("{path}: {msg}")]
    Format { path: PathBuf, msg: String },
    /// A gradient was asked to be differentiated again through an op that
    /// has no second-order rule ([`Tape::grad`]).
    #[error("op `{0}` has no second-order rule: Tape::grad cannot differentiate through it")]
    NoSecondOrder(&'static str),
}

/// Returns freed heap memory to the OS (glibc `malloc_trim`), so that the
/// next peak-RSS reading measures what is live, not what earlier work left
/// in the allocator's free lists (`set_threads` tells glibc to keep them).
pub fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only returns free pages to the kernel.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// [`set_threads`] with one thread a core: how the `svrf` CLI starts without
/// `--threads`, and how the long tests start, so that glibc keeps their
/// freed buffers too (docs/design/kernels.md, "The heap").
pub fn set_threads_to_cores() {
    set_threads(std::thread::available_parallelism().map_or(1, |n| n.get()));
}

/// Sets up a compute process: `n` rayon worker threads (every parallel
/// loop and gemm runs on this one pool, so nothing oversubscribes the
/// cores), and, on glibc, keeps freed large buffers in the heap instead of
/// returning them to the kernel. Without the latter every training step
/// maps its activations afresh and pays a page fault per 4 KiB page.
/// The trim threshold is −1, which glibc reads as "never trim"
/// (`mallopt(3)`): with `i32::MAX` the `paper` step, which frees a large
/// block at the heap's top, was trimmed once a step and faulted its pages
/// back in. Measured: docs/design/kernels.md, "The heap".
/// Call it once at start-up; later calls change nothing.
pub fn set_threads(n: usize) {
    let _ = rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global();
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator tuning parameters.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, -1);
    }
}

//! # autodiff — svrf's own reverse-mode automatic differentiation
//!
//! A tape ([`Tape`]) of `ndarray` arrays, generic over f32 and f64 through
//! one trait ([`Float`]): training runs in f32, gradient checks in f64, and
//! the same code serves both.
//!
//! * [`ops`] — every differentiable op, one family a file, each with its
//!   formula, derivative and tests side by side.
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
//! docs/autodiff.md walks through the design with a worked example.

pub mod check;
pub mod float;
pub mod io;
pub mod nn;
pub mod ops;
pub mod optim;
pub mod tape;
pub mod workloads;

pub use float::Float;
pub use ops::matmul::Activation;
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
}

/// Configures the worker threads for rayon and for gemm (matrixmultiply
/// reads `MATMUL_NUM_THREADS` once, at its first call). Call it before any
/// computation; later calls change nothing.
pub fn set_threads(n: usize) {
    let n = n.max(1);
    if std::env::var_os("MATMUL_NUM_THREADS").is_none() {
        // SAFETY: called at start-up before worker threads read the environment.
        unsafe { std::env::set_var("MATMUL_NUM_THREADS", n.to_string()) };
    }
    let _ = rayon::ThreadPoolBuilder::new().num_threads(n).build_global();
}

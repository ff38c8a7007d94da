//! The four reference workloads of `../shared/peers/README.md`, exactly as
//! defined there, so our numbers sit beside JAX's and PyTorch's:
//!
//! * W1 `nerf-coarse`: JaxNeRF coarse MLP 8×256 with skip, 1024 rays × 64
//!   samples, compositing, MSE, backward, Adam;
//! * W2 `nerf-tiny`: 4×64, no skip, 32 samples;
//! * W3 `disc`: the conditional discriminator step on 16×6×32×32, with the
//!   gradient w.r.t. the input images;
//! * W4 `sgemm`: 65536×256 · 256×256.
//!
//! Each starts either from the peers' fixtures (`.npy`, the exact weights
//! and inputs) or from our own seeded initialisation of the same shapes.

use autodiff::Error;
use std::path::{Path, PathBuf};

/// Adam learning rate of every workload.
pub const LR: f64 = 5e-4;

/// Where the peers' fixtures live: `$SVRF_PEER_FIXTURES`, else
/// `../shared/peers/fixtures` relative to the workspace root.
pub fn fixtures_dir() -> PathBuf {
    if let Some(p) = std::env::var_os("SVRF_PEER_FIXTURES") {
        return PathBuf::from(p);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/peers/fixtures")
}

/// Locates `name` for `workload`: first in the shared fixtures, then in the
/// regenerated copy `target/peer-fixtures` (written by
/// `scripts/peer-fixtures.sh`, for an older shared folder without `nerf-coarse/xyz.npy`).
pub fn fixture_file(workload: &str, name: &str) -> Result<PathBuf, Error> {
    let regenerated = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/peer-fixtures");
    for dir in [fixtures_dir(), regenerated] {
        let p = dir.join(workload).join(name);
        if p.is_file() {
            return Ok(p);
        }
    }
    Err(Error::Io {
        path: fixtures_dir().join(workload).join(name),
        source: std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "peer fixture missing; run scripts/peer-fixtures.sh to regenerate the fixtures with numpy",
        ),
    })
}

/// The first three losses the peers recorded (`losses.txt`).
pub fn reference_losses(workload: &str) -> Result<Vec<f64>, Error> {
    let p = fixture_file(workload, "losses.txt")?;
    let text = std::fs::read_to_string(&p).map_err(|source| Error::Io { path: p.clone(), source })?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.trim().parse::<f64>().map_err(|e| Error::Format { path: p.clone(), msg: format!("bad loss {l:?}: {e}") })
        })
        .collect()
}

/// W4: `C = A·B`, A 65536×256, B 256×256, f32, into a preallocated C.
pub struct SgemmWorkload {
    pub a: ndarray::Array2<f32>,
    pub b: ndarray::Array2<f32>,
    pub c: ndarray::Array2<f32>,
}

impl SgemmWorkload {
    /// Seeded standard-normal inputs of the W4 shapes.
    pub fn new(m: usize, k: usize, n: usize, seed: u64) -> Self {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut normal = |_| -> f32 { StandardNormal.sample(&mut rng) };
        let a = ndarray::Array2::from_shape_fn((m, k), &mut normal);
        let b = ndarray::Array2::from_shape_fn((k, n), normal);
        SgemmWorkload { a, b, c: ndarray::Array2::zeros((m, n)) }
    }

    /// One product.
    pub fn step(&mut self) {
        autodiff::ops::matmul::gemm(1.0, self.a.view(), self.b.view(), 0.0, &mut self.c.view_mut());
    }

    /// Nominal FLOPs of one product (2mkn).
    pub fn flops(&self) -> f64 {
        2.0 * (self.a.nrows() * self.a.ncols() * self.b.ncols()) as f64
    }
}

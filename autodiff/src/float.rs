//! The one float trait: every kernel is written once and runs in f32
//! (training) and f64 (gradient checks).

use ndarray::{LinalgScalar, ScalarOperand};
use std::fmt::{Debug, Display};
use std::iter::Sum;
use std::ops::{AddAssign, DivAssign, MulAssign, SubAssign};

/// A real scalar the tape can differentiate: `f32` or `f64`.
pub trait Float:
    num_traits::Float
    + num_traits::FromPrimitive
    + LinalgScalar
    + ScalarOperand
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Sum
    + Default
    + Debug
    + Display
    + Send
    + Sync
    + 'static
{
    /// The dtype name used in reports and safetensors files.
    const NAME: &'static str;
    /// safetensors dtype tag.
    const DTYPE: safetensors::Dtype;

    /// `C ← α·A·B + β·C` on raw strided storage (matrixmultiply's
    /// sgemm/dgemm). Strides are in elements and may be any sign-free layout,
    /// which is how transposes cost nothing.
    ///
    /// # Safety
    /// The pointers must address valid `m×k`, `k×n` and `m×n` matrices with
    /// the given strides, and `c` must not alias `a` or `b`.
    #[allow(clippy::too_many_arguments)]
    unsafe fn gemm(
        m: usize,
        k: usize,
        n: usize,
        alpha: Self,
        a: *const Self,
        rsa: isize,
        csa: isize,
        b: *const Self,
        rsb: isize,
        csb: isize,
        beta: Self,
        c: *mut Self,
        rsc: isize,
        csc: isize,
    );

    /// Converts from f64 (constants in formulas).
    fn c(x: f64) -> Self {
        <Self as num_traits::FromPrimitive>::from_f64(x).expect("finite constant")
    }

    /// Converts to f64 (reports, comparisons).
    fn f64(self) -> f64 {
        num_traits::ToPrimitive::to_f64(&self).unwrap_or(f64::NAN)
    }

    /// Reads a little-endian value from safetensors bytes.
    fn from_le_bytes(bytes: &[u8]) -> Self;

    /// Appends the little-endian bytes of the value (safetensors layout).
    fn write_le(self, out: &mut Vec<u8>);
}

impl Float for f32 {
    const NAME: &'static str = "f32";
    const DTYPE: safetensors::Dtype = safetensors::Dtype::F32;
    unsafe fn gemm(
        m: usize,
        k: usize,
        n: usize,
        alpha: f32,
        a: *const f32,
        rsa: isize,
        csa: isize,
        b: *const f32,
        rsb: isize,
        csb: isize,
        beta: f32,
        c: *mut f32,
        rsc: isize,
        csc: isize,
    ) {
        if crate::gemm_thin::eligible(m, n, k, alpha, rsa, csb, csc) {
            return crate::gemm_thin::sgemm_thin(m, k, n, a, rsa, csa, b, rsb, csb, beta, c, rsc);
        }
        #[cfg(target_arch = "x86_64")]
        if crate::gemm_thin::packed_eligible(m, n, k, alpha, beta, csc) {
            return crate::gemm_thin::sgemm_packed(m, k, n, a, rsa, csa, b, rsb, csb, beta, c, rsc);
        }
        matrixmultiply::sgemm(m, k, n, alpha, a, rsa, csa, b, rsb, csb, beta, c, rsc, csc)
    }
    fn from_le_bytes(bytes: &[u8]) -> f32 {
        f32::from_le_bytes(bytes.try_into().expect("4 bytes"))
    }
    fn write_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes())
    }
}

impl Float for f64 {
    const NAME: &'static str = "f64";
    const DTYPE: safetensors::Dtype = safetensors::Dtype::F64;
    unsafe fn gemm(
        m: usize,
        k: usize,
        n: usize,
        alpha: f64,
        a: *const f64,
        rsa: isize,
        csa: isize,
        b: *const f64,
        rsb: isize,
        csb: isize,
        beta: f64,
        c: *mut f64,
        rsc: isize,
        csc: isize,
    ) {
        matrixmultiply::dgemm(m, k, n, alpha, a, rsa, csa, b, rsb, csb, beta, c, rsc, csc)
    }
    fn from_le_bytes(bytes: &[u8]) -> f64 {
        f64::from_le_bytes(bytes.try_into().expect("8 bytes"))
    }
    fn write_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes())
    }
}

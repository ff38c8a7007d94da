//! col2im as a gather on AVX-512: 16 pixels a step, one `vgatherdps` for
//! each tap that may reach them, the table's [`NONE`] entries masked off.
//!
//! Each pixel adds the same values in the same order as the scalar
//! scatter-add in `conv.rs`, from zero, so it gives the same bits
//! (`conv.rs`'s oracle tests run it wherever the CPU has AVX-512). A
//! masked lane reads zero; adding it is exact, since a sum that starts at
//! +0 is never −0.
//!
//! im2col stays scalar: gathering its rows this way measured slower than
//! its scalar table loop (docs/design/kernels.md).

use super::conv::NONE;
#[cfg(target_arch = "x86_64")]
use crate::gemm_thin::avx512::lanes;

/// Whether the gather runs: on a CPU with AVX-512F, with the fast kernels
/// selected ([`crate::kernels::set_reference`]) and this one not left out
/// ([`crate::kernels::Fast::Col2imGather`]).
pub(super) fn available() -> bool {
    use crate::kernels::{fast, reference, Fast};
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && !reference() && fast(Fast::Col2imGather)
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// `out[q] = 0 + src[table[q]] + src[table[len + q]] + …`, one term for
/// each of the `table.len() / len` slots, in slot order; a [`NONE`] entry
/// adds nothing.
///
/// # Safety
/// AVX-512F; every entry but [`NONE`] indexes `src`; `out` has room for
/// `len` floats; `table.len()` is a multiple of `len`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn gather_sum(src: *const f32, table: &[u32], len: usize, out: *mut f32) {
    use std::arch::x86_64::*;
    let none = _mm512_set1_epi32(NONE as i32);
    for start in (0..len).step_by(16) {
        let tail = lanes(len - start);
        let mut sum = _mm512_setzero_ps();
        for slot in table.chunks_exact(len) {
            let at = _mm512_maskz_loadu_epi32(tail, slot.as_ptr().add(start) as *const i32);
            let inside = _mm512_mask_cmpneq_epu32_mask(tail, at, none);
            sum = _mm512_add_ps(sum, _mm512_mask_i32gather_ps::<4>(_mm512_setzero_ps(), inside, at, src));
        }
        _mm512_mask_storeu_ps(out.add(start), tail, sum);
    }
}

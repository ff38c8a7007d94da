//! The packed path's AVX2 + FMA kernel (`packed.rs`'s loops): the products
//! the thin path leaves out on a CPU without AVX-512, the `paper` field's
//! 256-wide layers, W1's, W3's convolutions and W4's sgemm.
//!
//! Why: there matrixmultiply's AVX2 kernel holds an 8 × 8 tile, one vector
//! of A turned three ways and two of B a k step: 8 multiply-adds against 6
//! loads and shuffles. Here a tile is [`MR`] = 6 rows by two vectors of 8
//! (BLIS's Haswell shape): 12 accumulators, two loads of B and six
//! broadcasts of A a k step, 15 of the 16 registers. The loops are BLIS's:
//! one panel of B (`KC × 16` floats, 16 KB) stays in L1 while every strip
//! of the packed block of A streams past it from L2. The alternatives we
//! tried, and what they measured: docs/design/kernels.md.
//!
//! The sums are matrixmultiply's own, bit for bit
//! (`tests::the_packed_path_gives_matrixmultiplys_bits` runs on every
//! instruction set): each element of C is a chain of fused multiply-adds
//! over each block of [`super::packed::KC`] rows from zero, added onto C block
//! after block.

use super::avx2::{self, transpose_8x8, Tile};
use super::packed::Kernel;
use super::Finish;
use std::arch::x86_64::*;

/// Rows of C a tile holds.
const MR: usize = 6;
/// Columns of B in a panel: two vectors of 8.
const NR: usize = 16;
/// Rows of A packed at a time: `MC × KC` floats (144 KB) stay in L2.
const MC: usize = 144;
/// Columns of B packed at a time: `KC × NC` floats (1 MB), panel by panel through L1.
const NC: usize = 1024;

/// The AVX2 + FMA kernel.
pub(super) struct Avx2;

impl Kernel for Avx2 {
    const MR: usize = MR;
    const NR: usize = NR;
    const MC: usize = MC;
    const NC: usize = NC;

    /// [`Kernel::pack_a`] for strips of 6 rows. A short strip's lanes past its
    /// `r` rows hold copies of its last row (never stored), and a k step's
    /// group may be stored as a whole vector, its two extra floats overwritten
    /// by the next group, or landing in the next strip's first group before
    /// that strip is written, or in the buffer's slack.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn pack_a(kc: usize, mc: usize, a: *const f32, rsa: isize, csa: isize, out: &mut [f32]) {
        let strips = mc.div_ceil(MR);
        assert!(out.len() >= strips * MR * kc + 2, "packed A's buffer has its slack");
        let out = out.as_mut_ptr();
        let full = mc / MR;
        if rsa == 1 && csa != 1 {
            // Columns stored contiguously (∂W's xᵀ, ∂x's Wᵀ): a k step's rows
            // are adjacent floats. (Taken k step by k step across the strips,
            // or eight k steps at a time, W1's ∂W was slower: docs/design/kernels.md.)
            let six = _mm256_setr_epi32(-1, -1, -1, -1, -1, -1, 0, 0);
            for s in 0..full {
                for p in 0..kc {
                    let to = out.add((s * kc + p) * MR);
                    let group = _mm256_maskload_ps(a.offset(p as isize * csa).add(s * MR), six);
                    _mm256_storeu_ps(to, group)
                }
            }
            return pack_a_scalar(kc, mc, full, a, rsa, csa, out);
        }
        for s in 0..full {
            let (strip, rows) = (out.add(s * MR * kc), a.offset((s * MR) as isize * rsa));
            if csa == 1 {
                // Rows stored contiguously (a forward's x): 8 k steps of the
                // rows at a time, turned in registers (lanes 6 and 7 unused).
                for p in (0..kc - kc % 8).step_by(8) {
                    let block =
                        std::array::from_fn(|i| _mm256_loadu_ps(rows.offset(i.min(MR - 1) as isize * rsa).add(p)));
                    for (q, column) in transpose_8x8(block).iter().enumerate() {
                        _mm256_storeu_ps(strip.add((p + q) * MR), *column);
                    }
                }
            }
        }
        pack_a_scalar(kc, mc, full, a, rsa, csa, out)
    }

    /// [`Kernel::pack_b`] for panels of 16 columns (a narrow panel's last
    /// lanes unused).
    #[target_feature(enable = "avx2,fma")]
    unsafe fn pack_b(kc: usize, nc: usize, b: *const f32, rsb: isize, csb: isize, out: &mut [f32]) {
        for (q, j0) in (0..nc).step_by(NR).enumerate() {
            let w = NR.min(nc - j0);
            let panel = out[q * NR * kc..][..kc * NR].as_mut_ptr();
            let b = b.offset(j0 as isize * csb);
            if csb == 1 && w == NR {
                // Rows stored contiguously (a forward's weights, a ∂W's ∂z).
                for p in 0..kc {
                    let src = b.offset(p as isize * rsb);
                    _mm256_storeu_ps(panel.add(p * NR), _mm256_loadu_ps(src));
                    _mm256_storeu_ps(panel.add(p * NR + 8), _mm256_loadu_ps(src.add(8)));
                }
                continue;
            }
            let mut p = 0;
            if rsb == 1 {
                // Columns stored contiguously (a transposed B): 8 k steps of 8
                // columns at a time, turned in registers.
                let column = |j: usize| b.offset(j.min(w - 1) as isize * csb);
                while p + 8 <= kc {
                    for j in (0..w).step_by(8) {
                        let block = std::array::from_fn(|l| _mm256_loadu_ps(column(j + l).add(p)));
                        for (q, run) in transpose_8x8(block).iter().enumerate() {
                            _mm256_storeu_ps(panel.add((p + q) * NR + j), *run);
                        }
                    }
                    p += 8;
                }
            }
            for p in p..kc {
                (0..w).for_each(|j| *panel.add(p * NR + j) = *b.offset(p as isize * rsb + j as isize * csb));
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    unsafe fn block(
        load: bool,
        kc: usize,
        mc: usize,
        nc: usize,
        pa: &[f32],
        pb: &[f32],
        c: *mut f32,
        rsc: isize,
        post: Finish,
    ) {
        for (q, j0) in (0..nc).step_by(NR).enumerate() {
            let w = NR.min(nc - j0);
            let rem = w % 8;
            let lanes = std::array::from_fn(|l| if rem == 0 || l < rem { -1 } else { 0 });
            let panel = pb.as_ptr().add(q * NR * kc);
            for (s, i0) in (0..mc).step_by(MR).enumerate() {
                let t = Tile { load, kc, lanes, post: post.at(i0 as isize, j0) };
                let strip = pa.as_ptr().add(s * MR * kc);
                let c = c.offset(i0 as isize * rsc).add(j0);
                rows(&t, MR.min(mc - i0), w.div_ceil(8), rem != 0, strip, panel, c, rsc);
            }
        }
    }
}

/// What [`Avx2`]'s `pack_a` vectors left: every k step of a short last strip, and
/// of the full strips those past the last 8 when A's rows are contiguous,
/// or all of them when neither of A's strides is 1.
unsafe fn pack_a_scalar(kc: usize, mc: usize, full: usize, a: *const f32, rsa: isize, csa: isize, out: *mut f32) {
    let done = match (rsa, csa) {
        (_, 1) => kc - kc % 8,
        (1, _) => kc,
        _ => 0,
    };
    for s in 0..mc.div_ceil(MR) {
        let r = MR.min(mc - s * MR);
        let first = if s < full { done } else { 0 };
        let (strip, rows) = (out.add(s * MR * kc), a.offset((s * MR) as isize * rsa));
        for p in first..kc {
            (0..MR).for_each(|i| *strip.add(p * MR + i) = *rows.offset(i.min(r - 1) as isize * rsa + p as isize * csa));
        }
    }
}

/// The tiles of one strip of `r` ≤ 6 rows against one panel, of `vectors`
/// (1 or 2) vectors, the last partial if `masked`.
#[allow(clippy::too_many_arguments)]
unsafe fn rows(
    t: &Tile,
    r: usize,
    vectors: usize,
    masked: bool,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
    rsc: isize,
) {
    match r {
        6 => columns::<6>(t, vectors, masked, a, b, c, rsc),
        5 => columns::<5>(t, vectors, masked, a, b, c, rsc),
        4 => columns::<4>(t, vectors, masked, a, b, c, rsc),
        3 => columns::<3>(t, vectors, masked, a, b, c, rsc),
        2 => columns::<2>(t, vectors, masked, a, b, c, rsc),
        _ => columns::<1>(t, vectors, masked, a, b, c, rsc),
    }
}

/// [`tile`] with R rows.
unsafe fn columns<const R: usize>(
    t: &Tile,
    vectors: usize,
    masked: bool,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
    rsc: isize,
) {
    match (vectors, masked) {
        (2, false) => tile::<R, 2, false>(t, a, b, c, rsc),
        (2, true) => tile::<R, 2, true>(t, a, b, c, rsc),
        (_, false) => tile::<R, 1, false>(t, a, b, c, rsc),
        (_, true) => tile::<R, 1, true>(t, a, b, c, rsc),
    }
}

/// `C[0..R, 0..8·V] (+)= A·B` over one k block, from a packed strip (k
/// step [`MR`]) and panel (k step [`NR`]): `avx2`'s tile with the strides
/// known when compiled. The same chain of fused multiply-adds from zero
/// per element, stored by `avx2::store`.
#[target_feature(enable = "avx2,fma")]
unsafe fn tile<const R: usize, const V: usize, const M: bool>(
    t: &Tile,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
    rsc: isize,
) {
    let mut acc = [[_mm256_setzero_ps(); V]; R];
    let (mut a, mut b) = (a, b);
    for _ in 0..t.kc {
        let mut bv = [_mm256_setzero_ps(); V];
        for (v, x) in bv.iter_mut().enumerate() {
            *x = _mm256_loadu_ps(b.add(8 * v));
        }
        for (r, row) in acc.iter_mut().enumerate() {
            let ar = _mm256_broadcast_ss(&*a.add(r));
            for (x, &bvv) in row.iter_mut().zip(&bv) {
                *x = _mm256_fmadd_ps(ar, bvv, *x);
            }
        }
        (a, b) = (a.add(MR), b.add(NR));
    }
    avx2::store::<R, V, M>(t, &acc, c, rsc)
}

//! The wide products (n > [`super::MAX_N`], AVX-512) of A stored by rows
//! against a small B: the forward `x·W` and `∂z·Wᵀ` of the `paper` field's
//! 256-wide layers and of JaxNeRF's coarse field (W1).
//!
//! Taken through the thin path's loops, these ran slower than
//! matrixmultiply: a k block of a 256-wide B no longer fits in L1, and rows
//! of B 1 KB apart fall into a quarter of L1's sets. So B is packed once
//! into panels of [`PANEL`] columns, each k block of a panel contiguous,
//! and every row block of a chunk of C runs against one panel while it
//! sits in L1. A is read in place. A stored transposed (∂W = xᵀ·∂z) stays
//! with the packed path, which is faster there. So does B stored transposed
//! over fewer than [`MIN_ROWS_TRANSPOSED`] rows (W3's `∂Y·colsᵀ`, in parts
//! from the threads' split): the packing reads a transposed B one element
//! a cache line. The dense layers' `∂z·Wᵀ` runs in blocks of 2048 rows,
//! where the path packs Wᵀ once a block and matrixmultiply packs both
//! operands. Each of these was measured: docs/design/kernels.md.
//!
//! The sums are matrixmultiply's own, bit for bit
//! (`tests::the_wide_path_gives_matrixmultiplys_bits`): each element of C
//! is a chain of fused multiply-adds over each block of [`KC`] rows from
//! zero, added onto C block after block, with no spans. So taking a
//! product here changes its speed, never its result.

use super::avx512;
use super::Finish;

/// Rows of C a tile holds in registers: 6 × 4 vectors of 16 (24 of the 32
/// registers). With the thin path's 4, the tile loads one vector for every
/// two multiply-adds (measured: docs/design/kernels.md).
const MR: usize = 6;
/// Columns of B in a panel: one tile's four vectors of 16.
const PANEL: usize = 64;
/// The inner dimension's block: matrixmultiply's for its AVX-512 kernel.
const KC: usize = 256;
/// Rows of C in a chunk, a multiple of [`MR`]: the chunk's rows of A
/// (30 × 256 floats) stay in L1 and L2 across the panels; anything from
/// 30 to 240 rows ran as fast (docs/design/kernels.md).
const MC: usize = 30;
/// The largest B (k × n floats) this path packs: a weight matrix (the view
/// layer's 283 × 256 is 72,448). The convolutions' column matrices (96 ×
/// 4096 and larger) are a whole extra pass to pack, and were slower here
/// than in matrixmultiply (docs/design/kernels.md).
pub(super) const MAX_B: usize = 1 << 18;
/// The fewest rows of A for which this path takes a B stored transposed
/// (see the module's note): the dense layers' backward blocks have 2048.
pub(super) const MIN_ROWS_TRANSPOSED: usize = 1024;

/// `C (+)= A·B`, β already applied to C (`load`: whether the first k block
/// adds onto C).
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn blocked(
    load: bool,
    m: usize,
    k: usize,
    n: usize,
    a: *const f32,
    rsa: isize,
    csa: isize,
    b: *const f32,
    rsb: isize,
    csb: isize,
    c: *mut f32,
    rsc: isize,
) {
    // Block p0 of the packing starts at p0·n.
    let mut packed = vec![0.0f32; k * n];
    for p0 in (0..k).step_by(KC) {
        let kc = KC.min(k - p0);
        pack(kc, n, b.offset(p0 as isize * rsb), rsb, csb, &mut packed[p0 * n..][..kc * n]);
    }
    for i0 in (0..m).step_by(MC) {
        let rows = MC.min(m - i0);
        for p0 in (0..k).step_by(KC) {
            let kc = KC.min(k - p0);
            let a = a.offset(i0 as isize * rsa + p0 as isize * csa);
            let c = c.offset(i0 as isize * rsc);
            sweep(load || p0 > 0, kc, rows, n, a, rsa, csa, packed[p0 * n..].as_ptr(), c, rsc);
        }
    }
}

/// `kc` rows of B into panels: panel `j` holds columns `64j..64j + w` as
/// `kc` rows of `w` floats, at offset `64j·kc`.
unsafe fn pack(kc: usize, n: usize, b: *const f32, rsb: isize, csb: isize, out: &mut [f32]) {
    for j0 in (0..n).step_by(PANEL) {
        let w = PANEL.min(n - j0);
        let panel = &mut out[j0 * kc..][..kc * w];
        for (p, row) in panel.chunks_exact_mut(w).enumerate() {
            let src = b.offset(p as isize * rsb + j0 as isize * csb);
            if csb == 1 {
                row.copy_from_slice(std::slice::from_raw_parts(src, w));
            } else {
                row.iter_mut().enumerate().for_each(|(j, v)| *v = *src.offset(j as isize * csb));
            }
        }
    }
}

/// One k block of `kc` rows for `rows` rows of C: panel after panel, each
/// against every row block.
#[allow(clippy::too_many_arguments)]
unsafe fn sweep(
    load: bool,
    kc: usize,
    rows: usize,
    n: usize,
    a: *const f32,
    rsa: isize,
    csa: isize,
    panels: *const f32,
    c: *mut f32,
    rsc: isize,
) {
    for j0 in (0..n).step_by(PANEL) {
        let (w, panel) = (PANEL.min(n - j0), panels.add(j0 * kc));
        for i in (0..rows).step_by(MR) {
            let (ai, ci) = (a.offset(i as isize * rsa), c.offset(i as isize * rsc).add(j0));
            avx512::row_block(load, kc, MR.min(rows - i), w, ai, rsa, csa, panel, w as isize, ci, rsc, Finish::None);
        }
    }
}

//! General products on AVX-512 with both operands packed, in GotoBLAS's
//! loops: the convolutions' products (W3), the dense layers' `∂W = xᵀ·∂z`
//! (W1) and any other product too wide or too long for the thin paths.
//!
//! Why: matrixmultiply's AVX-512 kernel holds a 16 × 16 tile, one vector
//! of A and sixteen broadcasts of B a k step, and on a CPU with two
//! 512-bit FMA units it ran well below PyTorch's (W4; docs/design/kernels.md).
//! Here a tile is [`MR`] rows of C
//! by [`V`] vectors of 16 (the wide path's [`avx512::tile`]), each
//! panel of B (`KC × 16V` floats) sits in L1 while the strips of A stream
//! past it from L2, and the packed A's broadcasts are contiguous whatever
//! A's strides were.
//!
//! The sums are matrixmultiply's own, bit for bit
//! (`tests::the_packed_path_gives_matrixmultiplys_bits`): each element of
//! C is a chain of fused multiply-adds over each block of [`KC`] rows from
//! zero, added onto C block after block. So taking a product here changes
//! its speed, never its result, and no reference value moves.

use super::avx512::{self, lanes, Tile};
use super::Finish;

/// Rows of C a tile holds: `MR × V` = 24 of the 32 registers accumulate.
const MR: usize = 12;
/// Vectors of 16 columns in a tile, and in a panel of B.
const V: usize = 2;
/// Columns of B in a panel.
const NR: usize = 16 * V;
/// The inner dimension's block, on both instruction sets: matrixmultiply's
/// (for its AVX-512 and AVX2 kernels alike), which the bits require.
pub(super) const KC: usize = 256;
/// Rows of A packed at a time (a multiple of [`MR`]): `MC × KC` floats
/// stay in L2 while every panel of the B block runs against them.
const MC: usize = 240;
/// Columns of B packed at a time (a multiple of [`NR`]): `KC × NC` floats.
const NC: usize = 512;

/// One instruction set's half of the packed path: its tile's shape, its
/// blocks, its packing and its loop over a packed block. The loops around
/// them ([`gemm`]) are shared.
pub(super) trait Kernel {
    /// Rows of a strip of packed A (a tile's rows).
    const MR: usize;
    /// Columns of a panel of packed B (a tile's columns).
    const NR: usize;
    /// Rows of A packed at a time (a multiple of `MR`).
    const MC: usize;
    /// Columns of B packed at a time (a multiple of `NR`).
    const NC: usize;
    /// `mc` rows of A's k block into strips of `MR` rows: strip `s` holds
    /// rows `MR·s..` as `kc` groups of `MR` floats, at offset `MR·s·kc`.
    unsafe fn pack_a(kc: usize, mc: usize, a: *const f32, rsa: isize, csa: isize, out: &mut [f32]);
    /// `nc` columns of B's k block into panels of `NR`: panel `q` holds
    /// columns `NR·q..` as `kc` rows of `NR` floats, at offset `NR·q·kc`.
    unsafe fn pack_b(kc: usize, nc: usize, b: *const f32, rsb: isize, csb: isize, out: &mut [f32]);
    /// One packed block, `C[0..mc, 0..nc] (+)= A·B` over `kc`, in tiles,
    /// each finished by `post` (at the tile's row and column) as it stores.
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
    );
}

/// The AVX-512 kernel: tiles of [`MR`] × [`NR`].
pub(super) struct Avx512;

/// `C (+)= A·B` for any strides of A and B (`load`: whether the first k
/// block adds onto C; otherwise it overwrites C, which may be uninitialised),
/// finished by `post` as the last k block stores.
///
/// # Safety
/// As [`super::sgemm_thin`]; the CPU has `K`'s instruction set; m, k, n > 0;
/// `post`'s pointers cover C's columns (bias) or C's shape (mask).
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn gemm<K: Kernel>(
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
    post: Finish,
) {
    BUFFERS.with(|buffers| {
        let (buffer_a, buffer_b) = &mut *buffers.borrow_mut();
        // A strip's packing may store a vector past its last group (AVX2's
        // groups of 6 by vectors of 8): a line of slack.
        let packed_a = buffer_a.floats(KC.min(k) * K::MC.min(m.next_multiple_of(K::MR)) + 16);
        let packed_b = buffer_b.floats(KC.min(k) * K::NC.min(n.next_multiple_of(K::NR)));
        loops::<K>(load, [m, k, n], a, [rsa, csa], b, [rsb, csb], (c, rsc, post), packed_a, packed_b)
    })
}

/// [`gemm`]'s loops, with its packing buffers.
#[allow(clippy::too_many_arguments)]
unsafe fn loops<K: Kernel>(
    load: bool,
    [m, k, n]: [usize; 3],
    a: *const f32,
    [rsa, csa]: [isize; 2],
    b: *const f32,
    [rsb, csb]: [isize; 2],
    (c, rsc, post): (*mut f32, isize, Finish),
    packed_a: &mut [f32],
    packed_b: &mut [f32],
) {
    for j0 in (0..n).step_by(K::NC) {
        let nc = K::NC.min(n - j0);
        for p0 in (0..k).step_by(KC) {
            let kc = KC.min(k - p0);
            K::pack_b(kc, nc, b.offset(p0 as isize * rsb + j0 as isize * csb), rsb, csb, packed_b);
            for i0 in (0..m).step_by(K::MC) {
                let mc = K::MC.min(m - i0);
                K::pack_a(kc, mc, a.offset(i0 as isize * rsa + p0 as isize * csa), rsa, csa, packed_a);
                let c = c.offset(i0 as isize * rsc).add(j0);
                // The finish belongs to the last k block's store.
                let post = if p0 + kc == k { post.at(i0 as isize, j0) } else { Finish::None };
                K::block(load || p0 > 0, kc, mc, nc, packed_a, packed_b, c, rsc, post);
            }
        }
    }
}

thread_local! {
    /// Each thread's packing buffers for A and B, kept from product to
    /// product: no allocation and no zero-fill a call. Their unused lanes
    /// (a short strip's rows, a narrow panel's columns) may hold an earlier
    /// product's values; the tiles never store those lanes.
    static BUFFERS: std::cell::RefCell<(Lines, Lines)> = const { std::cell::RefCell::new((Lines(Vec::new()), Lines(Vec::new()))) };
}

/// A packing buffer on cache-line boundaries: a panel's vectors are then
/// whole lines, where a vector across two lines costs two loads (a probe of
/// the tile alone, one thread: about 5 % of its speed).
struct Lines(Vec<Line>);

#[derive(Clone, Copy)]
#[repr(align(64))]
struct Line(#[allow(dead_code)] [f32; 16]); // read through `Lines::floats`

impl Lines {
    /// The first `floats` floats, the buffer grown (zeroed) to hold them.
    fn floats(&mut self, floats: usize) -> &mut [f32] {
        let lines = floats.div_ceil(16);
        if self.0.len() < lines {
            self.0.resize(lines, Line([0.0; 16]));
        }
        // SAFETY: a Line is 16 f32s with no padding (64 bytes, align 64).
        unsafe { std::slice::from_raw_parts_mut(self.0.as_mut_ptr() as *mut f32, lines * 16) }
    }
}

impl Kernel for Avx512 {
    const MR: usize = MR;
    const NR: usize = NR;
    const MC: usize = MC;
    const NC: usize = NC;

    /// [`Kernel::pack_a`] for [`MR`] rows (a short strip's last `MR − r` unused).
    #[target_feature(enable = "avx512f")]
    unsafe fn pack_a(kc: usize, mc: usize, a: *const f32, rsa: isize, csa: isize, out: &mut [f32]) {
        use std::arch::x86_64::*;
        for (s, i0) in (0..mc).step_by(MR).enumerate() {
            let r = MR.min(mc - i0);
            let strip = out[s * MR * kc..][..kc * MR].as_mut_ptr();
            let a = a.offset(i0 as isize * rsa);
            // Rows stored contiguously (a forward's weights, a ∂W's ∂z):
            // 16 k steps of the r rows at a time, turned in registers.
            let turned = if csa == 1 { kc - kc % 16 } else { 0 };
            for p0 in (0..turned).step_by(16) {
                transposed(r, |i| a.offset(i as isize * rsa).add(p0), strip.add(p0 * MR), MR);
            }
            if rsa == 1 {
                // Columns stored contiguously (a ∂x's transposed weights): one
                // masked vector of the r rows a k step.
                for p in turned..kc {
                    let col = _mm512_maskz_loadu_ps(lanes(r), a.offset(p as isize * csa));
                    _mm512_mask_storeu_ps(strip.add(p * MR), lanes(MR), col);
                }
                continue;
            }
            for p in turned..kc {
                let col = a.offset(p as isize * csa);
                (0..r).for_each(|i| *strip.add(p * MR + i) = *col.offset(i as isize * rsa));
            }
        }
    }

    /// [`Kernel::pack_b`] for [`NR`] columns (a narrow panel's last `NR − w` unused).
    #[target_feature(enable = "avx512f")]
    unsafe fn pack_b(kc: usize, nc: usize, b: *const f32, rsb: isize, csb: isize, out: &mut [f32]) {
        use std::arch::x86_64::*;
        for (q, j0) in (0..nc).step_by(NR).enumerate() {
            let w = NR.min(nc - j0);
            let panel = &mut out[q * NR * kc..][..kc * NR];
            let b = b.offset(j0 as isize * csb);
            if csb == 1 {
                // Rows stored contiguously (a forward's columns matrix): V
                // masked vectors a row. `copy_from_slice` called `memcpy` for
                // each 128-byte row, and the calls took 6.24 % of W3's
                // one-thread samples (`perf --call-graph dwarf`).
                let masks: [u16; V] = std::array::from_fn(|v| lanes(w.saturating_sub(16 * v)));
                for (p, row) in panel.chunks_exact_mut(NR).enumerate() {
                    let src = b.offset(p as isize * rsb);
                    for (v, &mask) in masks.iter().enumerate() {
                        _mm512_storeu_ps(row.as_mut_ptr().add(16 * v), _mm512_maskz_loadu_ps(mask, src.add(16 * v)));
                    }
                }
                continue;
            }
            // Columns stored contiguously (a ∂W's columns matrix, transposed):
            // 16 rows of up to 16 columns at a time, turned in registers.
            let panel = panel.as_mut_ptr();
            let turned = if rsb == 1 { kc - kc % 16 } else { 0 };
            for j in (0..w).step_by(16) {
                for p0 in (0..turned).step_by(16) {
                    transposed(
                        (w - j).min(16),
                        |l| b.offset((j + l) as isize * csb).add(p0),
                        panel.add(p0 * NR + j),
                        NR,
                    );
                }
            }
            for p in turned..kc {
                (0..w).for_each(|j| *panel.add(p * NR + j) = *b.offset(p as isize * rsb + j as isize * csb));
            }
        }
    }

    /// One packed block: strip after strip of A, each against every panel of B.
    /// A strip (`KC × MR`, the broadcast operand) stays in L1 while the panels
    /// (the vectors) stream from L2, as BLIS's loops keep its broadcast panel.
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
        for (s, i0) in (0..mc).step_by(MR).enumerate() {
            let strip = pa.as_ptr().add(s * MR * kc);
            let rows = MR.min(mc - i0);
            for (q, j0) in (0..nc).step_by(NR).enumerate() {
                let w = NR.min(nc - j0);
                let mask = if w.is_multiple_of(16) { u16::MAX } else { (1u16 << (w % 16)) - 1 };
                let t = Tile { load, kc, mask, post: post.at(i0 as isize, j0) };
                let panel = pb.as_ptr().add(q * NR * kc);
                strip_tiles(&t, rows, w.div_ceil(16), strip, panel, c.offset(i0 as isize * rsc).add(j0), rsc);
            }
        }
    }
}

/// Turns `lines` ≤ 16 runs of 16 contiguous floats (`line(l)`) into 16
/// runs of `lines` floats, `stride` apart from `to`: run q holds element q
/// of every line. One 16 × 16 register transpose; where the scalar copy
/// wrote one float a cache line (a transposed B's panel, 128 bytes a row)
/// this writes a vector a row (`perf`, W3 on one thread: the packing loops
/// took 15.6 % of the samples before).
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn transposed(lines: usize, line: impl Fn(usize) -> *const f32, to: *mut f32, stride: usize) {
    use std::arch::x86_64::*;
    let mut rows = [_mm512_setzero_ps(); 16];
    for (l, row) in rows.iter_mut().enumerate().take(lines) {
        *row = _mm512_loadu_ps(line(l));
    }
    let mask = lanes(lines);
    for (q, run) in avx512::transpose_16x16(rows).iter().enumerate() {
        _mm512_mask_storeu_ps(to.add(q * stride), mask, *run);
    }
}

/// The tiles of one strip of `r` rows against one panel: a full strip in
/// one tile, a short one (the last) in tiles of 8, 4, 2 and 1 rows.
unsafe fn strip_tiles(
    t: &Tile,
    r: usize,
    vectors: usize,
    strip: *const f32,
    panel: *const f32,
    c: *mut f32,
    rsc: isize,
) {
    let mut i = 0;
    for rows in [MR, 8, 4, 2, 1] {
        while r - i >= rows {
            let (a, c) = (strip.add(i), c.offset(i as isize * rsc));
            let t = &Tile { post: t.post.at(i as isize, 0), ..*t };
            match rows {
                MR => row_tile::<MR>(t, vectors, a, panel, c, rsc),
                8 => row_tile::<8>(t, vectors, a, panel, c, rsc),
                4 => row_tile::<4>(t, vectors, a, panel, c, rsc),
                2 => row_tile::<2>(t, vectors, a, panel, c, rsc),
                _ => row_tile::<1>(t, vectors, a, panel, c, rsc),
            }
            i += rows;
        }
    }
}

/// One tile of R rows of a packed strip by `vectors` (1 or [`V`] = 2) vectors of a panel.
#[inline]
unsafe fn row_tile<const R: usize>(t: &Tile, vectors: usize, a: *const f32, b: *const f32, c: *mut f32, rsc: isize) {
    const _: () = assert!(V == 2, "row_tile dispatches one or two vectors");
    match (vectors, t.mask != u16::MAX) {
        (2, false) => tile::<R, 2, false>(t, a, b, c, rsc),
        (2, true) => tile::<R, 2, true>(t, a, b, c, rsc),
        (_, false) => tile::<R, 1, false>(t, a, b, c, rsc),
        (_, true) => tile::<R, 1, true>(t, a, b, c, rsc),
    }
}

/// `C[0..R, 0..16·W] (+)= A·B` over one k block, from a packed strip (k
/// step [`MR`]) and panel (k step [`NR`]): [`avx512`]'s tile with the
/// strides known when compiled, so that every operand's address is a
/// constant offset from two pointers (with run-time strides, their
/// arithmetic cost as many instructions as the broadcasts). The same
/// chain of fused multiply-adds from zero per element.
#[target_feature(enable = "avx512f")]
unsafe fn tile<const R: usize, const W: usize, const M: bool>(
    t: &Tile,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
    rsc: isize,
) {
    use std::arch::x86_64::*;
    let mut acc = [[_mm512_setzero_ps(); W]; R];
    let (mut a, mut b) = (a, b);
    for _ in 0..t.kc {
        let mut bv = [_mm512_setzero_ps(); W];
        for (v, x) in bv.iter_mut().enumerate() {
            *x = _mm512_loadu_ps(b.add(16 * v));
        }
        for (r, row) in acc.iter_mut().enumerate() {
            let ar = _mm512_set1_ps(*a.add(r));
            for (x, &bvv) in row.iter_mut().zip(&bv) {
                *x = _mm512_fmadd_ps(ar, bvv, *x);
            }
        }
        (a, b) = (a.add(MR), b.add(NR));
    }
    avx512::store::<R, W, M>(t, &acc, c, rsc)
}

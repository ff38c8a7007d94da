//! The AVX-512 kernels of the thin products: 16 lanes, masked tails, up
//! to 4 rows × 64 columns a tile; and the heads' narrow forward.

use super::finish::{Act, Post};
use std::arch::x86_64::*;

/// The first `min(n, 16)` lanes of a mask.
#[inline]
pub(crate) fn lanes(n: usize) -> u16 {
    if n >= 16 {
        u16::MAX
    } else {
        (1u16 << n) - 1
    }
}

/// `C = A·B` for B of n ≤ 4 columns and k ≤ KC rows, A's rows
/// contiguous: the forward product of the field's heads (64 → 1, 64 → 3).
/// The direct tiles would fill one lane in 16 per k step; here 16 rows of
/// A are transposed in registers, 16 × 16 at a time, so that each k step
/// is one multiply-add for 16 rows of a column of C (measured:
/// docs/design/kernels.md). Each element of C is the same chain of fused
/// multiply-adds from zero, in the same order, as in [`tile`]: the same
/// bits. Returns the rows done (a multiple of 16); the rest are the
/// caller's.
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn narrow(
    m: usize,
    k: usize,
    n: usize,
    a: *const f32,
    rsa: isize,
    b: *const f32,
    rsb: isize,
    csb: isize,
    c: *mut f32,
    rsc: isize,
) -> usize {
    match n {
        1 => narrow_n::<1>(m, k, a, rsa, b, rsb, csb, c, rsc),
        2 => narrow_n::<2>(m, k, a, rsa, b, rsb, csb, c, rsc),
        3 => narrow_n::<3>(m, k, a, rsa, b, rsb, csb, c, rsc),
        _ => narrow_n::<4>(m, k, a, rsa, b, rsb, csb, c, rsc),
    }
}

#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn narrow_n<const N: usize>(
    m: usize,
    k: usize,
    a: *const f32,
    rsa: isize,
    b: *const f32,
    rsb: isize,
    csb: isize,
    c: *mut f32,
    rsc: isize,
) -> usize {
    let rows = m - m % 16;
    for i in (0..rows).step_by(16) {
        let mut acc = [_mm512_setzero_ps(); N];
        for p0 in (0..k).step_by(16) {
            let width = (k - p0).min(16);
            let mask = if width == 16 { u16::MAX } else { (1u16 << width) - 1 };
            let mut block = [_mm512_setzero_ps(); 16];
            for (l, r) in block.iter_mut().enumerate() {
                *r = _mm512_maskz_loadu_ps(mask, a.offset((i + l) as isize * rsa).add(p0));
            }
            let columns = transpose_16x16(block);
            for (p, column) in columns.iter().enumerate().take(width) {
                let bp = b.offset((p0 + p) as isize * rsb);
                for (j, x) in acc.iter_mut().enumerate() {
                    *x = _mm512_fmadd_ps(*column, _mm512_set1_ps(*bp.offset(j as isize * csb)), *x);
                }
            }
        }
        for (j, x) in acc.iter().enumerate() {
            let mut lanes = [0.0f32; 16];
            _mm512_storeu_ps(lanes.as_mut_ptr(), *x);
            for (l, &v) in lanes.iter().enumerate() {
                *c.offset((i + l) as isize * rsc).add(j) = v;
            }
        }
    }
    rows
}

/// Rows `r[0..16]` of a 16 × 16 block to its columns, in four rounds of
/// shuffles: pairs of floats, pairs of pairs, then 128-bit lanes twice.
#[target_feature(enable = "avx512f")]
pub(super) fn transpose_16x16(r: [__m512; 16]) -> [__m512; 16] {
    let (mut t, mut out) = ([_mm512_setzero_ps(); 16], [_mm512_setzero_ps(); 16]);
    for i in 0..8 {
        t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
    }
    // u[4g + c]: in 128-bit lane L, rows 4g..4g+4 of column 4L + c.
    let mut u = [_mm512_setzero_ps(); 16];
    let pd = _mm512_castps_pd;
    for g in 0..4 {
        let (t0, t1, t2, t3) = (pd(t[4 * g]), pd(t[4 * g + 1]), pd(t[4 * g + 2]), pd(t[4 * g + 3]));
        u[4 * g] = _mm512_castpd_ps(_mm512_unpacklo_pd(t0, t2));
        u[4 * g + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(t0, t2));
        u[4 * g + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(t1, t3));
        u[4 * g + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(t1, t3));
    }
    for c in 0..4 {
        let (u0, u1, u2, u3) = (u[c], u[4 + c], u[8 + c], u[12 + c]);
        let (s_lo, s_hi) = (_mm512_shuffle_f32x4::<0x44>(u0, u1), _mm512_shuffle_f32x4::<0xEE>(u0, u1));
        let (q_lo, q_hi) = (_mm512_shuffle_f32x4::<0x44>(u2, u3), _mm512_shuffle_f32x4::<0xEE>(u2, u3));
        out[c] = _mm512_shuffle_f32x4::<0x88>(s_lo, q_lo);
        out[4 + c] = _mm512_shuffle_f32x4::<0xDD>(s_lo, q_lo);
        out[8 + c] = _mm512_shuffle_f32x4::<0x88>(s_hi, q_hi);
        out[12 + c] = _mm512_shuffle_f32x4::<0xDD>(s_hi, q_hi);
    }
    out
}

/// One block of `rows` ≤ 6 rows of C over one k block, in tiles of 64
/// columns, each finished by `post` as it is stored.
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn row_block(
    load: bool,
    kc: usize,
    rows: usize,
    n: usize,
    a: *const f32,
    rsa: isize,
    csa: isize,
    b: *const f32,
    rsb: isize,
    c: *mut f32,
    rsc: isize,
    post: Post,
) {
    let mut j = 0;
    while j < n {
        let cols = (n - j).min(64);
        let mask = if cols.is_multiple_of(16) { u16::MAX } else { (1u16 << (cols % 16)) - 1 };
        let t = Tile { load, kc, mask, post: post.at(0, j) };
        t.run(rows, cols.div_ceil(16), a, rsa, csa, b.add(j), rsb, c.add(j), rsc);
        j += 64;
    }
}

impl Post {
    /// Finishes the sums `c` of row `r`, columns `16v..16v + 16` (`lanes` in use).
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn apply_avx512(self, c: __m512, r: usize, v: usize, lanes: u16) -> __m512 {
        let zero = _mm512_setzero_ps();
        match self {
            Post::None => c,
            Post::BiasAct { bias, act } => {
                let z = _mm512_add_ps(c, _mm512_maskz_loadu_ps(lanes, bias.add(16 * v)));
                match act {
                    Act::Identity => z,
                    // `relu_nan_preserving`: z < 0 → 0, else z (−0 and NaN pass).
                    Act::Relu => _mm512_mask_mov_ps(z, _mm512_cmp_ps_mask::<_CMP_LT_OQ>(z, zero), zero),
                    // z > 0 → z, else α·z (NaN: α·NaN).
                    Act::Leaky(a) => {
                        let positive = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(z, zero);
                        _mm512_mask_mov_ps(_mm512_mul_ps(_mm512_set1_ps(a), z), positive, z)
                    }
                }
            }
            Post::Mask { y, rsy, act } => {
                let yv = _mm512_maskz_loadu_ps(lanes, y.offset(r as isize * rsy).add(16 * v));
                let positive = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(yv, zero);
                let below = match act {
                    Act::Identity => return c,
                    Act::Relu => zero,
                    Act::Leaky(a) => _mm512_set1_ps(a),
                };
                _mm512_mul_ps(c, _mm512_mask_mov_ps(below, positive, _mm512_set1_ps(1.0)))
            }
        }
    }
}

/// One tile's settings: add onto C (`load`) or overwrite it, the
/// k block's length, the lanes of the last column vector in use, and
/// the finish of its sums.
#[derive(Clone, Copy)]
pub(super) struct Tile {
    pub load: bool,
    pub kc: usize,
    pub mask: u16,
    pub post: Post,
}

impl Tile {
    /// [`tile`] for `rows` ≤ 6 rows and `vectors` ≤ 4 column vectors of
    /// 16, with masked loads and stores only where the last is partial.
    /// A short block (the last of a product) is cut into tiles of 4 and 1 rows.
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn run(
        &self,
        rows: usize,
        vectors: usize,
        a: *const f32,
        rsa: isize,
        csa: isize,
        b: *const f32,
        rsb: isize,
        c: *mut f32,
        rsc: isize,
    ) {
        let partial = self.mask != u16::MAX;
        match (rows, partial) {
            (6, true) => return self.columns::<6, true>(vectors, a, rsa, csa, b, rsb, c, rsc),
            (6, false) => return self.columns::<6, false>(vectors, a, rsa, csa, b, rsb, c, rsc),
            (5, _) => {
                self.run(4, vectors, a, rsa, csa, b, rsb, c, rsc);
                let rest = Tile { post: self.post.at(4, 0), ..*self };
                return rest.run(1, vectors, a.offset(4 * rsa), rsa, csa, b, rsb, c.offset(4 * rsc), rsc);
            }
            (4, true) => return self.columns::<4, true>(vectors, a, rsa, csa, b, rsb, c, rsc),
            (4, false) => return self.columns::<4, false>(vectors, a, rsa, csa, b, rsb, c, rsc),
            // The colour head's transposed ∂W (`thin_transposed`): one pass over B.
            (3, false) => return self.columns::<3, false>(vectors, a, rsa, csa, b, rsb, c, rsc),
            _ => {}
        }
        for q in 0..rows as isize {
            let (a, c) = (a.offset(q * rsa), c.offset(q * rsc));
            let row = Tile { post: self.post.at(q, 0), ..*self };
            match partial {
                true => row.columns::<1, true>(vectors, a, rsa, csa, b, rsb, c, rsc),
                false => row.columns::<1, false>(vectors, a, rsa, csa, b, rsb, c, rsc),
            }
        }
    }

    /// [`tile`] with R rows, for `vectors` column vectors.
    #[allow(clippy::too_many_arguments)]
    unsafe fn columns<const R: usize, const M: bool>(
        &self,
        vectors: usize,
        a: *const f32,
        rsa: isize,
        csa: isize,
        b: *const f32,
        rsb: isize,
        c: *mut f32,
        rsc: isize,
    ) {
        match vectors {
            4 => tile::<R, 4, M>(self, a, rsa, csa, b, rsb, c, rsc),
            3 => tile::<R, 3, M>(self, a, rsa, csa, b, rsb, c, rsc),
            2 => tile::<R, 2, M>(self, a, rsa, csa, b, rsb, c, rsc),
            _ => tile::<R, 1, M>(self, a, rsa, csa, b, rsb, c, rsc),
        }
    }
}

/// `C[0..R, 0..16·V] (+)= A[0..R, 0..kc] · B[0..kc, 0..16·V]`: R × V
/// accumulators of 16 lanes from zero, one fused multiply-add chain per
/// element, then added onto C when `t.load`, else overwriting it. The last vector reads and
/// writes only the lanes of `t.mask`.
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn tile<const R: usize, const V: usize, const M: bool>(
    t: &Tile,
    a: *const f32,
    rsa: isize,
    csa: isize,
    b: *const f32,
    rsb: isize,
    c: *mut f32,
    rsc: isize,
) {
    let masked = |v: usize| M && v + 1 == V;
    let load = |p: *const f32, v: usize| if masked(v) { _mm512_maskz_loadu_ps(t.mask, p) } else { _mm512_loadu_ps(p) };
    let mut acc = [[_mm512_setzero_ps(); V]; R];
    for p in 0..t.kc as isize {
        let bp = b.offset(p * rsb);
        let mut bv = [_mm512_setzero_ps(); V];
        for (v, x) in bv.iter_mut().enumerate() {
            *x = load(bp.add(16 * v), v);
        }
        for (r, row) in acc.iter_mut().enumerate() {
            let ar = _mm512_set1_ps(*a.offset(r as isize * rsa + p * csa));
            for (x, &bvv) in row.iter_mut().zip(&bv) {
                *x = _mm512_fmadd_ps(ar, bvv, *x);
            }
        }
    }
    store::<R, V, M>(t, &acc, c, rsc)
}

/// A tile's accumulators added onto C (`t.load`) or written over it; with
/// `M`, the last vector reads and writes only the lanes of `t.mask`.
#[target_feature(enable = "avx512f")]
#[inline]
pub(super) unsafe fn store<const R: usize, const V: usize, const M: bool>(
    t: &Tile,
    acc: &[[__m512; V]; R],
    c: *mut f32,
    rsc: isize,
) {
    let masked = |v: usize| M && v + 1 == V;
    for (r, row) in acc.iter().enumerate() {
        for (v, x) in row.iter().enumerate() {
            let to = c.offset(r as isize * rsc).add(16 * v);
            let old = || if masked(v) { _mm512_maskz_loadu_ps(t.mask, to) } else { _mm512_loadu_ps(to) };
            let sum = if t.load { _mm512_add_ps(old(), *x) } else { *x };
            let sum = t.post.apply_avx512(sum, r, v, if masked(v) { t.mask } else { u16::MAX });
            if masked(v) {
                _mm512_mask_storeu_ps(to, t.mask, sum)
            } else {
                _mm512_storeu_ps(to, sum)
            }
        }
    }
}

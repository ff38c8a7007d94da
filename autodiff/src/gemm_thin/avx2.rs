//! The AVX2 + FMA form of the AVX-512 kernels: 8 lanes, so a tile is at
//! most 6 rows × 2 vectors (12 accumulators, two vectors of B and a
//! broadcast fill 15 of the 16 registers; 4 rows × 3 vectors overflowed
//! them, and one accumulator round-tripped through the stack every step), and tails use
//! `maskload`/`maskstore`. Same sums, same order, and the same finishes
//! ([`Post`]) on 8 lanes.

use super::finish::{Act, Post};
use std::arch::x86_64::*;

/// Columns a tile covers.
const TILE: usize = 16;

/// The heads' forward product, `C = A·B` with n ≤ 4 columns and A's rows
/// contiguous, as `avx512::narrow` does it on 8 lanes: 8 rows of A at a
/// time, turned into 8 columns in registers ([`transpose_8x8`]), so each k
/// step is one multiply-add for 8 rows of C's column. The direct tile
/// fills one lane in 8 there, and was slower than matrixmultiply
/// (docs/design/kernels.md). Each element of C is
/// the same chain of fused multiply-adds from zero, in the same order, as
/// in [`tile`]: the same bits. Returns the rows done (a multiple of 8);
/// the rest are the caller's.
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

#[target_feature(enable = "avx2,fma")]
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
    let rows = m - m % 8;
    let mut block = [_mm256_setzero_ps(); 8];
    for i in (0..rows).step_by(8) {
        let mut acc = [_mm256_setzero_ps(); N];
        for p0 in (0..k).step_by(8) {
            let width = (k - p0).min(8);
            if width == 8 {
                for (l, r) in block.iter_mut().enumerate() {
                    *r = _mm256_loadu_ps(a.offset((i + l) as isize * rsa).add(p0));
                }
            } else {
                let mut lanes = [0i32; 8];
                lanes[..width].fill(-1);
                let mask = _mm256_loadu_si256(lanes.as_ptr() as *const __m256i);
                for (l, r) in block.iter_mut().enumerate() {
                    *r = _mm256_maskload_ps(a.offset((i + l) as isize * rsa).add(p0), mask);
                }
            }
            let columns = transpose_8x8(block);
            for (p, column) in columns.iter().enumerate().take(width) {
                let bp = b.offset((p0 + p) as isize * rsb);
                for (j, x) in acc.iter_mut().enumerate() {
                    *x = _mm256_fmadd_ps(*column, _mm256_set1_ps(*bp.offset(j as isize * csb)), *x);
                }
            }
        }
        for (j, x) in acc.iter().enumerate() {
            let mut lanes = [0.0f32; 8];
            _mm256_storeu_ps(lanes.as_mut_ptr(), *x);
            for (l, &v) in lanes.iter().enumerate() {
                *c.offset((i + l) as isize * rsc).add(j) = v;
            }
        }
    }
    rows
}

/// Rows `r[0..8]` of an 8 × 8 block to its columns: pairs of floats, pairs
/// of pairs, then the two 128-bit halves.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn transpose_8x8(r: [__m256; 8]) -> [__m256; 8] {
    let mut t = [_mm256_setzero_ps(); 8];
    for i in 0..4 {
        t[2 * i] = _mm256_unpacklo_ps(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm256_unpackhi_ps(r[2 * i], r[2 * i + 1]);
    }
    // u[4g + c]: in each 128-bit half, rows 4g..4g+4 of column c (low half) or 4 + c (high).
    let mut u = [_mm256_setzero_ps(); 8];
    for g in 0..2 {
        let (t0, t1, t2, t3) = (t[4 * g], t[4 * g + 1], t[4 * g + 2], t[4 * g + 3]);
        u[4 * g] = _mm256_shuffle_ps::<0x44>(t0, t2);
        u[4 * g + 1] = _mm256_shuffle_ps::<0xEE>(t0, t2);
        u[4 * g + 2] = _mm256_shuffle_ps::<0x44>(t1, t3);
        u[4 * g + 3] = _mm256_shuffle_ps::<0xEE>(t1, t3);
    }
    let mut out = [_mm256_setzero_ps(); 8];
    for c in 0..4 {
        out[c] = _mm256_permute2f128_ps::<0x20>(u[c], u[4 + c]);
        out[4 + c] = _mm256_permute2f128_ps::<0x31>(u[c], u[4 + c]);
    }
    out
}

/// One block of `rows` ≤ 6 rows of C over one k block, in tiles of 16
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
        let cols = (n - j).min(TILE);
        let rem = cols % 8;
        let lanes: [i32; 8] = std::array::from_fn(|l| if rem == 0 || l < rem { -1 } else { 0 });
        let t = Tile { load, kc, lanes, post: post.at(0, j) };
        let (b, c) = (b.add(j), c.add(j));
        t.run(rows, cols.div_ceil(8), rem != 0, a, rsa, csa, b, rsb, c, rsc);
        j += TILE;
    }
}

/// A tile's settings: add onto C or overwrite it, the k block's length,
/// the lanes of the last column vector in use (all ones if full), and the
/// finish of its sums.
#[derive(Clone, Copy)]
pub(super) struct Tile {
    pub load: bool,
    pub kc: usize,
    pub lanes: [i32; 8],
    pub post: Post,
}

impl Tile {
    /// [`tile`] for `rows` ≤ 6 rows and `vectors` ≤ 2 column vectors of 8,
    /// the last partial if `masked`. A short block (the last of a product)
    /// is cut into tiles of 4 and 1 rows.
    #[allow(clippy::too_many_arguments)]
    unsafe fn run(
        &self,
        rows: usize,
        vectors: usize,
        masked: bool,
        a: *const f32,
        rsa: isize,
        csa: isize,
        b: *const f32,
        rsb: isize,
        c: *mut f32,
        rsc: isize,
    ) {
        let t = self;
        match (rows, vectors, masked) {
            (6, 2, false) => return tile::<6, 2, false>(t, a, rsa, csa, b, rsb, c, rsc),
            (6, 2, true) => return tile::<6, 2, true>(t, a, rsa, csa, b, rsb, c, rsc),
            (6, _, false) => return tile::<6, 1, false>(t, a, rsa, csa, b, rsb, c, rsc),
            (6, _, true) => return tile::<6, 1, true>(t, a, rsa, csa, b, rsb, c, rsc),
            (4, 2, false) => return tile::<4, 2, false>(t, a, rsa, csa, b, rsb, c, rsc),
            (4, 2, true) => return tile::<4, 2, true>(t, a, rsa, csa, b, rsb, c, rsc),
            (4, _, false) => return tile::<4, 1, false>(t, a, rsa, csa, b, rsb, c, rsc),
            (4, _, true) => return tile::<4, 1, true>(t, a, rsa, csa, b, rsb, c, rsc),
            (5, ..) => {
                t.run(4, vectors, masked, a, rsa, csa, b, rsb, c, rsc);
                let rest = Tile { post: t.post.at(4, 0), ..*t };
                return rest.run(1, vectors, masked, a.offset(4 * rsa), rsa, csa, b, rsb, c.offset(4 * rsc), rsc);
            }
            _ => {}
        }
        for r in 0..rows as isize {
            let (a, c) = (a.offset(r * rsa), c.offset(r * rsc));
            let t = Tile { post: t.post.at(r, 0), ..*t };
            match (vectors, masked) {
                (2, false) => tile::<1, 2, false>(&t, a, rsa, csa, b, rsb, c, rsc),
                (2, true) => tile::<1, 2, true>(&t, a, rsa, csa, b, rsb, c, rsc),
                (_, false) => tile::<1, 1, false>(&t, a, rsa, csa, b, rsb, c, rsc),
                (_, true) => tile::<1, 1, true>(&t, a, rsa, csa, b, rsb, c, rsc),
            }
        }
    }
}

/// `C[0..R, 0..8·V] (+)= A[0..R, 0..kc] · B[0..kc, 0..8·V]`, as
/// `avx512::tile`: R × V accumulators from zero, one fused multiply-add
/// chain per element, added onto C when `t.load`.
#[target_feature(enable = "avx2,fma")]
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
    let mask = _mm256_loadu_si256(t.lanes.as_ptr() as *const __m256i);
    let masked = |v: usize| M && v + 1 == V;
    let load = |p: *const f32, v: usize| if masked(v) { _mm256_maskload_ps(p, mask) } else { _mm256_loadu_ps(p) };
    let mut acc = [[_mm256_setzero_ps(); V]; R];
    for p in 0..t.kc as isize {
        let bp = b.offset(p * rsb);
        let mut bv = [_mm256_setzero_ps(); V];
        for (v, x) in bv.iter_mut().enumerate() {
            *x = load(bp.add(8 * v), v);
        }
        for (r, row) in acc.iter_mut().enumerate() {
            let ar = _mm256_broadcast_ss(&*a.offset(r as isize * rsa + p * csa));
            for (x, &bvv) in row.iter_mut().zip(&bv) {
                *x = _mm256_fmadd_ps(ar, bvv, *x);
            }
        }
    }
    store::<R, V, M>(t, &acc, c, rsc)
}

/// A tile's accumulators added onto C (`t.load`) or written over it, then
/// finished by `t.post`; with `M`, the last vector reads and writes only
/// the lanes of `t.lanes`.
// No `target_feature` of its own: `inline(always)` puts it into its
// callers' AVX2 code (out of line, the packed tile's accumulators went
// through the stack).
#[inline(always)]
pub(super) unsafe fn store<const R: usize, const V: usize, const M: bool>(
    t: &Tile,
    acc: &[[__m256; V]; R],
    c: *mut f32,
    rsc: isize,
) {
    let mask = _mm256_loadu_si256(t.lanes.as_ptr() as *const __m256i);
    let masked = |v: usize| M && v + 1 == V;
    let load = |p: *const f32, v: usize| if masked(v) { _mm256_maskload_ps(p, mask) } else { _mm256_loadu_ps(p) };
    for (r, row) in acc.iter().enumerate() {
        for (v, x) in row.iter().enumerate() {
            let to = c.offset(r as isize * rsc).add(8 * v);
            let sum = if t.load { _mm256_add_ps(load(to, v), *x) } else { *x };
            let sum = t.post.apply_avx2(sum, r, v, |p| load(p, v));
            if masked(v) {
                _mm256_maskstore_ps(to, mask, sum)
            } else {
                _mm256_storeu_ps(to, sum)
            }
        }
    }
}

impl Post {
    /// Finishes the sums `c` of row `r`, columns `8v..8v + 8`; `load` reads
    /// 8 floats of the bias or y from there (masked where C's vector is),
    /// as `apply_avx512` does on 16 lanes: the same IEEE operations.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn apply_avx2(self, c: __m256, r: usize, v: usize, load: impl Fn(*const f32) -> __m256) -> __m256 {
        let zero = _mm256_setzero_ps();
        match self {
            Post::None => c,
            Post::BiasAct { bias, act } => {
                let z = _mm256_add_ps(c, load(bias.add(8 * v)));
                match act {
                    Act::Identity => z,
                    // `relu_nan_preserving`: z < 0 → 0, else z (−0 and NaN pass).
                    Act::Relu => _mm256_blendv_ps(z, zero, _mm256_cmp_ps::<_CMP_LT_OQ>(z, zero)),
                    // z > 0 → z, else α·z (NaN: α·NaN).
                    Act::Leaky(a) => {
                        let positive = _mm256_cmp_ps::<_CMP_GT_OQ>(z, zero);
                        _mm256_blendv_ps(_mm256_mul_ps(_mm256_set1_ps(a), z), z, positive)
                    }
                }
            }
            Post::Mask { y, rsy, act } => {
                let below = match act {
                    Act::Identity => return c,
                    Act::Relu => zero,
                    Act::Leaky(a) => _mm256_set1_ps(a),
                };
                let yv = load(y.offset(r as isize * rsy).add(8 * v));
                let positive = _mm256_cmp_ps::<_CMP_GT_OQ>(yv, zero);
                _mm256_mul_ps(c, _mm256_blendv_ps(below, _mm256_set1_ps(1.0), positive))
            }
        }
    }
}

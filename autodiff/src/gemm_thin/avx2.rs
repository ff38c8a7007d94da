//! The AVX2 + FMA form of the AVX-512 kernels: 8 lanes, so a tile is at
//! most 4 rows × 2 vectors (8 accumulators, enough to cover the FMA's
//! latency; with 3 vectors the 16 registers overflow and one accumulator
//! round-trips through the stack every step), and tails use
//! `maskload`/`maskstore`. Same sums, same order.

use std::arch::x86_64::*;

/// Columns a tile covers.
const TILE: usize = 16;

/// One block of `rows` ≤ 4 rows of C over one k block, in tiles of 16 columns.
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
) {
    let mut j = 0;
    while j < n {
        let cols = (n - j).min(TILE);
        let rem = cols % 8;
        let lanes: [i32; 8] = std::array::from_fn(|l| if rem == 0 || l < rem { -1 } else { 0 });
        let t = Tile { load, kc, lanes };
        let (b, c) = (b.add(j), c.add(j));
        match (rows, cols.div_ceil(8), rem != 0) {
            (4, 2, false) => tile::<4, 2, false>(&t, a, rsa, csa, b, rsb, c, rsc),
            (4, 2, true) => tile::<4, 2, true>(&t, a, rsa, csa, b, rsb, c, rsc),
            (4, _, false) => tile::<4, 1, false>(&t, a, rsa, csa, b, rsb, c, rsc),
            (4, _, true) => tile::<4, 1, true>(&t, a, rsa, csa, b, rsb, c, rsc),
            (_, v, masked) => {
                for r in 0..rows as isize {
                    let (a, c) = (a.offset(r * rsa), c.offset(r * rsc));
                    match (v, masked) {
                        (2, false) => tile::<1, 2, false>(&t, a, rsa, csa, b, rsb, c, rsc),
                        (2, true) => tile::<1, 2, true>(&t, a, rsa, csa, b, rsb, c, rsc),
                        (_, false) => tile::<1, 1, false>(&t, a, rsa, csa, b, rsb, c, rsc),
                        (_, true) => tile::<1, 1, true>(&t, a, rsa, csa, b, rsb, c, rsc),
                    }
                }
            }
        }
        j += TILE;
    }
}

/// A tile's settings: add onto C or overwrite it, the k block's length,
/// and the lanes of the last column vector in use (all ones if full).
struct Tile {
    load: bool,
    kc: usize,
    lanes: [i32; 8],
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
    for (r, row) in acc.iter().enumerate() {
        for (v, x) in row.iter().enumerate() {
            let to = c.offset(r as isize * rsc).add(8 * v);
            let sum = if t.load { _mm256_add_ps(load(to, v), *x) } else { *x };
            if masked(v) {
                _mm256_maskstore_ps(to, mask, sum)
            } else {
                _mm256_storeu_ps(to, sum)
            }
        }
    }
}

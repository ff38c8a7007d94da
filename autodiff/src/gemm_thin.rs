//! sgemm for thin products, `C = A·B + β·C` with a narrow B (n ≤ 128
//! columns): the dense layers of the `fast` field (64 wide, and its 4-wide
//! output layer) and the tiny fields of the workloads.
//!
//! Why: matrixmultiply packs A into panels before its kernel runs. With
//! n = 64 each element of A takes part in only 64 multiply-adds, so the
//! packing pass over A costs about as much as the product itself (a profile
//! of the `fast` fit step: kernel 37 %, packing 22 %). Here A is never
//! copied: its elements are broadcast straight from memory, four rows at a
//! time (AVX-512, or AVX2 with FMA), against rows of B held in registers' reach (B is read in place
//! when its rows are contiguous, and packed otherwise, which is cheap: it
//! is at most k × 128). The inner dimension runs in blocks of [`KC`] rows,
//! so the slices of A and B that a block reads stay in L2 while every
//! block of C's rows reuses them.
//!
//! Sums run in three levels, so that long inner dimensions (∂W over 65,536
//! rows) keep f32 accuracy: a chain of fused multiply-adds over each block
//! of [`KC`] rows of B in registers, added onto C block after block within
//! a span of [`SPAN`] rows, and the spans' partial products summed last
//! (`hard_cases.rs::long_f32_sums_over_65536_terms`). The order is fixed
//! by k alone, whatever the split into row blocks, so results do not
//! depend on the number of threads. The oracle is matrixmultiply itself: the tests
//! compare the two on every path (row tails, column tiles, strided A and
//! B, β = 0 and 1).

/// Rows of C a kernel call holds in registers.
const MR: usize = 4;
/// The inner dimension's block.
const KC: usize = 64;
/// Rows of B summed onto C before a new partial product starts.
const SPAN: usize = 1024;
/// The widest B this path takes (columns).
pub const MAX_N: usize = 128;
/// Largest B (k × n elements) worth packing when its rows are strided.
const MAX_PACK: usize = 1 << 16;

/// Whether [`sgemm_thin`] takes this product on this CPU.
pub fn eligible(n: usize, k: usize, alpha: f32, csb: isize, csc: isize) -> bool {
    !crate::kernels::reference()
        && alpha == 1.0
        && csc == 1
        && n > 0
        && n <= MAX_N
        && (csb == 1 || k * n <= MAX_PACK)
        && match isa() {
            Some(Isa::Avx512) => true,
            // ∂W over long batches (k > SPAN) streams A and B from memory once,
            // and matrixmultiply's packed kernel was 5–8 % faster there
            // (`examples/thin_gemm_probe.rs`); shorter products are 0.6–0.8×.
            Some(Isa::Avx2Fma) => k <= SPAN,
            None => false,
        }
}

/// The vector instruction set the kernels use on this CPU.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Isa {
    /// 16 lanes, masked tails: up to 4 rows × 64 columns a tile.
    Avx512,
    /// 8 lanes with fused multiply-add: up to 4 rows × 24 columns a tile.
    Avx2Fma,
}

fn isa() -> Option<Isa> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Some(Isa::Avx512);
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            return Some(Isa::Avx2Fma);
        }
    }
    None
}

/// `C ← A·B + β·C` (strides in elements; C's columns contiguous).
///
/// # Safety
/// The pointers and strides must describe valid `m × k`, `k × n` and
/// `m × n` matrices, C not aliasing A or B, and [`eligible`] must hold.
#[allow(clippy::too_many_arguments)]
pub unsafe fn sgemm_thin(
    m: usize,
    k: usize,
    n: usize,
    a: *const f32,
    rsa: isize,
    csa: isize,
    b: *const f32,
    rsb: isize,
    csb: isize,
    beta: f32,
    c: *mut f32,
    rsc: isize,
) {
    let isa = isa().expect("sgemm_thin: `eligible` was not checked");
    thin(isa, m, k, n, a, rsa, csa, b, rsb, csb, beta, c, rsc)
}

/// [`sgemm_thin`] with the instruction set chosen (the tests run each one the CPU has).
#[allow(clippy::too_many_arguments)]
unsafe fn thin(
    isa: Isa,
    m: usize,
    k: usize,
    n: usize,
    a: *const f32,
    rsa: isize,
    csa: isize,
    b: *const f32,
    rsb: isize,
    csb: isize,
    beta: f32,
    c: *mut f32,
    rsc: isize,
) {
    if k > SPAN {
        // The first span takes β; every later one is summed in a scratch C and added.
        thin(isa, m, SPAN, n, a, rsa, csa, b, rsb, csb, beta, c, rsc);
        let mut part = vec![0.0f32; m * n];
        for p0 in (SPAN..k).step_by(SPAN) {
            let (a, b) = (a.offset(p0 as isize * csa), b.offset(p0 as isize * rsb));
            thin(isa, m, SPAN.min(k - p0), n, a, rsa, csa, b, rsb, csb, 0.0, part.as_mut_ptr(), n as isize);
            for (i, row) in part.chunks_exact(n).enumerate() {
                let out = std::slice::from_raw_parts_mut(c.offset(i as isize * rsc), n);
                out.iter_mut().zip(row).for_each(|(o, &p)| *o += p);
            }
        }
        return;
    }
    // β = 0: the first k block starts its sums at zero instead of reading C
    // (which may be uninitialised), so C is never zero-filled first; other
    // β scale C once, and every k block then accumulates onto it.
    if beta != 0.0 && beta != 1.0 {
        for i in 0..m {
            std::slice::from_raw_parts_mut(c.offset(i as isize * rsc), n).iter_mut().for_each(|v| *v *= beta);
        }
    }
    if m == 0 {
        return;
    }
    if k == 0 {
        if beta == 0.0 {
            (0..m).for_each(|i| std::slice::from_raw_parts_mut(c.offset(i as isize * rsc), n).fill(0.0));
        }
        return;
    }
    // B with contiguous rows: in place, or packed once.
    let packed: Vec<f32>;
    let (b, rsb) = if csb == 1 {
        (b, rsb)
    } else {
        packed = (0..k * n).map(|e| *b.offset((e / n) as isize * rsb + (e % n) as isize * csb)).collect();
        (packed.as_ptr(), n as isize)
    };
    #[cfg(target_arch = "x86_64")]
    for p0 in (0..k).step_by(KC) {
        let kc = KC.min(k - p0);
        let load = p0 > 0 || beta != 0.0;
        let (a, b) = (a.offset(p0 as isize * csa), b.offset(p0 as isize * rsb));
        let mut i = 0;
        while i < m {
            let rows = MR.min(m - i);
            let (ai, ci) = (a.offset(i as isize * rsa), c.offset(i as isize * rsc));
            match isa {
                Isa::Avx512 => avx512::row_block(load, kc, rows, n, ai, rsa, csa, b, rsb, ci, rsc),
                Isa::Avx2Fma => avx2::row_block(load, kc, rows, n, ai, rsa, csa, b, rsb, ci, rsc),
            }
            i += rows;
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    /// One block of `rows` ≤ 4 rows of C over one k block, in tiles of 64 columns.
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
            let cols = (n - j).min(64);
            let mask = if cols.is_multiple_of(16) { u16::MAX } else { (1u16 << (cols % 16)) - 1 };
            let t = Tile { load, kc, mask };
            t.run(rows, cols.div_ceil(16), a, rsa, csa, b.add(j), rsb, c.add(j), rsc);
            j += 64;
        }
    }

    /// One tile's settings: add onto C (`load`) or overwrite it, the
    /// k block's length, and the lanes of the last column vector in use.
    pub(super) struct Tile {
        pub load: bool,
        pub kc: usize,
        pub mask: u16,
    }

    impl Tile {
        /// [`tile`] for `rows` ≤ 4 rows and `vectors` ≤ 4 column vectors of
        /// 16, with masked loads and stores only where the last is partial.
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
            if rows == 4 {
                return match partial {
                    true => self.columns::<4, true>(vectors, a, rsa, csa, b, rsb, c, rsc),
                    false => self.columns::<4, false>(vectors, a, rsa, csa, b, rsb, c, rsc),
                };
            }
            for q in 0..rows as isize {
                let (a, c) = (a.offset(q * rsa), c.offset(q * rsc));
                match partial {
                    true => self.columns::<1, true>(vectors, a, rsa, csa, b, rsb, c, rsc),
                    false => self.columns::<1, false>(vectors, a, rsa, csa, b, rsb, c, rsc),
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
        let load =
            |p: *const f32, v: usize| if masked(v) { _mm512_maskz_loadu_ps(t.mask, p) } else { _mm512_loadu_ps(p) };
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
        for (r, row) in acc.iter().enumerate() {
            for (v, x) in row.iter().enumerate() {
                let to = c.offset(r as isize * rsc).add(16 * v);
                let sum = if t.load { _mm512_add_ps(load(to, v), *x) } else { *x };
                if masked(v) {
                    _mm512_mask_storeu_ps(to, t.mask, sum)
                } else {
                    _mm512_storeu_ps(to, sum)
                }
            }
        }
    }
}

/// The AVX2 + FMA form of [`avx512`]: 8 lanes, so a tile is at most 4 rows
/// × 2 vectors (8 accumulators, enough to cover the FMA's latency; with 3
/// vectors the 16 registers overflow and one accumulator round-trips through
/// the stack every step), and tails use `maskload`/`maskstore`. Same sums,
/// same order.
#[cfg(target_arch = "x86_64")]
mod avx2 {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, ShapeBuilder};
    use rand::{Rng, SeedableRng};

    fn random(r: usize, c: usize, seed: u64, transposed: bool) -> Array2<f32> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let shape = if transposed { (r, c).f() } else { (r, c).into_shape_with_order() };
        Array2::from_shape_simple_fn(shape, || rng.gen_range(-1.0f32..1.0))
    }

    /// The oracle: matrixmultiply's sgemm on the same operands.
    fn oracle(a: &Array2<f32>, b: &Array2<f32>, beta: f32, c: &Array2<f32>) -> Array2<f32> {
        let mut out = c.clone();
        let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
        let (sa, sb, sc) = (a.strides(), b.strides(), out.strides().to_vec());
        unsafe {
            matrixmultiply::sgemm(
                m,
                k,
                n,
                1.0,
                a.as_ptr(),
                sa[0],
                sa[1],
                b.as_ptr(),
                sb[0],
                sb[1],
                beta,
                out.as_mut_ptr(),
                sc[0],
                sc[1],
            )
        };
        out
    }

    #[test]
    fn thin_sgemm_matches_matrixmultiply_on_every_path() {
        let isas: Vec<Isa> = match isa() {
            Some(Isa::Avx512) => vec![Isa::Avx512, Isa::Avx2Fma],
            Some(Isa::Avx2Fma) => vec![Isa::Avx2Fma],
            None => {
                eprintln!("neither AVX-512 nor AVX2+FMA on this CPU: the thin path is never taken");
                return;
            }
        };
        for isa in isas {
            let mut worst = 0.0f32;
            // Row tails (m mod 4), every column tiling (16..128), k across KC, strided A and B, β.
            for (case, &(m, k, n)) in [
                (7, 51, 64),
                (4, 64, 16),
                (9, 300, 48),
                (13, 64, 128),
                (1, 5, 80),
                (5, 40, 24),
                (4, 9, 7),
                (6, 65, 20),
                (3, 64, 3),
                (64, 700, 64),
                (6, 0, 32),
                (11, 64, 4),
                (5, 70, 1),
                (9, 33, 100),
            ]
            .iter()
            .enumerate()
            {
                for (ta, tb, beta) in [(false, false, 0.0), (true, false, 1.0), (false, true, 0.5), (true, true, 0.0)] {
                    let s = 10 * case as u64;
                    let (a, b, c0) = (random(m, k, s, ta), random(k, n, s + 1, tb), random(m, n, s + 2, false));
                    let want = oracle(&a, &b, beta, &c0);
                    let mut got = c0.clone();
                    let (sa, sb) = (a.strides(), b.strides());
                    assert!(eligible(n, k, 1.0, sb[1], 1), "({m}, {k}, {n}) should take the thin path");
                    unsafe {
                        thin(
                            isa,
                            m,
                            k,
                            n,
                            a.as_ptr(),
                            sa[0],
                            sa[1],
                            b.as_ptr(),
                            sb[0],
                            sb[1],
                            beta,
                            got.as_mut_ptr(),
                            n as isize,
                        )
                    };
                    for (g, w) in got.iter().zip(&want) {
                        let tol = 1e-5 * (k as f32).sqrt().max(1.0);
                        assert!((g - w).abs() <= tol, "{isa:?} ({m}, {k}, {n}) ta {ta} tb {tb} β {beta}: {g} vs {w}");
                        worst = worst.max((g - w).abs());
                    }
                }
            }
            eprintln!("{isa:?}: largest difference from matrixmultiply: {worst:e}");
        }
    }

    #[test]
    fn thin_sgemm_refuses_what_it_does_not_cover() {
        assert!(!eligible(256, 64, 1.0, 1, 1), "n above MAX_N");
        assert!(!eligible(64, 64, 2.0, 1, 1), "α ≠ 1");
        assert!(!eligible(64, 64, 1.0, 1, 64), "strided C columns");
        assert!(!eligible(64, 1 << 20, 1.0, 64, 1), "a strided B too large to pack");
    }
}

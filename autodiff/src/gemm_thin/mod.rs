//! sgemm for thin products, `C = A·B + β·C` with a narrow B (n ≤ 128
//! columns): the dense layers of the `fast` field (64 wide, and its 4-wide
//! output layer) and the tiny fields of the workloads.
//!
//! Why: matrixmultiply packs A into panels before its kernel runs. With
//! n = 64 each element of A takes part in only 64 multiply-adds, so the
//! packing pass over A costs about as much as the product itself. Here A is never
//! copied: its elements are broadcast straight from memory, six rows at a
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
//!
//! With AVX-512, products wider than [`MAX_N`] whose A is stored by rows
//! and whose B is a weight matrix (the forward `x·W`, and `∂z·Wᵀ` over a
//! block of many rows) take a wide path (`wide.rs`) that packs B into
//! panels and gives matrixmultiply's bits. On both instruction sets, the
//! products neither takes go through the packed path ([`sgemm_packed`]:
//! GotoBLAS's loops with our tiles, `packed.rs` and `packed_avx2.rs`),
//! which gives matrixmultiply's bits too.
//!
//! What each choice here was measured to buy: docs/design/kernels.md.

/// Rows of C a tile holds in registers, on both instruction sets. With
/// AVX-512 (64 columns) six rows do 24 multiply-adds a k step against 10
/// loads, four 16 against 8. With AVX2 (16 columns), six rows hold 12
/// accumulators, two vectors of B and a broadcast: 15 of the 16 registers.
/// Each element of C gets the same chain of multiply-adds whatever the
/// tile's rows: the same bits. (Four rows against six, measured:
/// docs/design/kernels.md.)
const MR: usize = 6;
/// The widest C (columns) of the narrow forms: the field's heads (1 and 3).
const NARROW: usize = 4;
/// The inner dimension's block.
pub(crate) const KC: usize = 64;
/// Rows of C that go through every k block before the next rows start, when
/// A is stored by rows (a forward `x·W` or `∂z·Wᵀ` over many rows): their
/// slice of C then stays in cache, instead of streaming from memory once a
/// k block (docs/design/kernels.md, "Row chunks"). A multiple of [`MR`].
/// A stored transposed (∂W = xᵀ·∂z, a long k) is one chunk, or B would
/// stream from memory once a chunk.
const MC: usize = 120;
/// Rows of B summed onto C before a new partial product starts.
pub(crate) const SPAN: usize = 1024;
/// The widest B this path takes (columns).
pub const MAX_N: usize = 128;
/// Largest B (k × n elements) worth packing when its rows are strided.
const MAX_PACK: usize = 1 << 16;

/// Whether [`sgemm_thin`] takes this `(m, k)·(k, n)` product on this CPU
/// (`rsa`: A's row stride).
pub fn eligible(m: usize, n: usize, k: usize, alpha: f32, rsa: isize, csb: isize, csc: isize) -> bool {
    !crate::kernels::reference()
        && alpha == 1.0
        && csc == 1
        && n > 0
        && match isa() {
            Some(Isa::Avx512) if n > MAX_N => {
                rsa != 1 && (csb == 1 || m >= wide::MIN_ROWS_TRANSPOSED) && k * n <= wide::MAX_B
            }
            Some(Isa::Avx512) => csb == 1 || k * n <= MAX_PACK,
            // ∂W over long batches (k > SPAN) too: with `NextBlock`'s prefetch
            // it beats matrixmultiply over 65,536 rows, and inside the fused
            // trunk's block pass its spans read rows still in cache
            // (docs/design/kernels.md). Every product of at most MAX_N columns takes
            // the thin path on both, with the same sums, so the same bits (the
            // pins of `tests/tests/pinned_before_redesign.rs` hold on both).
            Some(Isa::Avx2Fma) => n <= MAX_N && (csb == 1 || k * n <= MAX_PACK),
            None => false,
        }
}

/// Whether [`sgemm_packed`] takes a product [`eligible`] left out: with
/// AVX-512 or AVX2 + FMA, any non-empty product with α = 1, β 0 or 1 and
/// C's columns contiguous. It gives matrixmultiply's bits, faster
/// (`packed.rs`, `packed_avx2.rs`).
pub fn packed_eligible(m: usize, n: usize, k: usize, alpha: f32, beta: f32, csc: isize) -> bool {
    !crate::kernels::reference()
        && crate::kernels::fast(crate::kernels::Fast::Packed)
        && alpha == 1.0
        && (beta == 0.0 || beta == 1.0)
        && csc == 1
        && m > 0
        && n > 0
        && k > 0
        && isa().is_some()
}

/// The vector instruction set the kernels use on this CPU.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Isa {
    /// 16 lanes, masked tails: up to 6 rows × 64 columns a tile.
    Avx512,
    /// 8 lanes with fused multiply-add: up to 6 rows × 16 columns a tile.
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

/// `C ← A·B + β·C`, β 0 or 1, through the packed path (`packed.rs`).
///
/// # Safety
/// As [`sgemm_thin`], on a CPU with AVX-512F or AVX2 + FMA (where
/// [`packed_eligible`] can hold), with m, k, n > 0.
#[allow(clippy::too_many_arguments)]
pub unsafe fn sgemm_packed(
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
    assert!(beta == 0.0 || beta == 1.0, "sgemm_packed: β is 0 or 1");
    let isa = isa().expect("sgemm_packed: the packed path needs AVX-512 or AVX2 + FMA");
    packed(isa, beta != 0.0, [m, k, n], (a, rsa, csa), (b, rsb, csb), (c, rsc, Finish::None))
}

/// Whether [`sgemm_packed_finished`] takes this product: one
/// [`packed_eligible`] takes, unless `kernels::Fast::FinishedStores` is left out.
pub fn packed_finish_eligible(m: usize, n: usize, k: usize, csc: isize) -> bool {
    crate::kernels::fast(crate::kernels::Fast::FinishedStores) && packed_eligible(m, n, k, 1.0, 0.0, csc)
}

/// [`sgemm_packed`] whose tiles finish their sums as they store them
/// (`C ← post(A·B)`, or with `add` `C ← post(C + A·B)`), as
/// [`sgemm_thin_finished`] does: the same bits as the product, then the pass.
///
/// # Safety
/// As [`sgemm_packed`], with [`packed_finish_eligible`]; `post`'s pointers
/// must cover C's columns (bias) or C's shape (mask, with its row stride).
#[allow(clippy::too_many_arguments)]
pub unsafe fn sgemm_packed_finished(
    m: usize,
    k: usize,
    n: usize,
    (a, rsa, csa): (*const f32, isize, isize),
    (b, rsb, csb): (*const f32, isize, isize),
    add: bool,
    (c, rsc): (*mut f32, isize),
    post: Finish,
) {
    assert!(packed_finish_eligible(m, n, k, 1), "sgemm_packed_finished: `packed_finish_eligible` was not checked");
    let isa = isa().expect("packed_finish_eligible holds only with a vector instruction set");
    packed(isa, add, [m, k, n], (a, rsa, csa), (b, rsb, csb), (c, rsc, post))
}

/// [`sgemm_packed`] with the instruction set chosen (the tests run each one the CPU has).
unsafe fn packed(
    isa: Isa,
    load: bool,
    [m, k, n]: [usize; 3],
    (a, rsa, csa): (*const f32, isize, isize),
    (b, rsb, csb): (*const f32, isize, isize),
    (c, rsc, post): (*mut f32, isize, Finish),
) {
    #[cfg(target_arch = "x86_64")]
    match isa {
        Isa::Avx512 => packed::gemm::<packed::Avx512>(load, m, k, n, a, rsa, csa, b, rsb, csb, c, rsc, post),
        Isa::Avx2Fma => packed::gemm::<packed_avx2::Avx2>(load, m, k, n, a, rsa, csa, b, rsb, csb, c, rsc, post),
    }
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
    // Two narrow shapes have faster forms with the same sums, element by element.
    if n <= NARROW && (LINE..=MAX_N).contains(&m) && rsa == 1 {
        return thin_transposed(isa, m, k, n, a, csa, b, rsb, csb, beta, c, rsc);
    }
    #[cfg(target_arch = "x86_64")]
    if n <= NARROW && k <= KC && csa == 1 && beta == 0.0 && m >= LINE {
        let done = match isa {
            Isa::Avx512 => avx512::narrow(m, k, n, a, rsa, b, rsb, csb, c, rsc),
            Isa::Avx2Fma => avx2::narrow(m, k, n, a, rsa, b, rsb, csb, c, rsc),
        };
        let (a, c) = (a.offset(done as isize * rsa), c.offset(done as isize * rsc));
        return thin_tiles(isa, m - done, k, n, a, rsa, csa, b, rsb, csb, beta, c, rsc);
    }
    thin_tiles(isa, m, k, n, a, rsa, csa, b, rsb, csb, beta, c, rsc)
}

/// The direct form of [`thin`]: C in tiles of up to [`MR`] rows, A's
/// elements broadcast, B's rows in vectors.
#[allow(clippy::too_many_arguments)]
unsafe fn thin_tiles(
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
    let wide = n > MAX_N;
    if k > SPAN && !wide {
        // The first span takes β; every later one is summed in a scratch C and added.
        thin_tiles(isa, m, SPAN, n, a, rsa, csa, b, rsb, csb, beta, c, rsc);
        let mut part = vec![0.0f32; m * n];
        for p0 in (SPAN..k).step_by(SPAN) {
            let (a, b) = (a.offset(p0 as isize * csa), b.offset(p0 as isize * rsb));
            thin_tiles(isa, m, SPAN.min(k - p0), n, a, rsa, csa, b, rsb, csb, 0.0, part.as_mut_ptr(), n as isize);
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
    #[cfg(target_arch = "x86_64")]
    if wide {
        debug_assert_eq!(isa, Isa::Avx512, "only AVX-512 takes wide products");
        return wide::blocked(beta != 0.0, m, k, n, a, rsa, csa, b, rsb, csb, c, rsc);
    }
    // B with contiguous rows: in place, or packed once.
    let packed: Vec<f32>;
    let (b, rsb) = if csb == 1 {
        (b, rsb)
    } else {
        packed = (0..k * n).map(|e| *b.offset((e / n) as isize * rsb + (e % n) as isize * csb)).collect();
        (packed.as_ptr(), n as isize)
    };
    blocked(isa, m, k, n, a, rsa, csa, b, rsb, beta, c, rsc, Finish::None);
}

/// Whether [`sgemm_thin_finished`] takes this `(m, k)·(k, n)` product: a
/// product [`eligible`] takes through its direct tiles (wider than the
/// narrow forms, at most [`MAX_N`] columns, k within one span), on either
/// instruction set, unless `kernels::Fast::FinishedStores` is left out.
pub fn finish_eligible(m: usize, n: usize, k: usize, rsa: isize, csb: isize, csc: isize) -> bool {
    crate::kernels::fast(crate::kernels::Fast::FinishedStores)
        && eligible(m, n, k, 1.0, rsa, csb, csc)
        && (NARROW + 1..=MAX_N).contains(&n)
        && (1..=SPAN).contains(&k)
        && m > 0
        && csb == 1
}

/// `C ← post(A·B)`, or with `add` `C ← post(C + A·B)`: each tile finishing its sums
/// as it stores them (a dense layer's bias and activation, or its
/// backward mask: [`Finish`]), in place of a second pass over C. The same
/// bits as the product followed by that element-wise pass.
///
/// # Safety
/// As [`sgemm_thin`], with [`finish_eligible`]; `post`'s pointers must
/// cover C's columns (bias) or C's shape (mask, with its row stride).
#[allow(clippy::too_many_arguments)]
pub unsafe fn sgemm_thin_finished(
    m: usize,
    k: usize,
    n: usize,
    a: *const f32,
    rsa: isize,
    csa: isize,
    b: *const f32,
    rsb: isize,
    add: bool,
    c: *mut f32,
    rsc: isize,
    post: Finish,
) {
    assert!(finish_eligible(m, n, k, rsa, 1, 1), "sgemm_thin_finished: `finish_eligible` was not checked");
    let isa = isa().expect("finish_eligible holds only with a vector instruction set");
    blocked(isa, m, k, n, a, rsa, csa, b, rsb, if add { 1.0 } else { 0.0 }, c, rsc, post)
}

/// The loops of [`thin_tiles`] once B has contiguous rows: chunks of [`MC`]
/// rows of C, each through every k block of [`KC`] in its row blocks of
/// [`MR`]. Every element of C gets the same chain of multiply-adds in any
/// such order, so the chunks change speed only, never bits.
#[allow(clippy::too_many_arguments)]
unsafe fn blocked(
    isa: Isa,
    m: usize,
    k: usize,
    n: usize,
    a: *const f32,
    rsa: isize,
    csa: isize,
    b: *const f32,
    rsb: isize,
    beta: f32,
    c: *mut f32,
    rsc: isize,
    post: Finish,
) {
    blocked_in(isa, [m, k, n], (a, rsa, csa), (b, rsb), beta, (c, rsc, post), KBlocks::Even)
}

/// The k blocks of a product: [`KC`] rows each (the last one shorter), or
/// the given lengths, each at most [`KC`] (`k_blocks.rs`: a span's blocks
/// with the rows that carry no gradient left out; an empty block is skipped).
#[derive(Clone, Copy)]
enum KBlocks<'a> {
    Even,
    Given(&'a [usize]),
}

impl<'a> KBlocks<'a> {
    /// Each non-empty block's first row and length (no allocation: this
    /// runs in every thin product).
    fn iter(self, k: usize) -> impl Iterator<Item = (usize, usize)> + 'a {
        let count = match self {
            KBlocks::Even => k.div_ceil(KC),
            KBlocks::Given(l) => l.len(),
        };
        let length = move |i: usize| match self {
            KBlocks::Even => KC.min(k - i * KC),
            KBlocks::Given(l) => l[i],
        };
        (0..count)
            .scan(0, move |p0, i| {
                let (at, kc) = (*p0, length(i));
                *p0 += kc;
                Some((at, kc))
            })
            .filter(|&(_, kc)| kc > 0)
    }
}

/// [`blocked`] over the k blocks `kb`: the first block overwrites C unless
/// β ≠ 0, and every later one adds onto it, as the blocks of a product
/// whose skipped rows were zeros would.
unsafe fn blocked_in(
    isa: Isa,
    [m, k, n]: [usize; 3],
    (a, rsa, csa): (*const f32, isize, isize),
    (b, rsb): (*const f32, isize),
    beta: f32,
    (c, rsc, post): (*mut f32, isize, Finish),
    kb: KBlocks,
) {
    let mc = if rsa == 1 { m.max(1) } else { MC };
    for i0 in (0..m).step_by(mc) {
        let chunk = i0..m.min(i0 + mc);
        for (block, (p0, kc)) in kb.iter(k).enumerate() {
            let load = block > 0 || beta != 0.0;
            let next = NextBlock::new(m, k, n, p0 + AHEAD * KC, a, rsa, csa, b, rsb);
            let (a, b) = (a.offset(p0 as isize * csa), b.offset(p0 as isize * rsb));
            let mut i = chunk.start;
            while i < chunk.end {
                next.prefetch_share(i / MR, m.div_ceil(MR));
                let rows = MR.min(chunk.end - i);
                let (ai, ci) = (a.offset(i as isize * rsa), c.offset(i as isize * rsc));
                // The finish belongs to the last k block's store.
                let post = if p0 + kc == k { post.at(i as isize, 0) } else { Finish::None };
                match isa {
                    Isa::Avx512 => avx512::row_block(load, kc, rows, n, ai, rsa, csa, b, rsb, ci, rsc, post),
                    Isa::Avx2Fma => avx2::row_block(load, kc, rows, n, ai, rsa, csa, b, rsb, ci, rsc, post),
                }
                i += rows;
            }
        }
    }
}

/// `C ← A·B + β·C` for a C of at most [`NARROW`] columns and A stored
/// transposed: the weight gradient of a narrow layer, `∂w = xᵀ·∂z` with
/// ∂z of 1 or 3 columns (the field's density and colour heads). Taken
/// straight, each k step fills one lane in 16 of four accumulators; as
/// `Cᵀ = Bᵀ·Aᵀ`, Aᵀ's rows are x's and each k step is one vector per 16
/// columns of C (about twice as fast: docs/design/kernels.md). Every element
/// of C gets the same chain of multiply-adds, block by block, as the direct
/// product, so the bits are the same.
#[allow(clippy::too_many_arguments)]
unsafe fn thin_transposed(
    isa: Isa,
    m: usize,
    k: usize,
    n: usize,
    a: *const f32,
    csa: isize,
    b: *const f32,
    rsb: isize,
    csb: isize,
    beta: f32,
    c: *mut f32,
    rsc: isize,
) {
    let at = |i: usize, j: usize| c.offset(i as isize * rsc).add(j);
    // Cᵀ, n × m; it starts as C unless β = 0 (C may be uninitialised).
    let mut t = vec![0.0f32; n * m];
    if beta != 0.0 {
        for (e, v) in t.iter_mut().enumerate() {
            *v = *at(e % m, e / m);
        }
    }
    thin_tiles(isa, n, k, m, b, csb, rsb, a, csa, 1, beta, t.as_mut_ptr(), m as isize);
    for (e, &v) in t.iter().enumerate() {
        *at(e % m, e / m) = v;
    }
}

/// The k block [`AHEAD`] blocks on, of a product whose A is stored transposed (∂W = xᵀ·∂z:
/// A's columns are the rows of x): every row block of C
/// re-reads the whole block of A and B from L1, but the first one finds it
/// in memory, and its misses, one line at a time, cost more than the block's
/// arithmetic. So each row block of C prefetches its share of a later
/// block's lines, and the first row block there finds them in cache
/// (measured: docs/design/kernels.md). Prefetching moves no
/// arithmetic: the sums are the same bits.
struct NextBlock {
    /// Lines per row of the block: of A's (m floats), then of B's (n).
    lines_a: usize,
    lines_b: usize,
    /// Rows in the block (0: nothing to fetch).
    kc: usize,
    a: *const f32,
    csa: isize,
    b: *const f32,
    rsb: isize,
}

/// How many k blocks ahead [`NextBlock`] fetches (2 beat 1: docs/design/kernels.md).
const AHEAD: usize = 2;
/// Floats in a cache line.
const LINE: usize = 16;

impl NextBlock {
    #[allow(clippy::too_many_arguments)]
    unsafe fn new(
        m: usize,
        k: usize,
        n: usize,
        p_next: usize,
        a: *const f32,
        rsa: isize,
        csa: isize,
        b: *const f32,
        rsb: isize,
    ) -> Self {
        // Only A stored transposed has a block worth fetching; a forward
        // product streams A row by row, which the hardware prefetcher
        // follows. (Fetching only up to 128 rows was much slower for ∂W of
        // the 283 → 128 layer: docs/design/kernels.md.)
        let worth = rsa == 1 && p_next < k;
        let kc = if worth { KC.min(k - p_next) } else { 0 };
        let (a, b) = if worth { (a.offset(p_next as isize * csa), b.offset(p_next as isize * rsb)) } else { (a, b) };
        NextBlock { lines_a: m.div_ceil(LINE), lines_b: n.div_ceil(LINE), kc, a, csa, b, rsb }
    }

    /// Row block `t` of `blocks` fetches its share of the block's lines.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    unsafe fn prefetch_share(&self, t: usize, blocks: usize) {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let per_row = self.lines_a + self.lines_b;
        let total = self.kc * per_row;
        let (first, end) = (total * t / blocks, total * (t + 1) / blocks);
        // Row p and line l of the share's first line, then stepped: a
        // division a line cost as much as ∂W's arithmetic on a 64-wide layer.
        let (mut p, mut l) = ((first / per_row) as isize, first % per_row);
        for _ in first..end {
            let at = if l < self.lines_a {
                self.a.offset(p * self.csa).add(l * LINE)
            } else {
                self.b.offset(p * self.rsb).add((l - self.lines_a) * LINE)
            };
            _mm_prefetch::<_MM_HINT_T0>(at as *const i8);
            l += 1;
            if l == per_row {
                (p, l) = (p + 1, 0);
            }
        }
    }
}

mod finish;
pub use finish::{Act, Post as Finish};

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512;

#[cfg(target_arch = "x86_64")]
mod avx2;

#[cfg(target_arch = "x86_64")]
mod wide;

mod k_blocks;
pub use k_blocks::{k_blocks_eligible, sgemm_thin_k_blocks};

#[cfg(target_arch = "x86_64")]
pub(crate) mod packed;

#[cfg(target_arch = "x86_64")]
mod packed_avx2;

#[cfg(test)]
mod tests;

//! The thin kernels against matrixmultiply on every path, and the narrow
//! forms against the direct tiles, bit for bit.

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
        // Row tails (m mod 6 and mod 4), every column tiling (16..128), k across KC, strided A and B, β.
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
            (300, 150, 48),
            (8, 70, 64),
            (122, 64, 64),
        ]
        .iter()
        .enumerate()
        {
            for (ta, tb, beta) in [(false, false, 0.0), (true, false, 1.0), (false, true, 0.5), (true, true, 0.0)] {
                let s = 10 * case as u64;
                let (a, b, c0) = (random(m, k, s, ta), random(k, n, s + 1, tb), random(m, n, s + 2, false));
                let want = oracle(&a, &b, beta, &c0);
                assert!(
                    eligible(m, n, k, 1.0, a.strides()[0], b.strides()[1], 1),
                    "({m}, {k}, {n}) should take the thin path"
                );
                let got = run(isa, false, &a, &b, beta, &c0);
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

/// How many rows share a tile changes no bit: the whole product equals its
/// rows computed one at a time (tiles of one row), on every instruction set.
#[test]
fn the_tile_height_changes_no_bit() {
    let Some(top) = isa() else { return };
    let isas = if top == Isa::Avx512 { vec![Isa::Avx512, Isa::Avx2Fma] } else { vec![top] };
    for isa in isas {
        let wide: &[(usize, usize, usize)] = if isa == Isa::Avx512 { &[(17, 300, 256), (8, 64, 200)] } else { &[] };
        let shapes = [(23, 200, 64), (17, 64, 128), (130, 96, 40), (11, 1100, 64)];
        for (case, &(m, k, n)) in shapes.iter().chain(wide).enumerate() {
            for ta in [false, true] {
                let s = 100 + 10 * case as u64;
                let (a, b, c0) = (random(m, k, s, ta), random(k, n, s + 1, false), random(m, n, s + 2, false));
                let whole = run(isa, false, &a, &b, 1.0, &c0);
                for i in 0..m {
                    let (ai, ci) = (a.slice(ndarray::s![i..i + 1, ..]).to_owned(), c0.slice(ndarray::s![i..i + 1, ..]));
                    let row = run(isa, false, &ai, &b, 1.0, &ci.to_owned());
                    let same = row.iter().zip(whole.row(i)).all(|(x, y)| x.to_bits() == y.to_bits());
                    assert!(same, "{isa:?} ({m}, {k}, {n}) ta {ta}: row {i} differs from its own product");
                }
            }
        }
    }
}

/// AVX-512 and AVX2 + FMA give the same bits on every thin product (at
/// most [`MAX_N`] columns): the same chain of multiply-adds per element, in
/// the same blocks and spans, whatever the lanes. The pins of
/// `tests/tests/pinned_before_redesign.rs` rest on this. Runs only where the
/// CPU has AVX-512 (AVX2 machines have one instruction set to compare).
#[test]
fn the_instruction_sets_give_the_same_bits() {
    if isa() != Some(Isa::Avx512) {
        return eprintln!("no AVX-512: one instruction set, nothing to compare");
    }
    let shapes = [(23, 200, 64), (17, 64, 128), (130, 96, 40), (11, 1100, 64), (7, 51, 3), (64, 2100, 1), (5, 9, 7)];
    for (case, &(m, k, n)) in shapes.iter().enumerate() {
        for (ta, beta) in [(false, 0.0), (true, 0.0), (false, 1.0), (true, 1.0)] {
            let s = 900 + 10 * case as u64;
            let (a, b, c0) = (random(m, k, s, ta), random(k, n, s + 1, false), random(m, n, s + 2, false));
            let (wide, narrow) =
                (run(Isa::Avx512, false, &a, &b, beta, &c0), run(Isa::Avx2Fma, false, &a, &b, beta, &c0));
            let same = wide.iter().zip(&narrow).all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "({m}, {k}, {n}) ta {ta} β {beta}: AVX-512 and AVX2 differ");
        }
    }
}

/// `thin` on `isa`, or its direct form `thin_tiles`, into a copy of `c0`.
fn run(isa: Isa, direct: bool, a: &Array2<f32>, b: &Array2<f32>, beta: f32, c0: &Array2<f32>) -> Array2<f32> {
    let mut c = c0.clone();
    let (sa, sb, n) = (a.strides(), b.strides(), b.ncols());
    let f = if direct { thin_tiles } else { thin };
    unsafe {
        f(
            isa,
            a.nrows(),
            a.ncols(),
            n,
            a.as_ptr(),
            sa[0],
            sa[1],
            b.as_ptr(),
            sb[0],
            sb[1],
            beta,
            c.as_mut_ptr(),
            n as isize,
        )
    };
    c
}

#[test]
fn the_narrow_forms_give_the_direct_tiles_bits() {
    let isas: Vec<Isa> = match isa() {
        Some(Isa::Avx512) => vec![Isa::Avx512, Isa::Avx2Fma],
        Some(Isa::Avx2Fma) => vec![Isa::Avx2Fma],
        None => return,
    };
    for isa in isas {
        // ∂w of the heads (A = xᵀ stored transposed), k across spans, every β.
        for (m, k, n) in [(64, 3000, 1), (64, 1024, 3), (16, 70, 4), (100, 65, 2)] {
            for beta in [0.0, 1.0, 0.5] {
                let (a, b, c0) = (random(m, k, 1, true), random(k, n, 2, false), random(m, n, 3, false));
                let (fast, direct) = (run(isa, false, &a, &b, beta, &c0), run(isa, true, &a, &b, beta, &c0));
                assert!(
                    fast.iter().zip(&direct).all(|(f, d)| f.to_bits() == d.to_bits()),
                    "{isa:?} ∂w ({m}, {k}, {n}) β {beta}"
                );
            }
        }
        // The heads' forward product (A's rows contiguous): row tails, k tails.
        for (m, k, n) in [(100, 64, 1), (37, 64, 3), (48, 51, 4), (16, 7, 2), (15, 64, 1), (23, 13, 3), (8, 1, 1)] {
            let (a, b, c0) = (random(m, k, 4, false), random(k, n, 5, false), random(m, n, 6, false));
            let (fast, direct) = (run(isa, false, &a, &b, 0.0, &c0), run(isa, true, &a, &b, 0.0, &c0));
            assert!(fast.iter().zip(&direct).all(|(f, d)| f.to_bits() == d.to_bits()), "{isa:?} heads ({m}, {k}, {n})");
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[test]
fn the_register_transpose_is_a_transpose() {
    if isa() != Some(Isa::Avx512) {
        return;
    }
    use std::arch::x86_64::*;
    let x: Vec<f32> = (0..256).map(|e| e as f32).collect();
    let mut out = [0.0f32; 256];
    unsafe {
        let rows: [__m512; 16] = std::array::from_fn(|i| _mm512_loadu_ps(x.as_ptr().add(16 * i)));
        for (j, col) in avx512::transpose_16x16(rows).iter().enumerate() {
            _mm512_storeu_ps(out.as_mut_ptr().add(16 * j), *col);
        }
    }
    for (i, j) in (0..16).flat_map(|i| (0..16).map(move |j| (i, j))) {
        assert_eq!(out[16 * j + i], x[16 * i + j], "element ({i}, {j})");
    }
}

#[cfg(target_arch = "x86_64")]
#[test]
fn the_avx2_register_transpose_is_a_transpose() {
    if isa().is_none() {
        return;
    }
    use std::arch::x86_64::*;
    let x: Vec<f32> = (0..64).map(|e| e as f32).collect();
    let mut out = [0.0f32; 64];
    unsafe {
        let rows: [__m256; 8] = std::array::from_fn(|i| _mm256_loadu_ps(x.as_ptr().add(8 * i)));
        for (j, col) in avx2::transpose_8x8(rows).iter().enumerate() {
            _mm256_storeu_ps(out.as_mut_ptr().add(8 * j), *col);
        }
    }
    for (i, j) in (0..8).flat_map(|i| (0..8).map(move |j| (i, j))) {
        assert_eq!(out[8 * j + i], x[8 * i + j], "element ({i}, {j})");
    }
}

#[test]
fn thin_sgemm_refuses_what_it_does_not_cover() {
    assert!(!eligible(4096, 256, 64, 1.0, 1, 1, 1), "n above MAX_N, A stored transposed");
    assert!(!eligible(4096, 4096, 1024, 1.0, 1024, 1, 1), "n above MAX_N, a large B");
    assert!(!eligible(128, 256, 1024, 1.0, 1024, 1024, 1), "n above MAX_N, B stored transposed, few rows");
    if isa() == Some(Isa::Avx512) {
        assert!(eligible(2048, 256, 256, 1.0, 256, 256, 1), "n above MAX_N, B stored transposed, a block of rows");
    }
    assert!(!eligible(64, 64, 64, 2.0, 64, 1, 1), "α ≠ 1");
    assert!(!eligible(64, 64, 64, 1.0, 64, 1, 64), "strided C columns");
    assert!(!eligible(64, 64, 1 << 20, 1.0, 1 << 20, 64, 1), "a strided B too large to pack");
    if isa() == Some(Isa::Avx2Fma) {
        assert!(!eligible(4096, 256, 256, 1.0, 256, 1, 1), "n above MAX_N without AVX-512");
    }
}

/// The wide path sums as matrixmultiply's AVX-512 kernel does, so it
/// gives its bits: k within one block and across many (up to the 16,384
/// rows of a chunk of ∂W), row and column tails, strided A and B, β.
#[test]
fn the_wide_path_gives_matrixmultiplys_bits() {
    if isa() != Some(Isa::Avx512) {
        eprintln!("no AVX-512 on this CPU: the wide path is never taken");
        return;
    }
    let shapes = [(37, 100, 200), (64, 283, 256), (50, 300, 129), (13, 512, 256), (40, 600, 300), (9, 1024, 1024)];
    for (case, &(m, k, n)) in shapes.iter().chain(&[(128, 2048, 256), (7, 16384, 130)]).enumerate() {
        for (ta, tb, beta) in [(false, false, 0.0), (true, false, 1.0), (false, true, 1.0), (true, true, 0.0)] {
            let s = 1000 + 10 * case as u64;
            let (a, b, c0) = (random(m, k, s, ta), random(k, n, s + 1, tb), random(m, n, s + 2, false));
            let (want, got) = (oracle(&a, &b, beta, &c0), run(Isa::Avx512, false, &a, &b, beta, &c0));
            let differ = got.iter().zip(&want).filter(|(g, w)| g.to_bits() != w.to_bits()).count();
            assert_eq!(differ, 0, "({m}, {k}, {n}) ta {ta} tb {tb} β {beta}: {differ} of {} elements differ", m * n);
        }
        let small_b = k * n <= wide::MAX_B;
        assert_eq!(eligible(m, n, k, 1.0, k as isize, 1, 1), small_b, "({m}, {k}, {n}) by rows");
    }
}

/// The packed path sums as matrixmultiply's kernels do, so it gives its
/// bits on every instruction set the CPU has: one k block and many, strips
/// and panels with tails (rows not a multiple of 12 or 6, columns not of
/// 32 or of 16), blocks of A and B past [`packed`]'s MC and NC (and
/// `packed_avx2`'s), every layout of A and B, β 0 and 1; and the `paper`
/// field's shapes, (2048, 256, 256) and (200, 283, 128), beside two that
/// a probe had flagged, (200, 256, 319) and (37, 256, 63).
/// (The thin path sums in its own order, so its test allows rounding.)
#[test]
fn the_packed_path_gives_matrixmultiplys_bits() {
    let isas = match isa() {
        Some(Isa::Avx512) => vec![Isa::Avx512, Isa::Avx2Fma],
        Some(Isa::Avx2Fma) => vec![Isa::Avx2Fma],
        None => return eprintln!("no AVX2 on this CPU: the packed path is never taken"),
    };
    let shapes = [
        (1, 1, 1),
        (13, 7, 45),
        (12, 256, 32),
        (25, 257, 17),
        (250, 600, 531),
        (64, 96, 1024),
        (300, 1030, 70),
        (151, 300, 1100),
        (200, 256, 319),
        (37, 256, 63),
        (200, 283, 128),
        (2048, 256, 256),
    ];
    for isa in isas {
        for (case, &(m, k, n)) in shapes.iter().enumerate() {
            for (ta, tb, beta) in [(false, false, 0.0), (true, false, 1.0), (false, true, 1.0), (true, true, 0.0)] {
                let s = 2000 + 10 * case as u64;
                let (a, b, c0) = (random(m, k, s, ta), random(k, n, s + 1, tb), random(m, n, s + 2, false));
                let mut got = c0.clone();
                let (sa, sb) = (a.strides(), b.strides());
                unsafe {
                    let (ap, bp, cp) = (a.as_ptr(), b.as_ptr(), got.as_mut_ptr());
                    let c = (cp, n as isize, Finish::None);
                    packed(isa, beta != 0.0, [m, k, n], (ap, sa[0], sa[1]), (bp, sb[0], sb[1]), c)
                };
                let want = oracle(&a, &b, beta, &c0);
                let differ = got.iter().zip(&want).filter(|(g, w)| g.to_bits() != w.to_bits()).count();
                assert_eq!(differ, 0, "{isa:?} ({m}, {k}, {n}) ta {ta} tb {tb} β {beta}: {differ} of {} differ", m * n);
            }
        }
    }
    assert!(packed_eligible(64, 1024, 96, 1.0, 0.0, 1));
    assert!(!packed_eligible(64, 1024, 96, 1.0, 0.5, 1), "β other than 0 or 1 stays with matrixmultiply");
    assert!(!packed_eligible(64, 1024, 96, 2.0, 0.0, 1), "α other than 1 stays with matrixmultiply");
    assert!(!packed_eligible(64, 1024, 0, 1.0, 0.0, 1), "an empty product stays with matrixmultiply");
}

/// `C (+)= A·B` on `isa` through the plain thin product, or with `post` through
/// the finished one; or, with `packed`, through the packed path with
/// `post` or none. C starts as `c0`, and A, B, C are contiguous but A may be
/// stored by columns.
fn product(
    (isa, packed_path): (Isa, bool),
    a: &Array2<f32>,
    b: &Array2<f32>,
    c0: &Array2<f32>,
    add: bool,
    post: Option<Finish>,
) -> Array2<f32> {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    let (mut c, sa, nn) = (c0.clone(), a.strides(), n as isize);
    let (pa, pb, pc) = (a.as_ptr(), b.as_ptr(), c.as_mut_ptr());
    let beta = if add { 1.0 } else { 0.0 };
    unsafe {
        match post {
            _ if packed_path => {
                let (a, b) = ((pa, sa[0], sa[1]), (pb, nn, 1));
                packed(isa, add, [m, k, n], a, b, (pc, nn, post.unwrap_or(Finish::None)))
            }
            None => thin(isa, m, k, n, pa, sa[0], sa[1], pb, nn, 1, beta, pc, nn),
            // `sgemm_thin_finished`'s loops, on the instruction set given.
            Some(post) => blocked(isa, m, k, n, pa, sa[0], sa[1], pb, nn, beta, pc, nn, post),
        }
    }
    c
}

/// `ops::linear`'s `epilogue` and `mask`, element by element.
fn finish_by_hand(act: Act, z: f32, bias: Option<f32>, y: f32) -> f32 {
    match (bias, act) {
        (Some(b), Act::Identity) => z + b,
        (Some(b), Act::Relu) => {
            if z + b < 0.0 {
                0.0
            } else {
                z + b
            }
        }
        (Some(b), Act::Leaky(al)) => {
            if z + b > 0.0 {
                z + b
            } else {
                al * (z + b)
            }
        }
        (None, Act::Identity) => z,
        (None, Act::Relu) => z * if y > 0.0 { 1.0 } else { 0.0 },
        (None, Act::Leaky(al)) => z * if y > 0.0 { 1.0 } else { al },
    }
}

/// The finished products (`sgemm_thin_finished`, `sgemm_packed_finished`)
/// are the product, then the element-wise pass of `ops::linear`
/// (`act(c + b)`, or `c ⊙ act′(y)`), bit for bit: every activation, with
/// NaN, ±0 and negative values where the finish branches, partial column
/// vectors, row tails of every tile, k over several blocks (the finish
/// belongs to the last one only), and onto C (`add`) as well as over it; on
/// every instruction set the CPU has, through the thin and the packed path.
#[test]
fn finished_products_are_the_product_then_the_pass() {
    let isas: Vec<Isa> = match isa() {
        Some(Isa::Avx512) => vec![Isa::Avx512, Isa::Avx2Fma],
        Some(Isa::Avx2Fma) => vec![Isa::Avx2Fma],
        None => return eprintln!("no AVX2 + FMA: the finished products are never taken"),
    };
    for isa in isas {
        finished_on(isa, false);
        finished_on(isa, true);
    }
}

fn finished_on(isa: Isa, packed_path: bool) {
    let thin_shapes =
        [(23, 64, 64, false), (17, 51, 64, false), (130, 200, 40, false), (11, 64, 100, true), (6, 7, 5, false)];
    // The packed blocks: strips of 12 or 6 rows and panels of 32 or 16
    // columns with tails, and k over two blocks of 256.
    let packed_shapes = [(151, 300, 270, false), (37, 100, 200, true), (13, 7, 45, false), (250, 600, 531, true)];
    let shapes: &[_] = if packed_path { &packed_shapes } else { &thin_shapes };
    for (case, &(m, k, n, ta)) in shapes.iter().enumerate() {
        let s = 700 + 10 * case as u64;
        let (a, b, c0) = (random(m, k, s, ta), random(k, n, s + 1, false), random(m, n, s + 4, false));
        let mut bias = random(1, n, s + 2, false).into_shape_with_order(n).unwrap();
        let mut y = random(m, n, s + 3, false);
        // Where the finishes branch: zeros of both signs and NaN.
        (bias[0], bias[n - 1]) = (f32::NAN, -0.0);
        (y[[0, 0]], y[[m - 1, n - 1]], y[[m / 2, 1]]) = (0.0, -0.0, f32::NAN);
        if packed_path {
            assert!(packed_finish_eligible(m, n, k, 1), "case {case}: ({m}, {k}, {n}) should be eligible");
        } else if !finish_eligible(m, n, k, a.strides()[0], 1, 1) {
            assert!(n <= NARROW, "case {case}: ({m}, {k}, {n}) should be eligible");
            continue;
        }
        let path = (isa, packed_path);
        for (add, act) in
            [false, true].into_iter().flat_map(|add| [Act::Identity, Act::Relu, Act::Leaky(0.2)].map(|a| (add, a)))
        {
            let plain = product(path, &a, &b, &c0, add, None);
            let what = format!("{isa:?}, packed {packed_path}, case {case}, add {add}, {act:?}");
            let got = product(path, &a, &b, &c0, add, Some(Finish::BiasAct { bias: bias.as_ptr(), act }));
            let want = ndarray::Zip::from(&plain)
                .and_broadcast(&bias)
                .map_collect(|&z, &bb| finish_by_hand(act, z, Some(bb), 0.0));
            assert!(got.iter().zip(&want).all(|(p, q)| p.to_bits() == q.to_bits()), "{what}, bias");
            let got = product(path, &a, &b, &c0, add, Some(Finish::Mask { y: y.as_ptr(), rsy: n as isize, act }));
            let want = ndarray::Zip::from(&plain).and(&y).map_collect(|&g, &yv| finish_by_hand(act, g, None, yv));
            assert!(got.iter().zip(&want).all(|(p, q)| p.to_bits() == q.to_bits()), "{what}, mask");
        }
    }
}

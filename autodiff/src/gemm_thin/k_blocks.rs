//! ∂W over one span with the rows that carry no gradient left out.
//!
//! `C = Aᵀ-stored · B` over a span of at most [`SPAN`] rows sums each
//! [`KC`]-row block of the span in registers from zero, then adds the block
//! onto C (`thin_tiles`). A row whose B row (∂z) is all zeros adds
//! `a·0 = ±0` to every sum it reaches, and a sum that starts at +0 never
//! becomes −0, so the row changes no bit of C. Leaving such rows out, and
//! keeping every other row in its own k block, gives the same bits with
//! less work: the fused trunk's backward (`ops/mlp/live.rs`) drops the
//! samples of a NeRF field whose density is clamped to zero and whose
//! compositing weight is zero, which carry no gradient at all.

use super::{blocked_in, eligible, isa, Finish, Isa, KBlocks, KC, LINE, MAX_N, NARROW, SPAN};

/// Whether [`sgemm_thin_k_blocks`] takes the ∂W of an `(m, k)·(k, n)`
/// product: one whose every span [`super::sgemm_thin`] sums by
/// [`thin_tiles`](super::thin_tiles) directly (or through its transposed form for a
/// narrow C), never through the narrow forward form.
pub fn k_blocks_eligible(m: usize, n: usize) -> bool {
    eligible(m, n, SPAN, 1.0, 1, 1, 1) && n <= MAX_N && (n > NARROW || (LINE..=MAX_N).contains(&m))
}

/// `C ← Aᵀ·B` where A `(m, k)` is stored transposed (its columns are the
/// rows of x, `csa` apart) and B `(k, n)` has contiguous rows `rsb` apart:
/// the same bits as [`super::sgemm_thin`] of the span those k rows came from,
/// the left-out rows' B rows all zeros. `blocks` are the span's k blocks
/// of [`KC`] rows, each as many rows long as it kept (0 to [`KC`]).
///
/// # Safety
/// The pointers and strides must describe valid `m × k`, `k × n` and
/// `m × n` matrices (k = Σ blocks, at least 1), C not aliasing A or B,
/// and [`k_blocks_eligible`] must hold.
#[allow(clippy::too_many_arguments)]
pub unsafe fn sgemm_thin_k_blocks(
    m: usize,
    n: usize,
    a: *const f32,
    csa: isize,
    b: *const f32,
    rsb: isize,
    c: *mut f32,
    rsc: isize,
    blocks: &[usize],
) {
    let k: usize = blocks.iter().sum();
    assert!(k > 0 && blocks.len() <= SPAN / KC && blocks.iter().all(|&kc| kc <= KC), "k blocks of one span");
    assert!(k_blocks_eligible(m, n), "sgemm_thin_k_blocks: `k_blocks_eligible` was not checked");
    let isa: Isa = isa().expect("k_blocks_eligible holds only with a vector instruction set");
    let kb = KBlocks::Given(blocks);
    if n <= NARROW {
        // `thin_transposed`: Cᵀ = Bᵀ·Aᵀ, then C.
        let mut t = vec![0.0f32; n * m];
        blocked_in(isa, [n, k, m], (b, 1, rsb), (a, csa), 0.0, (t.as_mut_ptr(), m as isize, Finish::None), kb);
        for (e, &v) in t.iter().enumerate() {
            *c.offset((e % m) as isize * rsc).add(e / m) = v;
        }
    } else {
        blocked_in(isa, [m, k, n], (a, 1, csa), (b, rsb), 0.0, (c, rsc, Finish::None), kb);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// ∂W = xᵀ·g over a span, by [`super::super::sgemm_thin`] over every row and
    /// by [`sgemm_thin_k_blocks`] over the rows whose g is not zero: the same bits.
    #[test]
    fn leaving_out_zero_rows_changes_no_bit() {
        if !k_blocks_eligible(64, 64) {
            eprintln!("no thin kernel on this CPU");
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let patterns: [&dyn Fn(usize) -> bool; 4] = [
            &|r| r % 5 != 3,           // scattered
            &|r| r < 64 || r % 3 == 0, // the first k block wholly dead
            &|r| r != 100,             // one row live
            &|r| (r / 64) % 2 == 1,    // every other k block dead
        ];
        for (m, n) in [(51, 64), (64, 64), (64, 1), (64, 3), (16, 3), (32, 16), (64, 5), (40, 128)] {
            for k in [1024, 700, 64, 130] {
                for (p, dead) in patterns.iter().enumerate() {
                    let x: Vec<f32> = (0..k * m).map(|_| rng.gen_range(-1.0..1.0)).collect();
                    let g: Vec<f32> = (0..k * n)
                        .map(|e| {
                            if dead(e / n) {
                                if e % 2 == 0 {
                                    0.0
                                } else {
                                    -0.0
                                }
                            } else {
                                rng.gen_range(-1.0..1.0)
                            }
                        })
                        .collect();
                    let live: Vec<usize> = (0..k).filter(|&r| !dead(r)).collect();
                    if live.is_empty() {
                        continue;
                    }
                    let (mut full, mut kept) = (vec![f32::NAN; m * n], vec![f32::NAN; m * n]);
                    let xc: Vec<f32> = live.iter().flat_map(|&r| x[r * m..][..m].to_vec()).collect();
                    let gc: Vec<f32> = live.iter().flat_map(|&r| g[r * n..][..n].to_vec()).collect();
                    let blocks: Vec<usize> = (0..k)
                        .step_by(KC)
                        .map(|q| live.iter().filter(|&&r| (q..q + KC).contains(&r)).count())
                        .collect();
                    unsafe {
                        let (a, b) = (x.as_ptr(), g.as_ptr());
                        super::super::sgemm_thin(
                            m,
                            k,
                            n,
                            a,
                            1,
                            m as isize,
                            b,
                            n as isize,
                            1,
                            0.0,
                            full.as_mut_ptr(),
                            n as isize,
                        );
                        sgemm_thin_k_blocks(
                            m,
                            n,
                            xc.as_ptr(),
                            m as isize,
                            gc.as_ptr(),
                            n as isize,
                            kept.as_mut_ptr(),
                            n as isize,
                            &blocks,
                        );
                    }
                    let differ = full.iter().zip(&kept).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
                    assert_eq!(differ, 0, "m {m}, n {n}, k {k}, pattern {p}");
                }
            }
        }
    }
}

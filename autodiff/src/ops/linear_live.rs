//! A wide dense layer's backward over only the rows that carry a gradient.
//!
//! In a NeRF field, a sample whose density the ReLU clamps to zero has a
//! compositing weight of exactly 0, so neither its density nor its colour
//! gets a gradient: its row of ∂z is zeros in every layer. The `paper`
//! field's layers are 256 wide, too wide for the fused trunk that leaves
//! such rows out (`ops/mlp/live.rs`), so its `linear` nodes leave them out
//! here, in the two products of the backward:
//!
//! - `∂x = ∂z·Wᵀ`: each row of ∂x is its own chain of multiply-adds, so a
//!   block of rows gathers its live rows of ∂z, takes the product over
//!   them, and puts each result back in its row. A zero row of ∂z gives
//!   `Σ ±0·w = +0` (the chain starts at +0), which the left-out rows get.
//! - `∂W = xᵀ·∂z`: the gemm paths sum each element of C over each block
//!   of [`KC`] rows from zero and add the block onto C, block after block
//!   (`matmul::GEMM_KC`), and the long product is cut into chunks of
//!   [`K_CHUNK`] rows summed in order (`matmul::gemm`). A dead row adds
//!   `a·0 = ±0` to a sum that starts at +0 and so never becomes −0: no bit
//!   changes. So each k block gathers its live rows of x and ∂z (into a
//!   buffer that stays in cache, where the packing then reads them) and
//!   adds its product onto the chunk's partial, with β = 1 after the first.
//!
//! Each block finds its live rows in the pass that masks ∂y to ∂z and sums
//! ∂b, one row at a time while the row is in L1, gathers rows by copying
//! them whole, and takes a k block of ∂W in place, dead rows and all, when
//! more than [`MAX_LIVE`] of its rows are live: copying a block costs about
//! what an eighth of its product does (`kernels::Fast::OneRowPass`; the
//! fallback is three passes over ∂z, ndarray's `select`, and every k block
//! with a dead row gathered).
//!
//! The same bits as the backward over every row (tested bit for bit). One
//! thing differs, as in the fused trunk: a gathered block's dead rows are
//! never read, so an infinite activation there no longer turns ∂W into NaN.
//! (In theory one more: a sum whose first terms underflow to −0 stays −0
//! where a dead row's +0 would make it +0. No test or fit has met it.)

use super::linear::{column_sums, mask, mask_slice, Activation, BackwardBlock, BACKWARD_ROWS};
use super::matmul::{gemm_serial, k_chunked, GEMM_KC as KC, K_CHUNK};
use crate::Float;
use ndarray::{s, Array1, Array2, ArrayView2, ArrayViewMut2, Axis};
use rayon::prelude::*;

/// A layer's gradients: ∂x if wanted, each part's ∂W if wanted, and ∂b.
pub(super) type LayerGrads<F> = (Option<Array2<F>>, Option<Vec<Array2<F>>>, Array1<F>);

/// A block of rows takes ∂x (and, in `OneRowPass`, a k block ∂W) over its
/// live rows alone when at most this share of them is live; above it,
/// gathering the rows costs about what the left-out products save. Our
/// threshold, not tuned.
const MAX_LIVE: f64 = 0.875;

/// Whether the backward of an f32 `linear` node over `rows` rows of
/// `(inputs, outputs)` leaves out its dead rows: a layer wider than the
/// thin kernels take (the fused trunk leaves out the thin ones' rows), a
/// ∂W long enough to be summed in chunks, and the kernel on
/// (`kernels::Fast::DeadRows`).
pub(super) fn applies<F: Float>(rows: usize, inputs: usize, outputs: usize) -> bool {
    F::NAME == "f32"
        && outputs > crate::gemm_thin::MAX_N
        && k_chunked(inputs, outputs, rows)
        && !crate::kernels::reference()
        && crate::kernels::fast(crate::kernels::Fast::DeadRows)
}

/// Whether the backward takes its row pass in one (`kernels::Fast::OneRowPass`).
pub(super) fn one_row_pass() -> bool {
    crate::kernels::fast(crate::kernels::Fast::OneRowPass)
}

/// The backward of `y = act([x₁ | x₂ | …]·W + b)` (one part: `act(x·W + b)`)
/// from ∂y in `dz` (masked in place to ∂z), with the rows of ∂z that are
/// all zeros left out of the products: `∂x = ∂z·Wₓᵀ` if `wx` (Wₓ: the rows
/// of W whose ∂x is wanted), each part's `∂Wᵢ = xᵢᵀ·∂z` if `want_dw`, and
/// ∂b. `one_pass`: [`one_row_pass`]. [`applies`] must hold.
pub(super) fn backward<F: Float>(
    dz: &mut Array2<F>,
    y: ArrayView2<F>,
    xs: &[ArrayView2<F>],
    wx: Option<ArrayView2<F>>,
    act: Activation,
    want_dw: bool,
    one_pass: bool,
) -> LayerGrads<F> {
    let (n, out) = dz.dim();
    let mut dx = wx.map(|w| Array2::<F>::uninit((n, w.nrows())));
    // SAFETY: MaybeUninit<F> has F's layout; every block below writes every
    // row of its ∂x (a product with β = 0, or zeros).
    let mut dx_view =
        dx.as_mut().map(|d| unsafe { ArrayViewMut2::from_shape_ptr(d.raw_dim(), d.as_mut_ptr() as *mut F) });
    let dx_blocks: Vec<Option<ArrayViewMut2<F>>> = match dx_view.as_mut() {
        Some(v) => v.axis_chunks_iter_mut(Axis(0), BACKWARD_ROWS).map(Some).collect(),
        None => (0..n.div_ceil(BACKWARD_ROWS)).map(|_| None).collect(),
    };
    let rows = dz.axis_chunks_iter_mut(Axis(0), BACKWARD_ROWS).zip(y.axis_chunks_iter(Axis(0), BACKWARD_ROWS));
    let work: Vec<_> = rows.zip(dx_blocks).enumerate().collect();
    let task = |(i, ((mut g, yb), dxb)): (usize, BackwardBlock<'_, F>)| {
        let (sums, live) = row_pass(&mut g, yb, act, one_pass);
        if let (Some(mut d), Some(w)) = (dxb, wx) {
            input_grad_block(g.view(), w.t(), &live, &mut d, one_pass);
        }
        (sums, live.into_iter().map(|r| i * BACKWARD_ROWS + r).collect::<Vec<_>>())
    };
    let partials: Vec<(Array1<F>, Vec<usize>)> = work.into_par_iter().map(task).collect();
    let mut db = Array1::zeros(out);
    for (p, _) in &partials {
        db += p;
    }
    let live: Vec<usize> = partials.into_iter().flat_map(|(_, l)| l).collect();
    let dw = want_dw.then(|| xs.iter().map(|&x| weight_grad(x, dz.view(), &live, one_pass)).collect());
    // SAFETY: every block of ∂x was written above.
    (dx.map(|d| unsafe { d.assume_init() }), dw, db)
}

/// One block's row pass: ∂y masked in place to ∂z, `Σ_rows ∂z` (∂b's
/// share) and the rows of ∂z that are not all zeros, ascending.
///
/// In `one_pass`, each row is masked, scanned and (if live) added to the
/// sums while it is in L1, so ∂z is read once instead of three times.
/// The same bits as the three passes (`mask`, the scan, `column_sums`,
/// tested): the sums add rows in the same order, and a dead row, which
/// adds ±0 to sums that start at +0 and never become −0, is skipped.
fn row_pass<F: Float>(
    g: &mut ArrayViewMut2<F>,
    y: ArrayView2<F>,
    act: Activation,
    one_pass: bool,
) -> (Array1<F>, Vec<usize>) {
    let cols = g.ncols();
    if !one_pass || cols < 2 || !g.is_standard_layout() || !y.is_standard_layout() {
        mask(g, y, act);
        let live = (0..g.nrows()).filter(|&r| g.row(r).iter().any(|&v| v != F::zero())).collect();
        return (column_sums(g.view()), live);
    }
    let (gs, ys) = (g.as_slice_mut().expect("standard layout"), y.as_slice().expect("standard layout"));
    let mut sums = vec![F::zero(); cols];
    let mut live = Vec::new();
    for (r, (row, y_row)) in gs.chunks_exact_mut(cols).zip(ys.chunks_exact(cols)).enumerate() {
        mask_slice(row, y_row, act);
        if row.iter().any(|&v| v != F::zero()) {
            sums.iter_mut().zip(row.iter()).for_each(|(s, &v)| *s += v);
            live.push(r);
        }
    }
    (Array1::from(sums), live)
}

/// The `rows` of `src`, in order: whole rows copied as slices if `fast`
/// and `src` is row-major, else ndarray's `select` (which copies a view
/// a row through `concatenate`).
fn gather_rows<F: Float>(src: ArrayView2<F>, rows: &[usize], fast: bool) -> Array2<F> {
    match src.as_slice().filter(|_| fast) {
        Some(all) => {
            let cols = src.ncols();
            let mut out = Vec::with_capacity(rows.len() * cols);
            rows.iter().for_each(|&r| out.extend_from_slice(&all[r * cols..(r + 1) * cols]));
            Array2::from_shape_vec((rows.len(), cols), out).expect("rows × cols")
        }
        None => src.select(Axis(0), rows),
    }
}

/// One block's `∂x = ∂z·Wᵀ`: over every row when most are live, else over
/// the gathered live rows, each result put back in its row and the other
/// rows +0 (what their zero ∂z gives).
fn input_grad_block<F: Float>(
    g: ArrayView2<F>,
    wt: ArrayView2<F>,
    live: &[usize],
    dx: &mut ArrayViewMut2<F>,
    one_pass: bool,
) {
    if live.len() as f64 > MAX_LIVE * g.nrows() as f64 {
        return gemm_serial(F::one(), g, wt, F::zero(), dx);
    }
    dx.fill(F::zero());
    if live.is_empty() {
        return;
    }
    let gathered = gather_rows(g, live, one_pass);
    let mut kept = Array2::<F>::zeros((live.len(), wt.ncols()));
    gemm_serial(F::one(), gathered.view(), wt, F::zero(), &mut kept.view_mut());
    for (row, &r) in kept.outer_iter().zip(live) {
        dx.row_mut(r).assign(&row);
    }
}

/// `∂W = xᵀ·∂z` over the `live` rows (ascending), the same bits as
/// `matmul::gemm` over every row: the same chunks of [`K_CHUNK`] rows,
/// summed in order, and in each chunk the same k blocks of [`KC`] rows,
/// each holding only its live rows.
fn weight_grad<F: Float>(x: ArrayView2<F>, dz: ArrayView2<F>, live: &[usize], one_pass: bool) -> Array2<F> {
    let chunks = x.nrows().div_ceil(K_CHUNK);
    let partials: Vec<Array2<F>> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let (lo, hi) = (c * K_CHUNK, ((c + 1) * K_CHUNK).min(x.nrows()));
            let rows = &live[live.partition_point(|&r| r < lo)..live.partition_point(|&r| r < hi)];
            chunk_weight_grad(x, dz, lo..hi, rows, one_pass)
        })
        .collect();
    let mut sum = partials[0].clone();
    for p in &partials[1..] {
        sum += p;
    }
    sum
}

/// One chunk's partial `xᵀ·∂z` over its live `rows`, k block by k block
/// (a block of every row, or in `one_pass` of more than [`MAX_LIVE`], read
/// in place, dead rows and all; any other gathered first).
fn chunk_weight_grad<F: Float>(
    x: ArrayView2<F>,
    dz: ArrayView2<F>,
    chunk: std::ops::Range<usize>,
    rows: &[usize],
    one_pass: bool,
) -> Array2<F> {
    let mut partial = Array2::<F>::zeros((x.ncols(), dz.ncols()));
    let mut first = true;
    for q0 in chunk.clone().step_by(KC) {
        let q1 = (q0 + KC).min(chunk.end);
        let block = &rows[rows.partition_point(|&r| r < q0)..rows.partition_point(|&r| r < q1)];
        if block.is_empty() {
            continue;
        }
        let beta = if first { F::zero() } else { F::one() };
        first = false;
        let whole = block.len() == q1 - q0 || (one_pass && block.len() as f64 > MAX_LIVE * (q1 - q0) as f64);
        if whole {
            let (xb, gb) = (x.slice(s![q0..q1, ..]), dz.slice(s![q0..q1, ..]));
            gemm_serial(F::one(), xb.t(), gb, beta, &mut partial.view_mut());
        } else {
            let (xb, gb) = (gather_rows(x, block, one_pass), gather_rows(dz, block, one_pass));
            gemm_serial(F::one(), xb.t(), gb.view(), beta, &mut partial.view_mut());
        }
    }
    partial
}

#[cfg(test)]
mod tests {
    use super::super::linear::mask_sums_and_input_grad;
    use super::super::matmul::matmul2;
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Which rows of ∂y are zeros (given the row, and a draw in [0, 1)).
    type Dead = fn(usize, f64) -> bool;

    /// The backward over the live rows against the backward over every row
    /// (`linear`'s own row pass and `matmul2` for ∂W): the same bits in ∂x,
    /// ∂W and ∂b, on layers wide and narrow, with rows dead at random (k
    /// blocks mostly dead, and mostly live), in
    /// runs as a NeRF field's empty space gives, in whole k blocks and a
    /// whole chunk, and none or all of them, their zeros of either sign.
    #[test]
    fn leaving_out_dead_rows_changes_no_bit() {
        let patterns: [(&str, Dead); 9] = [
            ("30 % at random", |_, u| u < 0.3),
            ("5 % at random", |_, u| u < 0.05),
            ("90 % at random", |_, u| u < 0.9),
            ("runs of a ray's samples", |r, _| (r / 192) % 5 < 3 && r % 192 < 150),
            ("every other k block", |r, _| (r / KC).is_multiple_of(2)),
            ("the first chunk", |r, _| r < K_CHUNK),
            ("a backward block and one row", |r, _| (2048..4096).contains(&r) || r == 5),
            ("none", |_, _| false),
            ("all", |_, _| true),
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for (inputs, outputs, act, which) in [
            (256, 256, Activation::Relu, &[0usize, 1, 3, 5][..]),
            (130, 129, Activation::Relu, &[0, 1, 2, 3, 4, 5, 6, 7, 8][..]),
            (63, 200, Activation::Identity, &[1, 3, 4][..]),
        ] {
            let rows = 33_100;
            assert!(applies::<f32>(rows, inputs, outputs), "{inputs} → {outputs}");
            let x = Array2::from_shape_fn((rows, inputs), |_| rng.gen_range(-1.0f32..1.0));
            let w = Array2::from_shape_fn((inputs, outputs), |_| rng.gen_range(-0.2f32..0.2));
            let y = Array2::from_shape_fn((rows, outputs), |_| rng.gen_range(-0.5f32..1.0).max(0.0));
            for &p in which {
                let (name, dead) = patterns[p];
                let dy = Array2::from_shape_fn((rows, outputs), |(r, c)| match dead(r, rng.gen()) {
                    true if c % 2 == 0 => -0.0,
                    true => 0.0,
                    false => rng.gen_range(-1.0f32..1.0),
                });
                let mut all = dy.clone();
                let (dx_all, db_all) = mask_sums_and_input_grad(&mut all, y.view(), w.view(), act, true);
                let (dx_all, dw_all) = (dx_all.unwrap(), matmul2(x.t(), all.view()));
                for one_pass in [true, false] {
                    let mut kept = dy.clone();
                    let (dx, dw, db) = backward(&mut kept, y.view(), &[x.view()], Some(w.view()), act, true, one_pass);
                    let dw = dw.map(|mut d| d.remove(0));
                    let same =
                        |a: &Array2<f32>, b: &Array2<f32>| a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits());
                    let case = format!("{inputs} → {outputs}, {name}, one pass {one_pass}");
                    assert!(same(&dx_all, &dx.unwrap()), "∂x, {case}");
                    assert!(same(&dw_all, &dw.unwrap()), "∂W, {case}");
                    assert!(db_all.iter().zip(&db).all(|(a, b)| a.to_bits() == b.to_bits()), "∂b, {case}");
                    assert!(same(&all, &kept), "∂z, {case}");
                }
            }
        }
    }

    /// The one row pass against its three passes, and the copied gather
    /// against `select`: the same bits in ∂z, ∂b's sums and the live rows,
    /// for every activation, with dead rows of ±0, and NaN, ∞ and huge terms, alone in a row or not.
    #[test]
    fn the_one_row_pass_equals_its_three_passes() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        let specials = [f32::NAN, f32::INFINITY, -f32::INFINITY, 3e38, -0.0, 0.0];
        for act in [Activation::Identity, Activation::Relu, Activation::LeakyRelu(0.2), Activation::Sigmoid] {
            for (rows, cols) in [(2048, 256), (301, 129), (7, 2)] {
                let y = Array2::from_shape_fn((rows, cols), |_| rng.gen_range(-0.5f32..1.0).max(0.0));
                let dy = Array2::from_shape_fn((rows, cols), |(r, c)| match (r % 4, rng.gen_range(0..50)) {
                    (0, _) => [0.0, -0.0][c % 2],
                    (2, _) if c == 0 => specials[r / 4 % specials.len()],
                    (2, _) => 0.0,
                    (1, 0) => specials[rng.gen_range(0..specials.len())],
                    _ => rng.gen_range(-1e4f32..1e4),
                });
                let (mut once, mut thrice) = (dy.clone(), dy);
                let (sums, live) = row_pass(&mut once.view_mut(), y.view(), act, true);
                let (sums3, live3) = row_pass(&mut thrice.view_mut(), y.view(), act, false);
                let bits = |a: &[f32]| a.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                let case = format!("{act:?}, {rows} × {cols}");
                assert_eq!(bits(once.as_slice().unwrap()), bits(thrice.as_slice().unwrap()), "∂z, {case}");
                assert_eq!(bits(sums.as_slice().unwrap()), bits(sums3.as_slice().unwrap()), "∂b, {case}");
                assert_eq!(live, live3, "live rows, {case}");
                assert!(live.len() < rows && !live.is_empty(), "{case}: both kinds of rows");
                let copied = gather_rows(once.view(), &live, true);
                assert_eq!(
                    bits(copied.as_slice().unwrap()),
                    bits(gather_rows(once.view(), &live, false).as_slice().unwrap())
                );
            }
        }
    }

    /// Without ∂x (a layer on the encoding), and the path's conditions: f64,
    /// a thin layer and a short batch keep the backward over every row.
    #[test]
    fn the_path_applies_to_long_wide_f32_layers_only() {
        assert!(applies::<f32>(65_536, 256, 256) && applies::<f32>(196_608, 63, 256));
        assert!(!applies::<f64>(65_536, 256, 256), "f64 keeps matrixmultiply's own loops");
        assert!(!applies::<f32>(65_536, 256, 128), "128 columns: the fused trunk's");
        assert!(!applies::<f32>(8192, 256, 256), "a short ∂W is not summed in chunks");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let (rows, inputs, outputs) = (40_000, 63, 256);
        let x = Array2::from_shape_fn((rows, inputs), |_| rng.gen_range(-1.0f32..1.0));
        let w = Array2::from_shape_fn((inputs, outputs), |_| rng.gen_range(-0.2f32..0.2));
        let y = Array2::from_shape_fn((rows, outputs), |_| rng.gen_range(-0.5f32..1.0).max(0.0));
        let dy = Array2::from_shape_fn((rows, outputs), |(r, _)| if r % 3 == 0 { rng.gen() } else { 0.0 });
        let (mut all, mut kept) = (dy.clone(), dy);
        let (_, db_all) = mask_sums_and_input_grad(&mut all, y.view(), w.view(), Activation::Relu, false);
        let (dx, dw, db) = backward(&mut kept, y.view(), &[x.view()], None, Activation::Relu, true, true);
        assert!(dx.is_none());
        let dw = dw.map(|mut d| d.remove(0));
        let dw_all = matmul2(x.t(), all.view());
        assert!(dw_all.iter().zip(&dw.unwrap()).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(db_all.iter().zip(&db).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

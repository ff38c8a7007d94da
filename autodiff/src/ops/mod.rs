//! Ops: one family a file, each with its forward, its backward, the formula
//! and its derivative in the doc comment, and its tests beside it.
//!
//! Every op is a method on [`Tape`](crate::Tape) that computes its value and
//! records a backward closure. Shape errors panic at once with the op's name
//! and both shapes (`#[track_caller]` points at the caller's line): they are
//! programming errors; user input is validated before it reaches an op.

pub mod activation;
pub mod batchnorm;
pub mod binary;
pub mod conv;
mod conv_gather;
pub mod cumsum;
pub mod encoding;
pub mod hashgrid;
pub mod linear;
mod linear_cat;
mod linear_live;
pub mod loss;
pub mod matmul;
pub mod mlp;
pub mod reduce;
pub mod sample;
pub mod shape;
pub mod unary;
pub mod volume;

use crate::check::suite::Case;
use crate::float::Float;

/// Every op file's gradient-check cases: a new op file is listed here once,
/// beside its `mod` line, and a test fails for any op without a case.
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    [
        activation::gradcheck_cases,
        batchnorm::gradcheck_cases,
        binary::gradcheck_cases,
        conv::gradcheck_cases,
        cumsum::gradcheck_cases,
        encoding::gradcheck_cases,
        hashgrid::gradcheck_cases,
        linear::gradcheck_cases,
        linear_cat::gradcheck_cases,
        mlp::gradcheck_cases,
        loss::gradcheck_cases,
        matmul::gradcheck_cases,
        reduce::gradcheck_cases,
        sample::gradcheck_cases,
        shape::gradcheck_cases,
        unary::gradcheck_cases,
        volume::gradcheck_cases,
    ]
    .iter()
    .flat_map(|f| f())
    .collect()
}
use ndarray::{ArrayD, Axis, IxDyn, Zip};

/// Arrays at least this large are processed in parallel (rayon); below it
/// the task overhead costs more than it saves.
pub(crate) const PAR_MIN: usize = 1 << 15;

/// A fresh vector of `len` values, cut into `chunk`-long pieces that
/// `fill(i, piece)` writes in parallel; each piece arrives zeroed.
///
/// Why not `vec![0; len]`: once glibc keeps freed buffers
/// ([`crate::set_threads`]), that is one serial memset on the calling thread
/// while the workers wait: 5–6 % of W3's samples on 2 threads. Here each
/// worker zeroes the piece it is about to write, while it is in its cache.
pub(crate) fn par_filled<F: Float>(len: usize, chunk: usize, fill: impl Fn(usize, &mut [F]) + Sync) -> Vec<F> {
    // SAFETY: each piece is zeroed whole before `fill` sees it, and
    // MaybeUninit<F> has F's layout, so the cast reads initialised values.
    unsafe {
        par_written(len, chunk, |i, piece| {
            piece.iter_mut().for_each(|e| _ = e.write(F::zero()));
            fill(i, &mut *(piece as *mut [std::mem::MaybeUninit<F>] as *mut [F]));
        })
    }
}

/// [`par_filled`] for fills that write every element of their piece: no
/// zeroing pass first.
///
/// # Safety
/// `fill` gets its piece uninitialised and must `write` every element of it.
pub(crate) unsafe fn par_written<F: Float>(
    len: usize,
    chunk: usize,
    fill: impl Fn(usize, &mut [std::mem::MaybeUninit<F>]) + Sync,
) -> Vec<F> {
    use rayon::prelude::*;
    let mut v: Vec<F> = Vec::with_capacity(len);
    v.spare_capacity_mut()[..len].par_chunks_mut(chunk.max(1)).enumerate().for_each(|(i, piece)| fill(i, piece));
    // SAFETY: the pieces cover all `len` elements, and each `fill` writes
    // every element of its piece (the caller's contract).
    unsafe { v.set_len(len) };
    v
}

/// A copy of `a`, made by the workers in pieces when it is large: a
/// parameter's value onto the tape each step (W3's weights are 2.7 MB), not
/// one serial copy on the calling thread while the workers wait.
pub(crate) fn par_clone<F: Float>(a: &ArrayD<F>) -> ArrayD<F> {
    match a.as_slice() {
        Some(src) if src.len() >= PAR_MIN => {
            // SAFETY: every element of each piece is written.
            let v = unsafe {
                par_written(src.len(), PAR_MIN, |i, piece| {
                    piece.iter_mut().zip(&src[i * PAR_MIN..]).for_each(|(d, &s)| _ = d.write(s));
                })
            };
            ArrayD::from_shape_vec(a.raw_dim(), v).expect("same shape")
        }
        _ => a.clone(),
    }
}

/// numpy broadcasting: align shapes on the right, a 1 stretches.
#[track_caller]
pub(crate) fn broadcast_shape(op: &str, a: &[usize], b: &[usize]) -> Vec<usize> {
    let n = a.len().max(b.len());
    let mut out = vec![0; n];
    for i in 0..n {
        let da = if i + a.len() >= n { a[i + a.len() - n] } else { 1 };
        let db = if i + b.len() >= n { b[i + b.len() - n] } else { 1 };
        out[i] = match (da, db) {
            (x, y) if x == y => x,
            (1, y) => y,
            (x, 1) => x,
            _ => panic!("{op}: cannot broadcast shapes {a:?} and {b:?}"),
        };
    }
    out
}

/// The adjoint of broadcasting `shape` up to `g.shape()`: sums `g` over the
/// axes broadcasting added or stretched, so the gradient has the input's shape.
/// Reads `g` in place (a copy only when the shapes already agree; see
/// [`sum_into_shape`] to avoid that one).
pub(crate) fn sum_to_shape<F: Float>(g: &ArrayD<F>, shape: &[usize]) -> ArrayD<F> {
    if g.shape() == shape {
        return g.clone();
    }
    let lead = g.ndim() - shape.len();
    // Borrowed until the first sum, so `g` itself is never copied.
    let mut out = ndarray::CowArray::from(g.view());
    for _ in 0..lead {
        out = out.sum_axis(Axis(0)).into();
    }
    for (ax, &d) in shape.iter().enumerate() {
        if d == 1 && out.shape()[ax] != 1 {
            out = out.sum_axis(Axis(ax)).insert_axis(Axis(ax)).into();
        }
    }
    out.into_owned()
}

/// [`sum_to_shape`] taking the gradient by value: no copy when the shapes agree.
pub(crate) fn sum_into_shape<F: Float>(g: ArrayD<F>, shape: &[usize]) -> ArrayD<F> {
    if g.shape() == shape {
        g
    } else {
        sum_to_shape(&g, shape)
    }
}

/// `g ← f(g, x)` in place, with `x` broadcast to `g`'s shape (in parallel when large).
pub(crate) fn zip_assign<F: Float>(g: &mut ArrayD<F>, x: &ArrayD<F>, f: impl Fn(F, F) -> F + Sync + Send) {
    let xv = x.broadcast(g.raw_dim()).expect("checked broadcast");
    if g.len() >= PAR_MIN {
        Zip::from(g).and(&xv).par_for_each(|g, &x| *g = f(*g, x));
    } else {
        Zip::from(g).and(&xv).for_each(|g, &x| *g = f(*g, x));
    }
}

/// `f` applied elementwise, in parallel for large arrays.
pub(crate) fn map<F: Float>(x: &ArrayD<F>, f: impl Fn(F) -> F + Sync + Send) -> ArrayD<F> {
    if x.len() >= PAR_MIN {
        Zip::from(x).par_map_collect(|&v| f(v))
    } else {
        x.mapv(f)
    }
}

/// `f(a, b)` elementwise over two arrays of one shape, in parallel when large.
pub(crate) fn zip_map<F: Float>(a: &ArrayD<F>, b: &ArrayD<F>, f: impl Fn(F, F) -> F + Sync + Send) -> ArrayD<F> {
    if a.len() >= PAR_MIN {
        Zip::from(a).and(b).par_map_collect(|&x, &y| f(x, y))
    } else {
        Zip::from(a).and(b).map_collect(|&x, &y| f(x, y))
    }
}

/// `f(a, b)` elementwise with numpy broadcasting to `shape`.
pub(crate) fn broadcast_zip<F: Float>(
    op: &str,
    a: &ArrayD<F>,
    b: &ArrayD<F>,
    f: impl Fn(F, F) -> F + Sync + Send,
) -> ArrayD<F> {
    let shape = broadcast_shape(op, a.shape(), b.shape());
    if a.shape() == b.shape() {
        return zip_map(a, b, f);
    }
    let av = a.broadcast(IxDyn(&shape)).expect("checked broadcast");
    let bv = b.broadcast(IxDyn(&shape)).expect("checked broadcast");
    let n: usize = shape.iter().product();
    if n >= PAR_MIN {
        Zip::from(&av).and(&bv).par_map_collect(|&x, &y| f(x, y))
    } else {
        Zip::from(&av).and(&bv).map_collect(|&x, &y| f(x, y))
    }
}

/// Normalises a possibly negative axis.
#[track_caller]
pub(crate) fn axis_index(op: &str, axis: isize, ndim: usize) -> usize {
    let a = if axis < 0 { axis + ndim as isize } else { axis };
    assert!(a >= 0 && (a as usize) < ndim, "{op}: axis {axis} out of range for {ndim}-D input");
    a as usize
}

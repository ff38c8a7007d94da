//! Shape ops: reshape, permute/transpose, broadcast_to, concat, slice,
//! index_select. All are linear maps that move elements around; each
//! backward is the adjoint map (inverse reshape, inverse permutation, sum
//! over broadcast axes, split, zero-padded embed, scatter-add).

use super::{axis_index, broadcast_shape, sum_to_shape};
use crate::check::suite::{u, Case};
use crate::{Float, Tape, Var};
use ndarray::{ArrayD, Axis, IxDyn};

/// Rows of this many elements or more are copied in parallel.
fn rows_per_task(width: usize) -> usize {
    (super::PAR_MIN / width.max(1)).max(1)
}

/// `parts` joined along `axis`. In row-major order each part is `outer`
/// rows (the product of the dims before `axis`) of `inner_k` elements, and
/// the output's rows are those rows side by side, so the join is one
/// `copy_from_slice` per part and row, rows in parallel.
/// `ndarray::concatenate` walks a middle axis element by element on one
/// thread: 12.9 % of W2's samples on 2 threads, all on the calling thread.
/// `tests::concat_and_slice_match_ndarray` checks it against that oracle.
fn concat_rows<F: Float>(parts: &[ndarray::ArrayViewD<'_, F>], axis: usize) -> ArrayD<F> {
    let mut shape = parts[0].shape().to_vec();
    shape[axis] = parts.iter().map(|p| p.shape()[axis]).sum();
    let outer: usize = shape[..axis].iter().product();
    let std: Vec<_> = parts.iter().map(|p| p.as_standard_layout()).collect();
    let slices: Vec<&[F]> = std.iter().map(|p| p.as_slice().expect("standard layout")).collect();
    let inner: Vec<usize> = slices.iter().map(|p| p.len().checked_div(outer).unwrap_or(0)).collect();
    let width: usize = inner.iter().sum();
    let rows = rows_per_task(width);
    let y = super::par_filled(outer * width, rows * width, |task, out| {
        for (r, row) in out.chunks_exact_mut(width).enumerate() {
            let i = task * rows + r;
            let mut at = 0;
            for (p, &w) in slices.iter().zip(&inner) {
                row[at..at + w].copy_from_slice(&p[i * w..][..w]);
                at += w;
            }
        }
    });
    ArrayD::from_shape_vec(IxDyn(&shape), y).expect("sized")
}

/// The block `range` of `g` along `axis` as a fresh array: concat's
/// adjoint, with the same rows (`concat_rows`).
fn block_rows<F: Float>(g: &ArrayD<F>, axis: usize, range: std::ops::Range<usize>) -> ArrayD<F> {
    let gs = g.as_standard_layout();
    let gs = gs.as_slice().expect("standard layout");
    let mut shape = g.shape().to_vec();
    let after: usize = shape[axis + 1..].iter().product();
    let outer: usize = shape[..axis].iter().product();
    let (width, w, start) = (shape[axis] * after, range.len() * after, range.start * after);
    shape[axis] = range.len();
    let rows = rows_per_task(w);
    let y = super::par_filled(outer * w, rows * w, |task, out| {
        for (r, row) in out.chunks_exact_mut(w.max(1)).enumerate() {
            row.copy_from_slice(&gs[(task * rows + r) * width + start..][..w]);
        }
    });
    ArrayD::from_shape_vec(IxDyn(&shape), y).expect("sized")
}

/// `g` put at `range` along `axis` in zeros of `shape`: [`block_rows`]'s
/// adjoint, row by row (ndarray's strided assign into an `IxDyn` array
/// walks it element by element, which is slow: docs/design/kernels.md).
fn embed_rows<F: Float>(g: &ArrayD<F>, shape: &[usize], axis: usize, range: std::ops::Range<usize>) -> ArrayD<F> {
    let gs = g.as_standard_layout();
    let gs = gs.as_slice().expect("standard layout");
    let after: usize = shape[axis + 1..].iter().product();
    let outer: usize = shape[..axis].iter().product();
    let (width, w, start) = (shape[axis] * after, range.len() * after, range.start * after);
    let rows = rows_per_task(width);
    let y = super::par_filled(outer * width, rows * width, |task, out| {
        for (r, row) in out.chunks_exact_mut(width.max(1)).enumerate() {
            row[start..start + w].copy_from_slice(&gs[(task * rows + r) * w..][..w]);
        }
    });
    ArrayD::from_shape_vec(IxDyn(shape), y).expect("sized")
}

impl<F: Float> Tape<F> {
    /// Same elements in row-major order, new shape; ∂x = reshape(∂y, x.shape).
    #[track_caller]
    pub fn reshape(&mut self, x: Var, shape: &[usize]) -> Var {
        let xv = self.value(x);
        assert!(
            xv.len() == shape.iter().product::<usize>(),
            "reshape: cannot reshape {:?} ({} elements) into {shape:?}",
            xv.shape(),
            xv.len()
        );
        let y = xv.as_standard_layout().into_owned().into_shape_with_order(IxDyn(shape)).expect("element counts agree");
        let v = self.push("reshape", y, &[x], |c| {
            let g = c.grad.as_standard_layout().into_owned();
            vec![Some(g.into_shape_with_order(IxDyn(c.inputs[0].shape())).expect("same count"))]
        });
        self.with_graph_rule(v, |t, c| {
            let shape = t.shape(c.inputs[0]).to_vec();
            vec![Some(t.reshape(c.grad, &shape))]
        })
    }

    /// Reorders axes: `y.shape[i] = x.shape[perm[i]]`; ∂x = permute(∂y, perm⁻¹).
    #[track_caller]
    pub fn permute(&mut self, x: Var, perm: &[usize]) -> Var {
        let xv = self.value(x);
        let mut seen = perm.to_vec();
        seen.sort_unstable();
        assert!(
            seen == (0..xv.ndim()).collect::<Vec<_>>(),
            "permute: {perm:?} is not a permutation of the axes of {:?}",
            xv.shape()
        );
        let y = xv.view().permuted_axes(IxDyn(perm)).as_standard_layout().into_owned();
        let mut inverse = vec![0; perm.len()];
        for (i, &p) in perm.iter().enumerate() {
            inverse[p] = i;
        }
        let inv = inverse.clone();
        let v = self.push("permute", y, &[x], move |c| {
            vec![Some(c.grad.view().permuted_axes(IxDyn(&inverse)).as_standard_layout().into_owned())]
        });
        self.with_graph_rule(v, move |t, c| vec![Some(t.permute(c.grad, &inv))])
    }

    /// Swaps two axes.
    #[track_caller]
    pub fn transpose(&mut self, x: Var, a: usize, b: usize) -> Var {
        let mut perm: Vec<usize> = (0..self.value(x).ndim()).collect();
        perm.swap(a, b);
        self.permute(x, &perm)
    }

    /// numpy `broadcast_to`; ∂x = ∂y summed over the broadcast axes.
    #[track_caller]
    pub fn broadcast_to(&mut self, x: Var, shape: &[usize]) -> Var {
        let xs = self.value(x).shape().to_vec();
        let out = broadcast_shape("broadcast_to", &xs, shape);
        assert!(out == shape, "broadcast_to: cannot broadcast {xs:?} to {shape:?}");
        let y = self.value(x).broadcast(IxDyn(shape)).expect("checked").to_owned();
        let v = self.push("broadcast_to", y, &[x], |c| vec![Some(sum_to_shape(&c.grad, c.inputs[0].shape()))]);
        self.with_graph_rule(v, |t, c| {
            let shape = t.shape(c.inputs[0]).to_vec();
            vec![Some(t.sum_to_shape(c.grad, &shape))]
        })
    }

    /// Joins arrays along `axis`; ∂xₖ is the matching block of ∂y.
    #[track_caller]
    pub fn concat(&mut self, xs: &[Var], axis: usize) -> Var {
        assert!(!xs.is_empty(), "concat: no inputs");
        let views: Vec<_> = xs.iter().map(|&v| self.value(v).view()).collect();
        let first = views[0].shape().to_vec();
        assert!(axis < first.len(), "concat: axis {axis} out of range for shape {first:?}");
        for v in &views {
            let ok = v.ndim() == first.len()
                && v.shape().iter().zip(&first).enumerate().all(|(i, (a, b))| i == axis || a == b);
            assert!(ok, "concat: shapes {first:?} and {:?} differ off axis {axis}", v.shape());
        }
        let y = concat_rows(&views, axis);
        let sizes: Vec<usize> = views.iter().map(|v| v.shape()[axis]).collect();
        let blocks = sizes.clone();
        let v = self.push("concat", y, xs, move |c| {
            let mut start = 0;
            sizes
                .iter()
                .enumerate()
                .map(|(k, &n)| {
                    let s = start;
                    start += n;
                    c.needs_grad[k].then(|| block_rows(&c.grad, axis, s..s + n))
                })
                .collect()
        });
        self.with_graph_rule(v, move |t, c| {
            let mut start = 0;
            let mut out = Vec::with_capacity(blocks.len());
            for (k, &n) in blocks.iter().enumerate() {
                out.push(c.needs_grad[k].then(|| t.slice(c.grad, axis as isize, start, start + n)));
                start += n;
            }
            out
        })
    }

    /// `y = x[start..end]` along `axis`; ∂x is ∂y embedded in zeros.
    #[track_caller]
    pub fn slice(&mut self, x: Var, axis: isize, start: usize, end: usize) -> Var {
        let xv = self.value(x);
        let ax = axis_index("slice", axis, xv.ndim());
        assert!(
            start <= end && end <= xv.shape()[ax],
            "slice: range {start}..{end} out of bounds for axis {ax} of {:?}",
            xv.shape()
        );
        let y = block_rows(xv, ax, start..end);
        let v =
            self.push("slice", y, &[x], move |c| vec![Some(embed_rows(&c.grad, c.inputs[0].shape(), ax, start..end))]);
        // The embedding in zeros, as a concat with constant zero blocks.
        self.with_graph_rule(v, move |t, c| {
            let shape = t.shape(c.inputs[0]).to_vec();
            let mut parts = Vec::new();
            for (lo, hi) in [(0, start), (start, end), (end, shape[ax])] {
                if (lo, hi) == (start, end) {
                    parts.push(c.grad);
                } else if hi > lo {
                    let mut s = shape.clone();
                    s[ax] = hi - lo;
                    parts.push(t.constant(ArrayD::zeros(s)));
                }
            }
            vec![Some(t.concat(&parts, ax))]
        })
    }

    /// Gathers `indices` along `axis` (rows, for axis 0); repeats allowed.
    /// ∂x is a scatter-add of ∂y into those positions.
    #[track_caller]
    pub fn index_select(&mut self, x: Var, axis: usize, indices: &[usize]) -> Var {
        let xv = self.value(x);
        assert!(axis < xv.ndim(), "index_select: axis {axis} out of range for {:?}", xv.shape());
        let n = xv.shape()[axis];
        if let Some(&bad) = indices.iter().find(|&&i| i >= n) {
            panic!("index_select: index {bad} out of range for axis {axis} of {:?}", xv.shape());
        }
        let y = xv.select(Axis(axis), indices);
        let idx = indices.to_vec();
        self.push("index_select", y, &[x], move |c| {
            let mut g = ArrayD::zeros(c.inputs[0].shape());
            for (k, &i) in idx.iter().enumerate() {
                let mut dst = g.index_axis_mut(Axis(axis), i);
                dst += &c.grad.index_axis(Axis(axis), k);
            }
            vec![Some(g)]
        })
    }

    /// The adjoint of [`Tape::index_select`] on rows: an `(n, …)` array of
    /// zeros with row `indices[k]` set to row k of `x` (indices distinct).
    /// Sparse sampling puts the field's outputs at its live samples back
    /// into every ray's sample grid this way; the skipped samples stay 0.
    /// ∂x is the gather `∂y[indices]`.
    #[track_caller]
    pub fn scatter_rows(&mut self, x: Var, indices: &[usize], n: usize) -> Var {
        let xv = self.value(x);
        assert!(
            xv.ndim() >= 1 && xv.shape()[0] == indices.len(),
            "scatter_rows: {} indices for {:?}",
            indices.len(),
            xv.shape()
        );
        let mut shape = xv.shape().to_vec();
        shape[0] = n;
        let mut y = ArrayD::zeros(shape);
        let mut seen = vec![false; n];
        for (k, &i) in indices.iter().enumerate() {
            assert!(i < n && !seen[i], "scatter_rows: index {i} repeated or out of range for {n} rows");
            seen[i] = true;
            y.index_axis_mut(Axis(0), i).assign(&xv.index_axis(Axis(0), k));
        }
        let idx = indices.to_vec();
        self.push("scatter_rows", y, &[x], move |c| vec![Some(c.grad.select(Axis(0), &idx))])
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![
        Case::new("reshape", vec![u(&[2, 6], 36)], |t, v| t.reshape(v[0], &[3, 2, 2])),
        Case::new("permute", vec![u(&[2, 3, 4], 37)], |t, v| t.permute(v[0], &[1, 2, 0])),
        Case::new("transpose", vec![u(&[3, 4], 38)], |t, v| t.transpose(v[0], 0, 1)),
        Case::new("broadcast_to", vec![u(&[3, 1], 39)], |t, v| t.broadcast_to(v[0], &[2, 3, 4])),
        Case::new("concat", vec![u(&[2, 3], 40), u(&[2, 2], 41)], |t, v| t.concat(&[v[0], v[1]], 1)),
        Case::new("slice", vec![u(&[4, 5], 42)], |t, v| t.slice(v[0], 1, 1, 4)),
        Case::new("index_select", vec![u(&[5, 3], 43)], |t, v| t.index_select(v[0], 0, &[4, 0, 4, 2])),
        Case::new("scatter_rows", vec![u(&[3, 2], 44)], |t, v| t.scatter_rows(v[0], &[4, 0, 2], 6)),
    ];
    c
}

#[cfg(test)]
mod tests {
    use crate::check::{gradcheck, uniform, GradcheckOptions};

    #[test]
    fn gradcheck_shape_ops() {
        let x = uniform(&[2, 3, 4], -1.0, 1.0, 1);
        let o = GradcheckOptions::default();
        type Case = (&'static str, Box<dyn Fn(&mut crate::Tape<f64>, &[crate::Var]) -> crate::Var>);
        let cases: Vec<Case> = vec![
            ("reshape", Box::new(|t, v| t.reshape(v[0], &[4, 6]))),
            ("permute", Box::new(|t, v| t.permute(v[0], &[2, 0, 1]))),
            ("transpose", Box::new(|t, v| t.transpose(v[0], 0, 2))),
            (
                "broadcast_to",
                Box::new(|t, v| {
                    let s = t.slice(v[0], 1, 0, 1);
                    t.broadcast_to(s, &[3, 2, 5, 4])
                }),
            ),
            (
                "concat",
                Box::new(|t, v| {
                    let e = t.exp(v[0]);
                    t.concat(&[v[0], e, v[0]], 1)
                }),
            ),
            ("slice", Box::new(|t, v| t.slice(v[0], -1, 1, 3))),
            ("index_select", Box::new(|t, v| t.index_select(v[0], 2, &[3, 0, 3, 1]))),
        ];
        for (name, f) in cases {
            let r = gradcheck(|t, v| f(t, v), std::slice::from_ref(&x), &o);
            assert!(r.passed(), "{name}: {r}");
        }
    }

    /// The row-wise join and its adjoint against ndarray's element-wise
    /// oracle, on every axis, small (one task) and large (many tasks).
    #[test]
    fn concat_and_slice_match_ndarray() {
        use ndarray::{Axis, Slice};
        for (rows, seed) in [(3, 5), (4099, 6)] {
            let a = uniform(&[rows, 3, 4], -1.0, 1.0, seed).mapv(|v| v as f32);
            for axis in 0..3 {
                let mut bs = a.shape().to_vec();
                bs[axis] = 2;
                let b = uniform(&bs, -1.0, 1.0, seed + 10).mapv(|v| v as f32);
                let views = [a.view(), b.view(), a.view()];
                let ours = super::concat_rows(&views, axis);
                assert_eq!(ours, ndarray::concatenate(Axis(axis), &views).unwrap(), "axis {axis}");
                let n = a.shape()[axis];
                let block = super::block_rows(&ours, axis, n..n + 2);
                assert_eq!(block, ours.slice_axis(Axis(axis), Slice::from(n..n + 2)).to_owned(), "axis {axis}");
                let mut embedded = ndarray::ArrayD::zeros(ours.shape());
                embedded.slice_axis_mut(Axis(axis), Slice::from(n..n + 2)).assign(&block);
                assert_eq!(super::embed_rows(&block, ours.shape(), axis, n..n + 2), embedded, "axis {axis}");
            }
        }
    }

    #[test]
    fn index_select_repeats_accumulate() {
        let mut t = crate::Tape::<f64>::new();
        let x = t.leaf(ndarray::arr2(&[[1.0, 2.0], [3.0, 4.0]]).into_dyn());
        let y = t.index_select(x, 0, &[1, 1, 0]);
        let s = t.sum(y);
        let g = t.backward(s);
        assert_eq!(g.get(x).unwrap().as_slice().unwrap(), &[1.0, 1.0, 2.0, 2.0]);
    }

    #[test]
    #[should_panic(expected = "concat: shapes [2, 3] and [3, 3] differ off axis 1")]
    fn concat_shape_error() {
        let mut t = crate::Tape::<f32>::new();
        let a = t.leaf(ndarray::ArrayD::zeros(vec![2, 3]));
        let b = t.leaf(ndarray::ArrayD::zeros(vec![3, 3]));
        t.concat(&[a, b], 1);
    }
}

//! Matrix products through matrixmultiply, and the fused Linear node.
//!
//! Transposes are never copied: gemm takes row and column strides, so `Bᵀ`
//! is `B` with its two strides swapped.

use super::PAR_MIN;
use crate::check::suite::{u, Case};
use crate::check::uniform_away_from;
use crate::{Float, Tape, Var};
use ndarray::{s, Array2, ArrayD, ArrayView2, ArrayViewMut2, Axis, Ix2, Zip};
use rayon::prelude::*;

/// Products below this many multiply-adds run on one thread.
const PAR_WORK: usize = 1 << 22;
/// Long inner dimensions are cut into chunks of this length whose partial
/// products are summed in a fixed order, so results do not depend on the
/// number of threads.
const K_CHUNK: usize = 16384;

/// `C ← α·A·B + β·C` for 2-D views of any strides (no copies), parallel
/// over rayon for large products: by rows (or columns) of C, or, when the
/// inner dimension dominates (∂W = xᵀ∂z), by fixed chunks of k.
#[track_caller]
pub fn gemm<F: Float>(alpha: F, a: ArrayView2<F>, b: ArrayView2<F>, beta: F, c: &mut ArrayViewMut2<F>) {
    let (m, k) = a.dim();
    let (k2, n) = b.dim();
    assert!(
        k == k2 && c.dim() == (m, n),
        "gemm: shapes {:?} · {:?} → {:?} do not agree",
        a.shape(),
        b.shape(),
        c.shape()
    );
    if m * n * k < PAR_WORK {
        return gemm_serial(alpha, a, b, beta, c);
    }
    if k > 2 * K_CHUNK && k > 4 * m.max(n) {
        let partials: Vec<Array2<F>> = (0..k.div_ceil(K_CHUNK))
            .into_par_iter()
            .map(|i| {
                let ks = i * K_CHUNK..((i + 1) * K_CHUNK).min(k);
                let mut p = Array2::zeros((m, n));
                gemm_serial(F::one(), a.slice(s![.., ks.clone()]), b.slice(s![ks, ..]), F::zero(), &mut p.view_mut());
                p
            })
            .collect();
        let mut sum = partials[0].clone();
        for p in &partials[1..] {
            sum += p;
        }
        Zip::from(c).and(&sum).for_each(|c, &s| *c = if beta == F::zero() { alpha * s } else { beta * *c + alpha * s });
        return;
    }
    let parts = rayon::current_num_threads().max(1) * 2;
    if m >= n {
        let rows = m.div_ceil(parts).max(8);
        c.axis_chunks_iter_mut(Axis(0), rows)
            .into_par_iter()
            .zip(a.axis_chunks_iter(Axis(0), rows).into_par_iter())
            .for_each(|(mut c, a)| gemm_serial(alpha, a, b, beta, &mut c));
    } else {
        let cols = n.div_ceil(parts).max(8);
        c.axis_chunks_iter_mut(Axis(1), cols)
            .into_par_iter()
            .zip(b.axis_chunks_iter(Axis(1), cols).into_par_iter())
            .for_each(|(mut c, b)| gemm_serial(alpha, a, b, beta, &mut c));
    }
}

/// One matrixmultiply call on the current thread.
fn gemm_serial<F: Float>(alpha: F, a: ArrayView2<F>, b: ArrayView2<F>, beta: F, c: &mut ArrayViewMut2<F>) {
    let (m, k) = a.dim();
    let n = b.ncols();
    let (rsa, csa) = (a.strides()[0], a.strides()[1]);
    let (rsb, csb) = (b.strides()[0], b.strides()[1]);
    let (rsc, csc) = (c.strides()[0], c.strides()[1]);
    // SAFETY: the views guarantee valid memory for their shapes and strides;
    // `c` is a unique mutable view so it cannot alias `a` or `b`.
    unsafe { F::gemm(m, k, n, alpha, a.as_ptr(), rsa, csa, b.as_ptr(), rsb, csb, beta, c.as_mut_ptr(), rsc, csc) }
}

/// `A·B` into a new array (never zero-filled: gemm with β = 0 writes every
/// element without reading C).
pub fn matmul2<F: Float>(a: ArrayView2<F>, b: ArrayView2<F>) -> Array2<F> {
    let mut c = Array2::<F>::uninit((a.nrows(), b.ncols()));
    // SAFETY: MaybeUninit<F> has F's layout; with β = 0 matrixmultiply
    // overwrites C without reading it, so every element is initialised.
    unsafe {
        let mut view = ArrayViewMut2::from_shape_ptr(c.raw_dim(), c.as_mut_ptr() as *mut F);
        gemm(F::one(), a, b, F::zero(), &mut view);
        c.assume_init()
    }
}

/// Σ over rows, in parallel over fixed blocks of rows summed in order
/// (deterministic for any thread count).
fn column_sums<F: Float>(x: ArrayView2<F>) -> ndarray::Array1<F> {
    const ROWS: usize = 2048;
    let partials: Vec<ndarray::Array1<F>> =
        x.axis_chunks_iter(Axis(0), ROWS).into_par_iter().map(|blk| blk.sum_axis(Axis(0))).collect();
    let mut total = ndarray::Array1::zeros(x.ncols());
    for p in &partials {
        total += p;
    }
    total
}

#[track_caller]
pub(crate) fn as2<'a, F>(op: &str, x: &'a ArrayD<F>) -> ArrayView2<'a, F> {
    x.view()
        .into_dimensionality::<Ix2>()
        .unwrap_or_else(|_| panic!("{op}: expected a 2-D array, got shape {:?}", x.shape()))
}

/// The activation fused into [`Tape::linear`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Activation {
    /// y = z.
    Identity,
    /// y = max(z, 0).
    Relu,
    /// y = z for z > 0, else αz.
    LeakyRelu(f64),
    /// y = σ(z).
    Sigmoid,
}

impl Activation {
    fn apply<F: Float>(self, z: F) -> F {
        match self {
            Activation::Identity => z,
            Activation::Relu => super::activation::relu_nan_preserving(z),
            Activation::LeakyRelu(a) => {
                if z > F::zero() {
                    z
                } else {
                    F::c(a) * z
                }
            }
            Activation::Sigmoid => super::activation::stable_sigmoid(z),
        }
    }

    /// dy/dz from the output y alone (all four are monotone, so y decides).
    fn derivative_from_output<F: Float>(self, y: F) -> F {
        match self {
            Activation::Identity => F::one(),
            Activation::Relu => {
                if y > F::zero() {
                    F::one()
                } else {
                    F::zero()
                }
            }
            Activation::LeakyRelu(a) => {
                if y > F::zero() {
                    F::one()
                } else {
                    F::c(a)
                }
            }
            Activation::Sigmoid => y * (F::one() - y),
        }
    }
}

impl<F: Float> Tape<F> {
    /// `C = A·B` for 2-D arrays. ∂A = ∂C·Bᵀ, ∂B = Aᵀ·∂C (transposes by
    /// strides).
    #[track_caller]
    pub fn matmul(&mut self, a: Var, b: Var) -> Var {
        let (av, bv) = (as2("matmul", self.value(a)), as2("matmul", self.value(b)));
        assert!(av.ncols() == bv.nrows(), "matmul: inner dimensions differ: {:?} · {:?}", av.shape(), bv.shape());
        let c = matmul2(av, bv).into_dyn();
        let v = self.push("matmul", c, &[a, b], |c| {
            let (a, b, g) = (as2("matmul", c.inputs[0]), as2("matmul", c.inputs[1]), as2("matmul", &c.grad));
            vec![
                c.needs_grad[0].then(|| matmul2(g, b.t()).into_dyn()),
                c.needs_grad[1].then(|| matmul2(a.t(), g).into_dyn()),
            ]
        });
        self.with_graph_rule(v, |t, c| {
            let (a, b) = (c.inputs[0], c.inputs[1]);
            let ga = c.needs_grad[0].then(|| {
                let bt = t.transpose(b, 0, 1);
                t.matmul(c.grad, bt)
            });
            let gb = c.needs_grad[1].then(|| {
                let at = t.transpose(a, 0, 1);
                t.matmul(at, c.grad)
            });
            vec![ga, gb]
        })
    }

    /// Fused dense layer `y = act(x·W + b)`, x `(n, in)`, W `(in, out)`,
    /// b `(out)`. One node instead of three: the bias is written into the
    /// output before gemm accumulates onto it (β = 1), the activation runs in
    /// place, and backward needs only y:
    /// `∂z = ∂y ⊙ act′(y)`, `∂W = xᵀ∂z`, `∂b = Σₙ ∂z`, `∂x = ∂z·Wᵀ`.
    /// Its oracle is the composed `act(add(matmul(x, W), b))` (see tests).
    #[track_caller]
    pub fn linear(&mut self, x: Var, w: Var, b: Var, act: Activation) -> Var {
        let (xv, wv) = (as2("linear", self.value(x)), as2("linear", self.value(w)));
        let bv = self.value(b);
        assert!(
            xv.ncols() == wv.nrows() && bv.shape() == [wv.ncols()],
            "linear: shapes x {:?}, W {:?}, b {:?} do not agree",
            xv.shape(),
            wv.shape(),
            bv.shape()
        );
        let bias = bv.view().into_dimensionality::<ndarray::Ix1>().expect("1-D");
        let bias = bias.as_slice().expect("contiguous bias");
        let mut y = matmul2(xv, wv);
        // Bias and activation in one pass over y.
        let out = y.ncols();
        let row = |r: &mut [F]| r.iter_mut().zip(bias).for_each(|(z, &b)| *z = act.apply(*z + b));
        let ys = y.as_slice_mut().expect("fresh array is contiguous");
        if ys.len() >= PAR_MIN {
            ys.par_chunks_mut(out * 64).for_each(|blk| blk.chunks_mut(out).for_each(row));
        } else {
            ys.chunks_mut(out).for_each(row);
        }
        let v = self.push("linear", y.into_dyn(), &[x, w, b], move |c| {
            let xv = as2("linear", c.inputs[0]);
            let wv = as2("linear", c.inputs[1]);
            // ∂z = ∂y ⊙ act′(y), in place in the owned cotangent.
            let mut dz = c.grad.into_dimensionality::<Ix2>().expect("2-D");
            if !dz.is_standard_layout() {
                dz = dz.as_standard_layout().into_owned();
            }
            if act != Activation::Identity {
                let ys = c.output.as_slice().expect("linear output is contiguous");
                let dzs = dz.as_slice_mut().expect("contiguous");
                let f = |(g, &y): (&mut F, &F)| *g *= act.derivative_from_output(y);
                if dzs.len() >= PAR_MIN {
                    dzs.par_chunks_mut(1 << 14)
                        .zip(ys.par_chunks(1 << 14))
                        .for_each(|(g, y)| g.iter_mut().zip(y).for_each(f));
                } else {
                    dzs.iter_mut().zip(ys).for_each(f);
                }
            }
            let dx = c.needs_grad[0].then(|| matmul2(dz.view(), wv.t()).into_dyn());
            let dw = c.needs_grad[1].then(|| matmul2(xv.t(), dz.view()).into_dyn());
            let db = c.needs_grad[2].then(|| column_sums(dz.view()).into_dyn());
            vec![dx, dw, db]
        });
        self.with_graph_rule(v, move |t, c| t.linear_graph_rule(c, act))
    }

    /// Linear's backward in tape ops: `∂z = ḡ ⊙ act′(y)` (a constant mask
    /// for the piecewise-linear activations, `y(1 − y)` from the output node
    /// for the sigmoid), then `∂x = ∂z·Wᵀ`, `∂W = xᵀ·∂z`, `∂b = Σₙ ∂z`.
    fn linear_graph_rule(&mut self, c: &crate::GraphCtx<'_>, act: Activation) -> Vec<Option<Var>> {
        let (x, w) = (c.inputs[0], c.inputs[1]);
        let dz = match act {
            Activation::Identity => c.grad,
            Activation::Sigmoid => {
                let one_minus = self.rsub_scalar(F::one(), c.output);
                let d = self.mul(c.output, one_minus);
                self.mul(c.grad, d)
            }
            Activation::Relu | Activation::LeakyRelu(_) => {
                let mask = self.value(c.output).mapv(|y| act.derivative_from_output(y));
                let mask = self.constant(mask);
                self.mul(c.grad, mask)
            }
        };
        let dx = c.needs_grad[0].then(|| {
            let wt = self.transpose(w, 0, 1);
            self.matmul(dz, wt)
        });
        let dw = c.needs_grad[1].then(|| {
            let xt = self.transpose(x, 0, 1);
            self.matmul(xt, dz)
        });
        let db = c.needs_grad[2].then(|| self.sum_axes(dz, &[0], false));
        vec![dx, dw, db]
    }
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![Case::new("matmul", vec![u(&[5, 4], 30), u(&[4, 3], 31)], |t, v| t.matmul(v[0], v[1]))];
    for (name, act) in [
        ("linear (identity)", Activation::Identity),
        ("linear (relu)", Activation::Relu),
        ("linear (leaky 0.2)", Activation::LeakyRelu(0.2)),
        ("linear (sigmoid)", Activation::Sigmoid),
    ] {
        c.push(Case::new(
            name,
            vec![u(&[6, 4], 64), u(&[4, 3], 65), uniform_away_from(&[3], -0.5, 0.5, &[0.0], 0.05, 66)],
            move |t, v| t.linear(v[0], v[1], v[2], act),
        ));
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, max_abs_diff, uniform, uniform_away_from, GradcheckOptions};

    #[test]
    fn gradcheck_matmul() {
        let a = uniform(&[4, 3], -1.0, 1.0, 1);
        let b = uniform(&[3, 5], -1.0, 1.0, 2);
        let r = gradcheck(|t, v| t.matmul(v[0], v[1]), &[a, b], &GradcheckOptions::default());
        assert!(r.passed(), "{r}");
    }

    #[test]
    fn gemm_handles_transposed_views_without_copies() {
        let a = uniform(&[5, 3], -1.0, 1.0, 3).into_dimensionality::<Ix2>().unwrap();
        let b = uniform(&[5, 4], -1.0, 1.0, 4).into_dimensionality::<Ix2>().unwrap();
        let fast = matmul2(a.t(), b.view());
        let slow = a.t().to_owned().dot(&b);
        for (x, y) in fast.iter().zip(slow.iter()) {
            approx::assert_abs_diff_eq!(x, y, epsilon = 1e-14);
        }
    }

    #[test]
    fn gradcheck_fused_linear_every_activation() {
        for act in [Activation::Identity, Activation::Relu, Activation::LeakyRelu(0.2), Activation::Sigmoid] {
            let x = uniform(&[6, 4], -1.0, 1.0, 5);
            let w = uniform(&[4, 3], -1.0, 1.0, 6);
            let b = uniform_away_from(&[3], -0.5, 0.5, &[0.0], 1e-2, 7);
            let r = gradcheck(|t, v| t.linear(v[0], v[1], v[2], act), &[x, w, b], &GradcheckOptions::default());
            assert!(r.passed(), "{act:?}: {r}");
        }
    }

    /// The fused node against its slow composed oracle: same values, same
    /// gradients.
    #[test]
    fn fused_linear_matches_composed_oracle() {
        let x = uniform(&[7, 5], -1.0, 1.0, 8);
        let w = uniform(&[5, 4], -1.0, 1.0, 9);
        let b = uniform(&[4], -1.0, 1.0, 10);
        let cot = uniform(&[7, 4], -1.0, 1.0, 11);
        let run = |fused: bool| {
            let mut t = Tape::<f64>::new();
            let (xv, wv, bv) = (t.leaf(x.clone()), t.leaf(w.clone()), t.leaf(b.clone()));
            let y = if fused {
                t.linear(xv, wv, bv, Activation::LeakyRelu(0.2))
            } else {
                let z = t.matmul(xv, wv);
                let z = t.add(z, bv);
                t.leaky_relu(z, 0.2)
            };
            let yv = t.value(y).clone();
            let g = t.backward_with(y, cot.clone());
            (yv, [xv, wv, bv].map(|v| g.get(v).unwrap().clone()))
        };
        let (y1, g1) = run(true);
        let (y2, g2) = run(false);
        assert!(max_abs_diff(&y1, &y2) < 1e-14);
        for (a, b) in g1.iter().zip(g2.iter()) {
            assert!(max_abs_diff(a, b) < 1e-13);
        }
    }

    #[test]
    #[should_panic(expected = "matmul: inner dimensions differ: [2, 3] · [4, 5]")]
    fn matmul_shape_error_names_both_shapes() {
        let mut t = Tape::<f32>::new();
        let a = t.leaf(ndarray::ArrayD::zeros(vec![2, 3]));
        let b = t.leaf(ndarray::ArrayD::zeros(vec![4, 5]));
        t.matmul(a, b);
    }
}

//! Batch normalisation over every axis but the channel axis 1 (NCHW, or NC).
//!
//! Training (Ioffe & Szegedy 2015, eq. in Alg. 1), per channel over its
//! m = N·H·W values: μ = mean x, σ² = mean (x−μ)² (biased, two-pass),
//! x̂ = (x−μ)/√(σ²+ε), y = γx̂ + β. Backward, with g = ∂L/∂y and
//! inv = 1/√(σ²+ε):
//! `∂β = Σg`, `∂γ = Σ g·x̂`, `∂x = (γ·inv/m)·(m·g − Σg − x̂·Σ g·x̂)`.
//!
//! Evaluation uses running statistics: y = γ(x−r_μ)/√(r_σ²+ε) + β, so
//! `∂x = g·γ/√(r_σ²+ε)`. The running-statistics update (momentum, unbiased
//! variance, as PyTorch) lives in [`crate::nn::BatchNorm2d`]; the op itself
//! is pure.

use crate::check::suite::{pos, u, Case};
use crate::{Error, Float, Tape, Var};
use ndarray::{Array1, ArrayD, IxDyn};
use rayon::prelude::*;

/// The batch statistics a training-mode batch norm computed.
#[derive(Clone, Debug)]
pub struct BatchStats<F> {
    /// Per-channel batch mean.
    pub mean: Array1<F>,
    /// Per-channel biased batch variance.
    pub var: Array1<F>,
    /// Values per channel (m).
    pub count: usize,
}

/// Standard-layout NCHW data seen as planes: plane k = (n, c) has channel
/// k mod C and holds the H·W (or 1) values of that sample and channel.
struct Planes {
    channels: usize,
    size: usize,
}

impl Planes {
    fn of(shape: &[usize]) -> Self {
        Planes { channels: shape[1], size: shape[2..].iter().product() }
    }
    /// Per-channel Σ f(channel, planeₓ, planeᵧ) over two arrays of one shape.
    fn sum2<F: Float>(&self, a: &[F], b: &[F], f: impl Fn(usize, F, F) -> F + Sync) -> Array1<F> {
        let per_plane = self.per_plane(a, b, |c, x, y| x.iter().zip(y).map(|(&x, &y)| f(c, x, y)).sum());
        self.by_channel(per_plane.into_iter())
    }
    /// Two per-channel sums [`Self::sum2`] in one parallel pass: each plane
    /// is read while it is in L1 (W3's planes hold 16 or 64 values), and
    /// each sum runs over it in order, so the bits are those of two passes.
    fn sum_pair<F: Float>(
        &self,
        a: &[F],
        b: &[F],
        f: impl Fn(usize, F, F) -> F + Sync,
        h: impl Fn(usize, F, F) -> F + Sync,
    ) -> (Array1<F>, Array1<F>) {
        let per_plane = self.per_plane(a, b, |c, x, y| {
            let first: F = x.iter().zip(y).map(|(&x, &y)| f(c, x, y)).sum();
            (first, x.iter().zip(y).map(|(&x, &y)| h(c, x, y)).sum::<F>())
        });
        (self.by_channel(per_plane.iter().map(|p| p.0)), self.by_channel(per_plane.iter().map(|p| p.1)))
    }
    /// `r(channel, planeₓ, planeᵧ)` for every plane, in parallel, in plane order.
    fn per_plane<F: Float, R: Send>(&self, a: &[F], b: &[F], r: impl Fn(usize, &[F], &[F]) -> R + Sync) -> Vec<R> {
        let planes = a.par_chunks(self.size).zip(b.par_chunks(self.size)).enumerate();
        planes.map(|(k, (x, y))| r(k % self.channels, x, y)).collect()
    }
    /// Per-plane values summed into their channels, in plane order (so the
    /// result does not depend on the threads).
    fn by_channel<F: Float>(&self, per_plane: impl Iterator<Item = F>) -> Array1<F> {
        let mut out = Array1::zeros(self.channels);
        for (k, v) in per_plane.enumerate() {
            out[k % self.channels] += v;
        }
        out
    }
    /// out = f(channel, a, b) elementwise, plane by plane in parallel.
    fn map2<F: Float>(&self, a: &[F], b: &[F], f: impl Fn(usize, F, F) -> F + Sync) -> Vec<F> {
        super::par_filled(a.len(), self.size, |k, o| {
            let (x, y) = (&a[k * self.size..][..o.len()], &b[k * self.size..][..o.len()]);
            let c = k % self.channels;
            o.iter_mut().zip(x.iter().zip(y)).for_each(|(o, (&x, &y))| *o = f(c, x, y));
        })
    }
    /// x̂ = (x − μ)·inv and y = γx̂ + β in one pass: (x̂, y).
    fn normalize<F: Float>(&self, x: &[F], mean: &[F], inv: &[F], gamma: &[F], beta: &[F]) -> (Vec<F>, Vec<F>) {
        let (mut xhat, mut y) = (Vec::with_capacity(x.len()), Vec::with_capacity(x.len()));
        let planes =
            xhat.spare_capacity_mut().par_chunks_mut(self.size).zip(y.spare_capacity_mut().par_chunks_mut(self.size));
        planes.zip(x.par_chunks(self.size)).enumerate().for_each(|(k, ((xh, y), x))| {
            let c = k % self.channels;
            for ((xh, y), &x) in xh.iter_mut().zip(y.iter_mut()).zip(x) {
                let v = (x - mean[c]) * inv[c];
                xh.write(v);
                y.write(gamma[c] * v + beta[c]);
            }
        });
        // SAFETY: the planes cover all of x's length, and every element of both was written.
        unsafe {
            xhat.set_len(x.len());
            y.set_len(x.len());
        }
        (xhat, y)
    }
}

impl<F: Float> Tape<F> {
    /// Training-mode batch norm. Errors when a channel has a single value
    /// (m = 1: the variance is undefined), as PyTorch does.
    pub fn batch_norm_train(&mut self, x: Var, gamma: Var, beta: Var, eps: F) -> Result<(Var, BatchStats<F>), Error> {
        let shape = self.shape(x).to_vec();
        let ch =
            *shape.get(1).ok_or_else(|| Error::Shape(format!("batch_norm: input {shape:?} has no channel axis")))?;
        check_affine(&shape, self.shape(gamma), self.shape(beta))?;
        let m = self.value(x).len() / ch.max(1);
        if m < 2 {
            return Err(Error::Shape(format!(
                "batch_norm: expected more than 1 value per channel in training, got input {shape:?}"
            )));
        }
        let planes = Planes::of(&shape);
        // Borrowed, not copied, when x is in standard layout (it always is here).
        let xs = self.value(x).as_standard_layout();
        let xs = slice_of_cow(&xs);
        let mf = F::c(m as f64);
        // Two passes: the mean, then the variance about it (never E[x²] − E[x]²).
        let mean = planes.sum2(xs, xs, |_, x, _| x).mapv(|s| s / mf);
        let m1 = mean.as_slice().expect("fresh");
        let var = planes.sum2(xs, xs, |c, x, _| (x - m1[c]) * (x - m1[c])).mapv(|s| s / mf);
        let inv = var.mapv(|v| F::one() / (v + eps).sqrt());
        let (g, b) = (to1(self.value(gamma)), to1(self.value(beta)));
        let slices = |a: &Array1<F>| a.as_slice().expect("fresh").to_vec();
        let (xhat, y) = planes.normalize(xs, m1, &slices(&inv), &slices(&g), &slices(&b));
        let y = ArrayD::from_shape_vec(IxDyn(&shape), y).expect("sized");
        let stats = BatchStats { mean, var, count: m };
        let v = self.push("batch_norm_train", y, &[x, gamma, beta], move |c| {
            let gy = c.grad.as_standard_layout();
            let gs = slice_of_cow(&gy);
            let (sum_g, sum_gx) = planes.sum_pair(gs, &xhat, |_, g, _| g, |_, g, xh| g * xh);
            let dx = c.needs_grad[0].then(|| {
                let gamma = to1(c.inputs[1]);
                let k: Vec<F> = (0..planes.channels).map(|ch| gamma[ch] * inv[ch] / mf).collect();
                let d = planes.map2(gs, &xhat, |ch, g, xh| k[ch] * (mf * g - sum_g[ch] - xh * sum_gx[ch]));
                ArrayD::from_shape_vec(IxDyn(c.inputs[0].shape()), d).expect("sized")
            });
            vec![dx, c.needs_grad[1].then(|| sum_gx.into_dyn()), c.needs_grad[2].then(|| sum_g.into_dyn())]
        });
        // Second order through the composed form (the same function, op by op).
        let v = self.with_graph_rule(v, move |t, c| {
            t.grad_of_composed(c, |t, v| t.batch_norm_train_composed(v[0], v[1], v[2], eps))
        });
        Ok((v, stats))
    }

    /// Training-mode batch norm composed from elementary ops, Alg. 1 of
    /// Ioffe & Szegedy line by line: the slow oracle of the fused op and the
    /// source of its second derivatives.
    pub fn batch_norm_train_composed(&mut self, x: Var, gamma: Var, beta: Var, eps: F) -> Var {
        let shape = self.shape(x).to_vec();
        let axes: Vec<isize> = (0..shape.len() as isize).filter(|&a| a != 1).collect();
        let mu = self.mean_axes(x, &axes, true);
        let d = self.sub(x, mu);
        let d2 = self.mul(d, d);
        let var = self.mean_axes(d2, &axes, true);
        let ve = self.add_scalar(var, eps);
        let sd = self.sqrt(ve);
        let xhat = self.div(d, sd);
        let mut per_channel = vec![1; shape.len()];
        per_channel[1] = shape[1];
        let g = self.reshape(gamma, &per_channel);
        let b = self.reshape(beta, &per_channel);
        let y = self.mul(xhat, g);
        self.add(y, b)
    }

    /// Evaluation-mode batch norm with fixed running statistics.
    pub fn batch_norm_eval(
        &mut self,
        x: Var,
        gamma: Var,
        beta: Var,
        running_mean: &Array1<F>,
        running_var: &Array1<F>,
        eps: F,
    ) -> Result<Var, Error> {
        let shape = self.shape(x).to_vec();
        check_affine(&shape, self.shape(gamma), self.shape(beta))?;
        if running_mean.len() != shape[1] || running_var.len() != shape[1] {
            return Err(Error::Shape(format!(
                "batch_norm: running statistics of length {} for input {shape:?}",
                running_mean.len()
            )));
        }
        let planes = Planes::of(&shape);
        let inv = running_var.mapv(|v| F::one() / (v + eps).sqrt());
        let mean = running_mean.clone();
        let xs = self.value(x).as_standard_layout();
        let xhat = planes.map2(slice_of_cow(&xs), slice_of_cow(&xs), |c, x, _| (x - mean[c]) * inv[c]);
        let (g, b) = (to1(self.value(gamma)), to1(self.value(beta)));
        let y = ArrayD::from_shape_vec(IxDyn(&shape), planes.map2(&xhat, &xhat, |c, xh, _| g[c] * xh + b[c]))
            .expect("sized");
        Ok(self.push("batch_norm_eval", y, &[x, gamma, beta], move |c| {
            let gy = c.grad.as_standard_layout();
            let gs = slice_of_cow(&gy);
            let gamma = to1(c.inputs[1]);
            let dx = c.needs_grad[0].then(|| {
                let d = planes.map2(gs, gs, |ch, g, _| g * gamma[ch] * inv[ch]);
                ArrayD::from_shape_vec(IxDyn(c.inputs[0].shape()), d).expect("sized")
            });
            vec![
                dx,
                c.needs_grad[1].then(|| planes.sum2(gs, &xhat, |_, g, xh| g * xh).into_dyn()),
                c.needs_grad[2].then(|| planes.sum2(gs, gs, |_, g, _| g).into_dyn()),
            ]
        }))
    }
}

fn slice_of_cow<'a, F>(a: &'a ndarray::CowArray<'_, F, IxDyn>) -> &'a [F] {
    a.as_slice().expect("standard layout")
}

fn to1<F: Float>(a: &ArrayD<F>) -> Array1<F> {
    a.view().into_dimensionality().expect("1-D affine parameter").to_owned()
}

fn check_affine(x: &[usize], g: &[usize], b: &[usize]) -> Result<(), Error> {
    if x.len() < 2 || g != [x[1]] || b != [x[1]] {
        return Err(Error::Shape(format!(
            "batch_norm: input {x:?} needs gamma and beta of shape [{}], got {g:?} and {b:?}",
            x.get(1).copied().unwrap_or(0)
        )));
    }
    Ok(())
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    #[allow(unused_mut)]
    let mut c = vec![
        Case::new("batch_norm_train", vec![u(&[3, 2, 3, 3], 51), pos(&[2], 52), u(&[2], 53)], |t, v| {
            t.batch_norm_train(v[0], v[1], v[2], 1e-5).expect("valid shapes").0
        }),
        Case::new("batch_norm_train_composed", vec![u(&[3, 2, 3, 3], 51), pos(&[2], 52), u(&[2], 53)], |t, v| {
            t.batch_norm_train_composed(v[0], v[1], v[2], 1e-5)
        }),
        Case::new("batch_norm_eval", vec![u(&[3, 2, 3, 3], 54), pos(&[2], 55), u(&[2], 56)], |t, v| {
            let (rm, rv) = (Array1::from(vec![0.2, -0.1]), Array1::from(vec![0.8, 1.4]));
            t.batch_norm_eval(v[0], v[1], v[2], &rm, &rv, 1e-5).expect("valid shapes")
        }),
    ];
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, uniform, GradcheckOptions};

    #[test]
    fn gradcheck_batch_norm_train_and_eval() {
        let x = uniform(&[3, 2, 4, 3], -1.0, 1.0, 1);
        let g = uniform(&[2], 0.5, 1.5, 2);
        let b = uniform(&[2], -0.5, 0.5, 3);
        let o = GradcheckOptions::default();
        let r = gradcheck(
            |t, v| t.batch_norm_train(v[0], v[1], v[2], 1e-5).unwrap().0,
            &[x.clone(), g.clone(), b.clone()],
            &o,
        );
        assert!(r.passed(), "train: {r}");
        let rm = Array1::from(vec![0.1, -0.2]);
        let rv = Array1::from(vec![0.9, 1.3]);
        let r = gradcheck(|t, v| t.batch_norm_eval(v[0], v[1], v[2], &rm, &rv, 1e-5).unwrap(), &[x, g, b], &o);
        assert!(r.passed(), "eval: {r}");
        // 2-D (N, C) input too.
        let x2 = uniform(&[5, 2], -1.0, 1.0, 4);
        let g2 = uniform(&[2], 0.5, 1.5, 5);
        let b2 = uniform(&[2], -0.5, 0.5, 6);
        let r = gradcheck(|t, v| t.batch_norm_train(v[0], v[1], v[2], 1e-5).unwrap().0, &[x2, g2, b2], &o);
        assert!(r.passed(), "2-D: {r}");
    }

    /// Hard case: a channel whose batch variance is 0 gives x̂ = 0, y = β and
    /// a finite gradient (scaled by 1/√ε), in f32 and f64 alike.
    #[test]
    fn zero_variance_batch_is_finite() {
        fn run<F: Float>() -> (Vec<f64>, Vec<f64>) {
            let mut t = Tape::<F>::new();
            let x = t.leaf(ArrayD::from_elem(vec![4, 1, 2, 2], F::c(3.0)));
            let g = t.leaf(ArrayD::from_elem(vec![1], F::c(2.0)));
            let b = t.leaf(ArrayD::from_elem(vec![1], F::c(0.5)));
            let (y, stats) = t.batch_norm_train(x, g, b, F::c(1e-5)).unwrap();
            assert_eq!(stats.var[0], F::zero());
            let w = t.constant(uniform(&[4, 1, 2, 2], -1.0, 1.0, 9).mapv(F::c));
            let yw = t.mul(y, w);
            let s = t.sum(yw);
            let yv = t.value(y).iter().map(|v| v.f64()).collect();
            let gr = t.backward(s).get(x).unwrap().iter().map(|v| v.f64()).collect();
            (yv, gr)
        }
        let (y64, g64) = run::<f64>();
        let (y32, g32) = run::<f32>();
        assert!(y64.iter().all(|&v| v == 0.5));
        assert!(y32.iter().all(|&v| v == 0.5));
        for (a, b) in g64.iter().zip(&g32) {
            assert!(a.is_finite() && b.is_finite());
            approx::assert_relative_eq!(a, b, max_relative = 1e-3, epsilon = 1e-4);
        }
    }

    /// Hard case: batch of size 1. NCHW with H·W > 1 still has m > 1 values per
    /// channel and works; (1, C) has m = 1 and is a clear error, not NaN.
    #[test]
    fn batch_of_one() {
        let mut t = Tape::<f64>::new();
        let x = t.leaf(uniform(&[1, 2, 3, 3], -1.0, 1.0, 3));
        let g = t.leaf(ArrayD::ones(vec![2]));
        let b = t.leaf(ArrayD::zeros(vec![2]));
        let (y, _) = t.batch_norm_train(x, g, b, 1e-5).unwrap();
        assert!(t.value(y).iter().all(|v| v.is_finite()));
        let m = t.mean_axes(y, &[0, 2, 3], false);
        assert!(t.value(m).iter().all(|v| v.abs() < 1e-12));
        let x1 = t.leaf(ArrayD::ones(vec![1, 2]));
        let err = t.batch_norm_train(x1, g, b, 1e-5).unwrap_err();
        assert!(err.to_string().contains("more than 1 value per channel"), "{err}");
    }
}

//! Hard cases of the autodiff (docs/design/autodiff.md, "Hard cases"): each against
//! an f64 or exact reference, in f32 and f64 where the code is generic.

use autodiff::{Activation, Float, Tape};
use ndarray::{arr1, Array1, Array2, ArrayD};

/// ∂²f/∂x² of an elementwise f at `xs`, by Tape::grad then backward.
fn second_derivative<F: Float>(xs: &[f64], f: impl Fn(&mut Tape<F>, autodiff::Var) -> autodiff::Var) -> Vec<f64> {
    let mut t = Tape::<F>::new();
    let x = t.leaf(Array1::from(xs.iter().map(|&v| F::c(v)).collect::<Vec<_>>()).into_dyn());
    let y = f(&mut t, x);
    let s = t.sum(y);
    let g = t.grad(s, &[x]).unwrap()[0].unwrap();
    let gs = t.sum(g);
    t.backward(gs).get(x).map_or_else(|| vec![0.0; xs.len()], |h| h.iter().map(|v| v.f64()).collect())
}

fn sigmoid(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        x.exp() / (1.0 + x.exp())
    }
}

/// softplus″ = σ(1 − σ) and sigmoid″ = σ(1 − σ)(1 − 2σ) at ±1e3 and in
/// between: finite and equal to the f64 formula (0 at ±1e3, not NaN from ∞·0).
#[test]
fn second_derivatives_of_softplus_and_sigmoid_at_plus_minus_1e3() {
    let xs = [-1e3, -30.0, -1.0, 0.0, 0.5, 30.0, 1e3];
    let want_sp: Vec<f64> = xs.iter().map(|&x| sigmoid(x) * (1.0 - sigmoid(x))).collect();
    let want_sg: Vec<f64> = xs.iter().map(|&x| sigmoid(x) * (1.0 - sigmoid(x)) * (1.0 - 2.0 * sigmoid(x))).collect();
    let sp64 = second_derivative::<f64>(&xs, |t, x| t.softplus(x));
    let sp32 = second_derivative::<f32>(&xs, |t, x| t.softplus(x));
    let sg64 = second_derivative::<f64>(&xs, |t, x| t.sigmoid(x));
    let sg32 = second_derivative::<f32>(&xs, |t, x| t.sigmoid(x));
    for k in 0..xs.len() {
        for (got, want, tol) in [
            (sp64[k], want_sp[k], 1e-12),
            (sg64[k], want_sg[k], 1e-12),
            (sp32[k], want_sp[k], 1e-6),
            (sg32[k], want_sg[k], 1e-6),
        ] {
            assert!(got.is_finite() && (got - want).abs() <= tol, "x = {}: {got} vs {want}", xs[k]);
        }
    }
}

/// bce_with_logits″ = σ(1 − σ)/N stays finite at logits ±1e4, f32 and f64.
#[test]
fn second_derivative_of_bce_with_logits_at_plus_minus_1e4() {
    fn run<F: Float>() -> Vec<f64> {
        let mut t = Tape::<F>::new();
        let z = t.leaf(arr1(&[F::c(-1e4), F::c(0.0), F::c(1e4)]).into_dyn());
        let l = t.bce_with_logits(z, &ArrayD::from_elem(vec![3], F::one()));
        let g = t.grad(l, &[z]).unwrap()[0].unwrap();
        let s = t.sum(g);
        t.backward(s).get(z).unwrap().iter().map(|v| v.f64()).collect()
    }
    for h in [run::<f64>(), run::<f32>()] {
        assert_eq!(h[0], 0.0);
        assert_eq!(h[2], 0.0);
        assert!((h[1] - 0.25 / 3.0).abs() < 1e-7, "{h:?}");
    }
}

/// γ(x) at 2⁹·x for |x| near the far bound: in f32, x itself carries half an
/// ulp of error, so the phase 2⁹·x is off by up to 2⁹·ulp(x)/2 ≈ 1.2e-4 at
/// |x| = 6. The f32 encoding stays within that bound of the f64 one (no
/// worse: it must not lose more in sin itself).
#[test]
fn positional_encoding_at_2_pow_9_near_the_far_bound_in_f32() {
    let xs: Vec<f64> = (0..64).map(|k| 5.0 + k as f64 / 64.0).collect();
    let p64 = Array2::from_shape_fn((xs.len(), 1), |(i, _)| xs[i]);
    let p32 = p64.mapv(|v| v as f32);
    let (e64, e32) = (autodiff::ops::encoding::encode(p64.view(), 10), autodiff::ops::encoding::encode(p32.view(), 10));
    let ulp = |x: f32| (f32::from_bits(x.to_bits() + 1) - x) as f64;
    for (i, &x) in xs.iter().enumerate() {
        // Column 1 + 9 is sin(2⁹x) (layout: x, then sin for each frequency, then cos).
        let (a, b) = (e32[[i, 1 + 9]] as f64, e64[[i, 1 + 9]]);
        let bound = 512.0 * ulp(x as f32) / 2.0 + 512.0 * (x - x as f32 as f64).abs() + 1e-6;
        let exact_at_f32_input = (512.0 * (x as f32 as f64)).sin();
        assert!((a - exact_at_f32_input).abs() < 2e-5, "sin itself loses precision at x = {x}");
        assert!((a - b).abs() <= bound, "x = {x}: {a} vs {b}, bound {bound:e}");
    }
}

/// A sum of 65,536 f32 terms (a 256² image; ∂W's inner dimension in W1):
/// the tape's `sum` (pairwise) stays within 3e-7 relative of the f64 sum
/// and the dense layer's ∂W (gemm over fixed chunks) within 1e-5, where a
/// naive running f32 sum drifts by 6e-4.
#[test]
fn long_f32_sums_over_65536_terms() {
    let n = 65_536;
    // A constant term: a running sum rounds the same way 65,536 times.
    let vals: Vec<f64> = vec![0.1f32 as f64; n];
    let exact: f64 = vals.iter().sum();
    let v32: Vec<f32> = vals.iter().map(|&v| v as f32).collect();
    let exact32: f64 = v32.iter().map(|&v| v as f64).sum();
    let naive = v32.iter().fold(0f32, |a, &b| a + b) as f64;
    let mut t = Tape::<f32>::new();
    let x = t.leaf(Array1::from(v32.clone()).into_dyn());
    let s = t.sum(x);
    let ours = t.value(s)[[]] as f64;
    assert!((ours - exact32).abs() / exact < 3e-7, "sum: {ours} vs {exact32}");
    assert!((naive - exact32).abs() > 10.0 * (ours - exact32).abs(), "the naive sum should drift: {naive} vs {ours}");
    // ∂W = xᵀ∂z of a dense layer with 65,536 rows, one input, one output.
    let mut t = Tape::<f32>::new();
    let xv = t.leaf(Array2::from_shape_vec((n, 1), v32).unwrap().into_dyn());
    let w = t.leaf(ArrayD::from_elem(vec![1, 1], 1.0f32));
    let b = t.leaf(ArrayD::from_elem(vec![1], 0.0f32));
    let y = t.linear(xv, w, b, Activation::Identity);
    let l = t.sum(y);
    let dw = t.backward(l).get(w).unwrap()[[0, 0]] as f64;
    assert!((dw - exact32).abs() / exact < 1e-5, "∂W: {dw} vs {exact32}");
}

/// ReLU and LeakyReLU exactly at 0: value 0, derivative 0 (ReLU, as
/// PyTorch) and α (LeakyReLU: the x ≤ 0 branch), in f32 and f64.
#[test]
fn relu_and_leaky_relu_exactly_at_zero() {
    fn run<F: Float>() -> (f64, f64, f64, f64) {
        let mut t = Tape::<F>::new();
        let x = t.leaf(ArrayD::from_elem(vec![1], F::zero()));
        let r = t.relu(x);
        let l = t.leaky_relu(x, F::c(0.2));
        let (rv, lv) = (t.value(r)[[0]].f64(), t.value(l)[[0]].f64());
        let gr = t.backward(r).get(x).unwrap()[[0]].f64();
        let mut t2 = Tape::<F>::new();
        let x2 = t2.leaf(ArrayD::from_elem(vec![1], F::zero()));
        let l2 = t2.leaky_relu(x2, F::c(0.2));
        let gl = t2.backward(l2).get(x2).unwrap()[[0]].f64();
        (rv, lv, gr, gl)
    }
    for (rv, lv, gr, gl) in [run::<f64>(), run::<f32>()] {
        assert_eq!((rv, lv, gr), (0.0, 0.0, 0.0));
        assert!((gl - 0.2).abs() < 1e-7, "{gl}");
    }
}

/// Batch norm in evaluation with a running variance of 0: y = γ(x − μ)/√ε + β,
/// finite, with ∂x = γ/√ε, in f32 and f64.
#[test]
fn batch_norm_eval_with_zero_running_variance() {
    fn run<F: Float>() -> (Vec<f64>, f64) {
        let mut t = Tape::<F>::new();
        let x = t.leaf(ArrayD::from_shape_vec(vec![2, 1, 1, 2], [0.5, -0.25, 1.0, 0.0].map(F::c).to_vec()).unwrap());
        let g = t.leaf(ArrayD::from_elem(vec![1], F::c(2.0)));
        let b = t.leaf(ArrayD::from_elem(vec![1], F::c(0.1)));
        let y = t
            .batch_norm_eval(x, g, b, &Array1::from(vec![F::c(0.25)]), &Array1::from(vec![F::zero()]), F::c(1e-5))
            .unwrap();
        let vals = t.value(y).iter().map(|v| v.f64()).collect();
        let s = t.sum(y);
        (vals, t.backward(s).get(x).unwrap()[[0, 0, 0, 0]].f64())
    }
    let k = 2.0 / 1e-5f64.sqrt();
    let want: Vec<f64> = [0.5, -0.25, 1.0, 0.0].iter().map(|x| k * (x - 0.25) + 0.1).collect();
    for (tol, (vals, dx)) in [(1e-9, run::<f64>()), (1e-3, run::<f32>())] {
        for (a, b) in vals.iter().zip(&want) {
            assert!(a.is_finite() && (a - b).abs() <= tol * b.abs().max(1.0), "{a} vs {b}");
        }
        assert!((dx - k).abs() <= tol * k, "∂x {dx} vs {k}");
    }
}

//! Property tests over random shapes and values (kept away from kinks):
//! gradients match finite differences, broadcasting backward returns the
//! input's shape, backward is linear in the cotangent, im2col and col2im
//! are adjoint, the f32 forward matches the f64 forward, rows without
//! gradient change no bit of the fused trunk's gradients, and the fused
//! volume rendering equals its chain of ops.

use autodiff::check::{gradcheck, GradcheckOptions};
use autodiff::ops::conv::{col2im, im2col, ConvGeom};
use autodiff::{Activation, Tape, Var};
use ndarray::ArrayD;
use proptest::prelude::*;

/// An array of `shape` with values in [lo, hi), away from 0 by `gap`.
fn array(shape: Vec<usize>, lo: f64, hi: f64, gap: f64) -> impl Strategy<Value = ArrayD<f64>> {
    let n: usize = shape.iter().product();
    proptest::collection::vec(lo..hi, n).prop_map(move |v| {
        let v = v.into_iter().map(|x| if x.abs() < gap { gap.copysign(x) * 2.0 } else { x }).collect();
        ArrayD::from_shape_vec(shape.clone(), v).unwrap()
    })
}

fn shape(max_rank: usize) -> impl Strategy<Value = Vec<usize>> {
    proptest::collection::vec(1usize..=4, 1..=max_rank)
}

/// A shape `b` that broadcasts against `a`: a suffix of `a` with some axes set to 1.
fn broadcastable(a: Vec<usize>) -> impl Strategy<Value = (Vec<usize>, Vec<usize>)> {
    let len = a.len();
    (0..=len, proptest::collection::vec(any::<bool>(), len)).prop_map(move |(k, ones)| {
        let b: Vec<usize> = a[len - k..].iter().zip(&ones).map(|(&d, &one)| if one { 1 } else { d }).collect();
        (a.clone(), b)
    })
}

type Op = fn(&mut Tape<f64>, Var, Var) -> Var;
const BINARY: [(&str, Op); 4] = [
    ("add", |t, a, b| t.add(a, b)),
    ("sub", |t, a, b| t.sub(a, b)),
    ("mul", |t, a, b| t.mul(a, b)),
    ("div", |t, a, b| t.div(a, b)),
];

fn vjp(f: &dyn Fn(&mut Tape<f64>, &[Var]) -> Var, xs: &[ArrayD<f64>], r: &ArrayD<f64>) -> Vec<ArrayD<f64>> {
    let mut t = Tape::new();
    let vs: Vec<Var> = xs.iter().map(|x| t.leaf(x.clone())).collect();
    let y = f(&mut t, &vs);
    let g = t.backward_with(y, r.clone());
    vs.iter().zip(xs).map(|(v, x)| g.get(*v).cloned().unwrap_or_else(|| ArrayD::zeros(x.shape()))).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn binary_gradients_match_finite_differences_and_keep_input_shapes(
        (sa, sb) in shape(3).prop_flat_map(broadcastable),
        op in 0usize..4,
        seed in any::<u64>(),
    ) {
        let a = autodiff::check::uniform(&sa, -2.0, 2.0, seed);
        let b = autodiff::check::uniform(&sb, 0.5, 2.0, seed ^ 1);
        let (name, f) = BINARY[op];
        let r = gradcheck(|t, v| f(t, v[0], v[1]), &[a.clone(), b.clone()], &GradcheckOptions::default());
        prop_assert!(r.passed(), "{name} {sa:?} {sb:?}: {r}");
        let cot = autodiff::check::uniform(&broadcast(&sa, &sb), -1.0, 1.0, seed ^ 2);
        let g = vjp(&|t, v| f(t, v[0], v[1]), &[a, b], &cot);
        prop_assert_eq!(g[0].shape(), &sa[..]);
        prop_assert_eq!(g[1].shape(), &sb[..]);
    }

    #[test]
    fn unary_and_reduction_gradients_match_finite_differences(
        x in shape(3).prop_flat_map(|s| array(s, -2.0, 2.0, 1e-3)),
        which in 0usize..6,
    ) {
        let nd = x.ndim() as isize;
        let f = move |t: &mut Tape<f64>, v: &[Var]| match which {
            0 => t.sigmoid(v[0]),
            1 => t.softplus(v[0]),
            2 => t.leaky_relu(v[0], 0.2),
            3 => t.exclusive_cumsum(v[0], nd - 1),
            4 => t.mean_axes(v[0], &[0], false),
            _ => { let e = t.tanh(v[0]); t.sum_axes(e, &[nd - 1], true) }
        };
        let r = gradcheck(f, &[x], &GradcheckOptions::default());
        prop_assert!(r.passed(), "case {which}: {r}");
    }

    #[test]
    fn matmul_and_linear_gradients_match_finite_differences(
        (m, k, n) in (1usize..5, 1usize..5, 1usize..5),
        seed in any::<u64>(),
    ) {
        let x = autodiff::check::uniform(&[m, k], -1.0, 1.0, seed);
        let w = autodiff::check::uniform(&[k, n], -1.0, 1.0, seed ^ 3);
        let b = autodiff::check::uniform_away_from(&[n], -0.5, 0.5, &[0.0], 0.05, seed ^ 4);
        let r = gradcheck(|t, v| t.matmul(v[0], v[1]), &[x.clone(), w.clone()], &GradcheckOptions::default());
        prop_assert!(r.passed(), "matmul: {r}");
        let r = gradcheck(|t, v| t.linear(v[0], v[1], v[2], Activation::Sigmoid), &[x, w, b], &GradcheckOptions::default());
        prop_assert!(r.passed(), "linear: {r}");
    }

    /// vjp(α·r₁ + β·r₂) = α·vjp(r₁) + β·vjp(r₂) for a composite function.
    #[test]
    fn backward_is_linear_in_the_cotangent(
        x in shape(2).prop_flat_map(|s| array(s, -2.0, 2.0, 1e-3)),
        alpha in -3.0f64..3.0,
        beta in -3.0f64..3.0,
        seed in any::<u64>(),
    ) {
        let f = |t: &mut Tape<f64>, v: &[Var]| {
            let s = t.sigmoid(v[0]);
            let c = t.exclusive_cumsum(s, 0);
            let m = t.mul(c, v[0]);
            t.sin(m)
        };
        let r1 = autodiff::check::uniform(x.shape(), -1.0, 1.0, seed);
        let r2 = autodiff::check::uniform(x.shape(), -1.0, 1.0, seed ^ 5);
        let combined = &r1 * alpha + &r2 * beta;
        let g = vjp(&f, std::slice::from_ref(&x), &combined);
        let g1 = vjp(&f, std::slice::from_ref(&x), &r1);
        let g2 = vjp(&f, std::slice::from_ref(&x), &r2);
        let expect = &g1[0] * alpha + &g2[0] * beta;
        for (a, b) in g[0].iter().zip(expect.iter()) {
            prop_assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }

    /// ⟨im2col(x), c⟩ = ⟨x, col2im(c)⟩ for any geometry.
    #[test]
    fn im2col_and_col2im_are_adjoint(
        (n, c, h, w) in (1usize..3, 1usize..3, 1usize..7, 1usize..7),
        (k, stride, pad) in (1usize..4, 1usize..3, 0usize..3),
        seed in any::<u64>(),
    ) {
        prop_assume!(h + 2 * pad >= k && w + 2 * pad >= k);
        let g = ConvGeom { n, c, h, w, kh: k, kw: k, stride, pad };
        let x = autodiff::check::uniform(&[n, c, h, w], -1.0, 1.0, seed);
        let cols = im2col(&x, g);
        let r = autodiff::check::uniform(cols.shape(), -1.0, 1.0, seed ^ 6)
            .into_dimensionality::<ndarray::Ix2>().unwrap();
        let lhs = (&cols * &r).sum();
        let rhs = (&x * &col2im(r.view(), g)).sum();
        prop_assert!((lhs - rhs).abs() <= 1e-12 * (1.0 + lhs.abs()), "{lhs} vs {rhs}");
    }

    /// The same composite in f32 and f64 agrees to 1e-5 relative (plus
    /// 1e-6 absolute): f32 has a 6e-8 unit roundoff and this chain is short.
    #[test]
    fn f32_forward_matches_f64_forward(
        x in (1usize..6, 1usize..6).prop_flat_map(|(r, c)| array(vec![r, c], -2.0, 2.0, 1e-3)),
        seed in any::<u64>(),
    ) {
        let w = autodiff::check::uniform(&[x.shape()[1], 3], -1.0, 1.0, seed);
        fn run<F: autodiff::Float>(x: &ArrayD<f64>, w: &ArrayD<f64>) -> Vec<f64> {
            let mut t = Tape::<F>::new();
            let xv = t.constant(x.mapv(F::c));
            let wv = t.constant(w.mapv(F::c));
            let h = t.matmul(xv, wv);
            let s = t.softplus(h);
            let c = t.exclusive_cumsum(s, 1);
            let n = t.neg(c);
            let e = t.exp(n);
            let y = t.sigmoid(e);
            t.value(y).iter().map(|v| v.f64()).collect()
        }
        let a = run::<f64>(&x, &w);
        let b = run::<f32>(&x, &w);
        for (p, q) in a.iter().zip(&b) {
            prop_assert!((p - q).abs() <= 1e-6 + 1e-5 * p.abs(), "{p} vs {q}");
        }
    }
}

fn broadcast(a: &[usize], b: &[usize]) -> Vec<usize> {
    let n = a.len().max(b.len());
    (0..n)
        .map(|i| {
            let da = if i + a.len() >= n { a[i + a.len() - n] } else { 1 };
            let db = if i + b.len() >= n { b[i + b.len() - n] } else { 1 };
            da.max(db)
        })
        .collect()
}

/// The fused trunk's output gradients (∂x if `with_dx`, then each ∂W and
/// ∂b), or the chain of `linear` nodes', in f32 bits, for a cotangent that
/// is zero on the rows `dead` picks.
fn trunk_grad_bits(x: &ArrayD<f64>, layers: &[ArrayD<f64>], dead: &[bool], with_dx: bool, fused: bool) -> Vec<u32> {
    let mut t = Tape::<f32>::new();
    let x = if with_dx { t.leaf(x.mapv(|v| v as f32)) } else { t.constant(x.mapv(|v| v as f32)) };
    let params: Vec<(Var, Var)> = layers
        .iter()
        .map(|w| {
            let b = ArrayD::from_elem(vec![w.shape()[1]], 0.01f32);
            (t.leaf(w.mapv(|v| v as f32)), t.leaf(b))
        })
        .collect();
    let y = if fused {
        t.mlp(x, &params, Activation::Relu)
    } else {
        params.iter().fold(x, |h, &(w, b)| t.linear(h, w, b, Activation::Relu))
    };
    let mut cot = autodiff::check::uniform(t.shape(y), -1.0, 1.0, 3).mapv(|v| v as f32);
    for (mut row, &d) in cot.outer_iter_mut().zip(dead) {
        if d {
            row.fill(0.0);
        }
    }
    let g = t.backward_with(y, cot);
    let mut bits: Vec<u32> = Vec::new();
    if with_dx {
        bits.extend(g.get(x).unwrap().iter().map(|v| v.to_bits()));
    }
    for (w, b) in params {
        bits.extend(g.get(w).unwrap().iter().chain(g.get(b).unwrap().iter()).map(|v| v.to_bits()));
    }
    bits
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    /// Rows whose cotangent is zero, at any share and in any pattern, leave
    /// the fused trunk's gradients the chain's, bit for bit: the backward
    /// leaves those rows out (`ops/mlp/live.rs`) on more than 32,768 rows.
    #[test]
    fn rows_without_gradient_change_no_bit_of_the_trunk(
        extra in 1usize..6000,
        widths in proptest::collection::vec(8usize..=96, 3..=4),
        share in 0.0f64..1.0,
        runs in 1usize..200,
        with_dx in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let n = 32_768 + extra;
        let x = autodiff::check::uniform(&[n, widths[0]], -1.0, 1.0, seed);
        let layers: Vec<ArrayD<f64>> = widths
            .windows(2)
            .enumerate()
            .map(|(i, io)| autodiff::check::uniform(&[io[0], io[1]], -0.4, 0.4, seed ^ (i as u64 + 1)))
            .collect();
        // Runs of `runs` rows, each dead with probability `share`.
        let coin = autodiff::check::uniform(&[n.div_ceil(runs)], 0.0, 1.0, seed ^ 99);
        let dead: Vec<bool> = (0..n).map(|r| coin[[r / runs]] < share).collect();
        let fused = trunk_grad_bits(&x, &layers, &dead, with_dx, true);
        let chain = trunk_grad_bits(&x, &layers, &dead, with_dx, false);
        prop_assert_eq!(fused.len(), chain.len());
        let differ = fused.iter().zip(&chain).filter(|(a, b)| a != b).count();
        prop_assert_eq!(differ, 0, "{} of {} gradient values differ", differ, fused.len());
    }
}

/// Volume rendering's value and (∂σ, ∂rgb) for cotangent `cot` on the
/// packed `[C | a | z | w]`, fused or as the chain, in f32.
fn rendered(
    sigma: &ArrayD<f32>,
    rgb: &ArrayD<f32>,
    consts: [&ndarray::Array2<f32>; 3],
    cot: &ArrayD<f32>,
    fused: bool,
) -> Vec<f32> {
    use autodiff::ops::volume::{composed, packed};
    let [delta, depth, bg] = consts;
    let mut t = Tape::<f32>::new();
    let (s, c) = (t.leaf(sigma.clone()), t.leaf(rgb.clone()));
    let y = if fused {
        t.volume_render(s, c, delta.clone(), depth.clone(), bg.clone())
    } else {
        let (d, z) = (t.constant(delta.clone().into_dyn()), t.constant(depth.clone().into_dyn()));
        let b = bg.iter().any(|&v| v != 0.0).then(|| t.constant(bg.clone().into_dyn()));
        let parts = composed(&mut t, s, c, d, z, b);
        packed(&mut t, &parts)
    };
    let mut out: Vec<f32> = t.value(y).iter().copied().collect();
    let g = t.backward_with(y, cot.clone());
    out.extend(g.get(s).unwrap().iter().chain(g.get(c).unwrap().iter()));
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// The fused op's value and gradients equal the chain's (as numbers) for
    /// any rays, samples, share of empty and of opaque samples, background,
    /// and a cotangent on the colour alone (the pixel loss) or on every column.
    #[test]
    fn fused_volume_rendering_equals_its_chain(
        rays in 1usize..150,
        samples in 1usize..80,
        empty in 0.0f64..1.0,
        opaque in 0.0f64..0.3,
        background in 0usize..3,
        colour_only in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let u = |shape: &[usize], lo: f64, hi: f64, k: u64| autodiff::check::uniform(shape, lo, hi, seed ^ k).mapv(|v| v as f32);
        let coin = u(&[rays * samples, 1], 0.0, 1.0, 1);
        let sigma = u(&[rays * samples, 1], 0.0, 40.0, 2);
        let sigma = ndarray::Zip::from(&sigma).and(&coin).map_collect(|&s, &c| {
            if (c as f64) < empty { 0.0 } else if (c as f64) < empty + opaque { 1e6 } else { s }
        });
        let rgb = u(&[rays * samples, 3], 0.0, 1.0, 3);
        let two = |a: ArrayD<f32>| a.into_dimensionality::<ndarray::Ix2>().unwrap();
        let delta = two(u(&[rays, samples], 0.001, 0.2, 4));
        let depth = two(u(&[rays, samples], 2.0, 6.0, 5));
        let bg = match background {
            0 => ndarray::Array2::zeros((1, 3)),
            1 => two(u(&[1, 3], 0.0, 1.0, 6)),
            _ => two(u(&[rays, 3], 0.0, 1.0, 6)),
        };
        let mut cot = u(&[rays, 5 + samples], -1.0, 1.0, 7);
        if colour_only {
            cot.slice_mut(ndarray::s![.., 3..]).fill(0.0);
        }
        let fused = rendered(&sigma, &rgb, [&delta, &depth, &bg], &cot, true);
        let chain = rendered(&sigma, &rgb, [&delta, &depth, &bg], &cot, false);
        let differ = fused.iter().zip(&chain).filter(|(a, b)| a != b).count();
        prop_assert_eq!(differ, 0, "{} of {} values differ", differ, fused.len());
    }
}

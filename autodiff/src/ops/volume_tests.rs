//! The fused op against its composed oracle: equal values and gradients.

use super::*;
use crate::check::{gradcheck, GradcheckOptions};
use crate::Float;
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Which outputs the loss reads, as the renderer's callers do.
#[derive(Clone, Copy, Debug)]
enum Reads {
    /// The pixel loss: the colour only.
    Colour,
    /// A mask loss beside it: colour and opacity.
    ColourOpacity,
    /// Every column, each with its own cotangent (through the packed layout).
    Everything,
}

/// One ray batch: σ (with zeros, huge and tiny values), colours, δ (the last
/// one 1e10 on some rays, as JaxNeRF's), depths and a background.
struct Batch<F> {
    sigma: ArrayD<F>,
    rgb: ArrayD<F>,
    delta: Array2<F>,
    t: Array2<F>,
    bg: Array2<F>,
    cotangent: Array2<F>,
}

fn batch<F: Float>(r: usize, s: usize, bg_rows: usize, bg_zero: bool, seed: u64) -> Batch<F> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let f = |v: f64| F::c(v);
    let sigma = ArrayD::from_shape_simple_fn(vec![r * s, 1], || {
        f(match rng.gen_range(0..6) {
            0 | 1 => 0.0,
            2 => 1e6,
            3 => 1e-8,
            _ => rng.gen_range(0.0..30.0),
        })
    });
    let rgb = ArrayD::from_shape_simple_fn(vec![r * s, 3], || f(rng.gen_range(0.0..1.0)));
    let delta = Array2::from_shape_fn((r, s), |(i, k)| {
        f(if k + 1 == s && i % 2 == 0 { 1e10 } else { 0.05 * (1 + k % 3) as f64 })
    });
    let t = Array2::from_shape_fn((r, s), |(_, k)| f(2.0 + 0.03 * k as f64));
    let bg = Array2::from_shape_fn((bg_rows, 3), |_| f(if bg_zero { 0.0 } else { rng.gen_range(0.0..1.0) }));
    let cotangent = Array2::from_shape_fn((r, WEIGHTS + s), |_| f(rng.gen_range(-1.0..1.0)));
    Batch { sigma, rgb, delta, t, bg, cotangent }
}

/// (value `[C | a | z | w]`, ∂σ, ∂rgb) of the fused op or the oracle.
fn run<F: Float>(b: &Batch<F>, reads: Reads, fused: bool) -> (Vec<F>, Vec<F>, Vec<F>) {
    let mut tape = Tape::<F>::new();
    let sigma = tape.leaf(b.sigma.clone());
    let rgb = tape.leaf(b.rgb.clone());
    let (parts, value) = if fused {
        let v = tape.volume_render(sigma, rgb, b.delta.clone(), b.t.clone(), b.bg.clone());
        (Rendering::of_packed(&mut tape, v), v)
    } else {
        let delta = tape.constant(b.delta.clone().into_dyn());
        let t = tape.constant(b.t.clone().into_dyn());
        let bg = b.bg.iter().any(|&v| v != F::zero()).then(|| tape.constant(b.bg.clone().into_dyn()));
        let parts = composed(&mut tape, sigma, rgb, delta, t, bg);
        (parts, packed(&mut tape, &parts))
    };
    let r = b.delta.nrows();
    let g = |tape: &mut Tape<F>, cols: std::ops::Range<usize>| {
        let shape: Vec<usize> = if cols.len() == 1 { vec![r] } else { vec![r, cols.len()] };
        let block = b.cotangent.slice(ndarray::s![.., cols]).to_owned().into_shape_with_order(shape).unwrap();
        tape.constant(block)
    };
    let dot = |tape: &mut Tape<F>, x: Var, c: Var| {
        let p = tape.mul(x, c);
        tape.sum(p)
    };
    let gc = g(&mut tape, COLOUR);
    let mut loss = dot(&mut tape, parts.color, gc);
    match reads {
        Reads::Colour => {}
        Reads::ColourOpacity => {
            let ga = g(&mut tape, OPACITY..OPACITY + 1);
            let l = dot(&mut tape, parts.opacity, ga);
            loss = tape.add(loss, l);
        }
        Reads::Everything => {
            let all = tape.constant(b.cotangent.clone().into_dyn());
            loss = dot(&mut tape, value, all);
        }
    }
    let got = tape.value(value).iter().copied().collect();
    let grads = tape.backward(loss);
    let flat = |v: Var| grads.get(v).expect("a gradient").iter().copied().collect();
    (got, flat(sigma), flat(rgb))
}

/// Equal as numbers (±0 alike; NaN matches NaN).
fn assert_equal<F: Float>(what: &str, a: &[F], b: &[F]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(x == y || (x.is_nan() && y.is_nan()), "{what}[{i}]: fused {x:?}, composed {y:?}");
    }
}

fn fused_equals_composed<F: Float>() {
    for (r, s) in [(1, 1), (1, 7), (5, 64), (70, 9), (130, 64)] {
        for (bg_rows, bg_zero) in [(1, true), (1, false), (r, false)] {
            for reads in [Reads::Colour, Reads::ColourOpacity, Reads::Everything] {
                let b = batch::<F>(r, s, bg_rows, bg_zero, (r * 1000 + s) as u64);
                let what = format!("{} R={r} S={s} bg {bg_rows}×3 zero={bg_zero} {reads:?}", F::NAME);
                let (v1, s1, c1) = run(&b, reads, true);
                let (v2, s2, c2) = run(&b, reads, false);
                assert_equal(&format!("{what}: value"), &v1, &v2);
                assert_equal(&format!("{what}: ∂σ"), &s1, &s2);
                assert_equal(&format!("{what}: ∂rgb"), &c1, &c2);
                assert!(v1.iter().chain(&s1).chain(&c1).all(|v| v.is_finite()), "{what}: non-finite");
            }
        }
    }
}

#[test]
fn the_fused_op_equals_the_composed_chain_in_f32() {
    fused_equals_composed::<f32>();
}

#[test]
fn the_fused_op_equals_the_composed_chain_in_f64() {
    fused_equals_composed::<f64>();
}

/// δ and t in any memory order (a fine pass's merged depths come
/// column-major): the same values as in row-major order.
#[test]
fn column_major_spacings_and_depths_give_the_same_rendering() {
    let b = batch::<f32>(70, 9, 1, false, 3);
    let (row_major, ..) = run(&b, Reads::Everything, true);
    let column_major = |a: &Array2<f32>| a.t().as_standard_layout().into_owned().reversed_axes();
    let c = Batch { delta: column_major(&b.delta), t: column_major(&b.t), ..b };
    assert!(!c.t.is_standard_layout());
    let (got, ..) = run(&c, Reads::Everything, true);
    assert_equal("column-major δ and t", &got, &row_major);
}

/// The gradient check of the suite's case, at a batch wide enough for the
/// parallel path (≥ 64 rays).
#[test]
fn gradcheck_volume_render_over_many_rays() {
    let b = batch::<f64>(66, 3, 66, false, 5);
    // Finite differences need a smooth neighbourhood: moderate σ, no 1e10 δ.
    let sigma = crate::check::uniform(&[66 * 3, 1], 0.1, 3.0, 6);
    let delta = b.delta.mapv(|d| d.min(0.2));
    let opts = GradcheckOptions::default();
    let r = gradcheck(
        |t, v| t.volume_render(v[0], v[1], delta.clone(), b.t.clone(), b.bg.clone()),
        &[sigma, b.rgb.clone()],
        &opts,
    );
    assert!(r.passed(), "{r}");
}

#[test]
fn empty_and_opaque_rays_give_the_background_and_the_first_sample() {
    let mut tape = Tape::<f64>::new();
    let sigma = tape.leaf(ArrayD::from_shape_vec(vec![8, 1], [0.0; 4].into_iter().chain([1e3; 4]).collect()).unwrap());
    let rgb = tape.constant(ArrayD::from_elem(vec![8, 3], 0.5));
    let delta = Array2::from_elem((2, 4), 0.25);
    let t = Array2::from_shape_fn((2, 4), |(_, k)| 2.0 + k as f64);
    let bg = ndarray::arr2(&[[1.0, 0.0, 0.25]]);
    let v = tape.volume_render(sigma, rgb, delta, t, bg);
    let v = tape.value(v).view().into_dimensionality::<ndarray::Ix2>().unwrap();
    // Ray 0 sees nothing: the background, opacity 0, depth 0.
    assert_eq!(v.row(0).to_vec()[..5], [1.0, 0.0, 0.25, 0.0, 0.0]);
    // Ray 1 is solid at its first sample.
    assert!((v[[1, OPACITY]] - 1.0).abs() < 1e-12 && (v[[1, 0]] - 0.5).abs() < 1e-12);
    assert!((v[[1, DEPTH]] - 2.0).abs() < 1e-9, "depth {}", v[[1, DEPTH]]);
}

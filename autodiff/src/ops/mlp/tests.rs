use super::*;
use crate::check::{hvpcheck, uniform};
use ndarray::IxDyn;

/// Heads for a test: their widths and activations.
type HeadSpec = [(usize, Activation)];

/// The output and every gradient of the trunk (fused, or the oracle: the
/// chain of `linear` nodes, each head a `linear` node, concatenated) for
/// x `(n, widths[0])` through `widths[1..]`, then `heads`, with a random
/// cotangent that is zero on the rows `dead` picks.
fn run<F: Float>(
    (n, widths, act): (usize, &[usize], Activation),
    heads: &HeadSpec,
    fused: bool,
    seed: u64,
    dead: &dyn Fn(usize) -> bool,
) -> Vec<ArrayD<F>> {
    let cast = |a: ArrayD<f64>| a.mapv(F::c);
    let mut t = Tape::<F>::new();
    // Odd seeds make x a constant, so that no ∂x is asked for.
    let x = cast(uniform(&[n, widths[0]], -1.0, 1.0, seed));
    let x = if seed % 2 == 1 { t.constant(x) } else { t.leaf(x) };
    let mut dense = |i: u64, fan_in: usize, out: usize| {
        let w = cast(uniform(&[fan_in, out], -0.4, 0.4, seed + 1 + i));
        let b = cast(uniform(&[out], -0.1, 0.1, seed + 50 + i));
        (t.leaf(w), t.leaf(b))
    };
    let layers: Vec<(Var, Var)> = widths.windows(2).enumerate().map(|(i, io)| dense(i as u64, io[0], io[1])).collect();
    let top = *widths.last().unwrap();
    let tops: Vec<Head> = heads
        .iter()
        .enumerate()
        .map(|(j, &(out, act))| {
            let (w, b) = dense(20 + j as u64, top, out);
            Head { w, b, act }
        })
        .collect();
    let y = match (fused, tops.is_empty()) {
        (true, true) => t.mlp(x, &layers, act),
        (true, false) => t.mlp_heads(x, &layers, act, &tops),
        (false, _) => composed(&mut t, x, &layers, act, &tops),
    };
    let mut cot = cast(uniform(t.shape(y), -1.0, 1.0, seed + 99));
    for (r, mut row) in cot.outer_iter_mut().enumerate() {
        if dead(r) {
            row.fill(F::zero());
        }
    }
    let mut out = vec![t.value(y).clone()];
    let g = t.backward_with(y, cot);
    out.extend(g.get(x).cloned());
    for (w, b) in layers.into_iter().chain(tops.iter().map(|h| (h.w, h.b))) {
        out.extend([g.get(w).unwrap().clone(), g.get(b).unwrap().clone()]);
    }
    out
}

fn same_bits<F: Float>(a: &[ArrayD<F>], b: &[ArrayD<F>], what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (a, b)) in a.iter().zip(b).enumerate() {
        assert_eq!(a.shape(), b.shape(), "{what}: value {i}");
        let differ = a.iter().zip(b).filter(|(p, q)| p.to_f64().unwrap().to_bits() != q.to_f64().unwrap().to_bits());
        assert_eq!(
            differ.count(),
            0,
            "{what}: value {i} (0 = output, then ∂x if asked for, then ∂W and ∂b of each layer, then of each head)"
        );
    }
}

/// Fused against the oracle, f32 (the thin kernels where the CPU has
/// them) and, for the smaller cases, f64.
fn fused_matches_the_oracle(cases: &[(usize, Vec<usize>, Activation)], heads: &HeadSpec, seed0: u64) {
    for (k, (n, widths, act)) in cases.iter().enumerate() {
        let seed = seed0 + 11 * k as u64;
        let what = format!("n {n}, widths {widths:?}, {act:?}, heads {heads:?}");
        let run32 = |fused| run::<f32>((*n, widths, *act), heads, fused, seed, &|_| false);
        same_bits(&run32(true), &run32(false), &what);
        if *n <= 5000 {
            let run64 = |fused| run::<f64>((*n, widths, *act), heads, fused, seed, &|_| false);
            same_bits(&run64(true), &run64(false), &what);
        }
    }
}

/// The fused trunk is the chain of `linear` nodes bit for bit: with
/// partial blocks, with blocks in parallel, with ∂W over long batches in
/// chunks of k (n > 32,768: ∂W then summed in the block pass), with and
/// without ∂x, for every activation.
#[test]
fn fused_trunk_gives_the_bits_of_the_linear_chain() {
    let cases = [
        (300, vec![5, 7, 3], Activation::Relu),
        (5000, vec![51, 64, 64, 64], Activation::Relu),
        (5000, vec![63, 128, 96, 128], Activation::LeakyRelu(0.2)),
        (2100, vec![64, 32, 16], Activation::Sigmoid),
        (2100, vec![8, 16, 16], Activation::Identity),
        (40_000, vec![51, 64, 64], Activation::Relu),
        (70_000, vec![63, 128, 96, 128], Activation::LeakyRelu(0.2)),
    ];
    fused_matches_the_oracle(&cases, &[], 200);
}

/// With heads (the `fast` field's: density 64 → 1 and colour 64 → 3, and
/// three heads, whose ∂h the tape sums in an order that matters), the
/// node is `concat` of a `linear` node a head, bit for bit. 65,536 rows
/// put every head's ∂W in the block pass; 40,000 put the layers' there
/// but leave the 1-wide head's after it; one layer and heads is fused too
/// (the `instant` field).
#[test]
fn fused_heads_give_the_bits_of_linear_heads() {
    let fast = [(1, Activation::Identity), (3, Activation::Sigmoid)];
    let cases = [
        (300, vec![5, 7, 3], Activation::Relu),
        (5000, vec![51, 64, 64, 64], Activation::Relu),
        (2100, vec![32, 16], Activation::LeakyRelu(0.2)),
        (40_000, vec![51, 64, 64], Activation::Relu),
        (65_536, vec![51, 64, 64, 64, 64], Activation::Relu),
    ];
    fused_matches_the_oracle(&cases, &fast, 400);
    let three = [(2, Activation::Sigmoid), (1, Activation::Identity), (5, Activation::Relu)];
    fused_matches_the_oracle(&cases[..3], &three, 500);
    fused_matches_the_oracle(&[(70_000, vec![32, 64], Activation::Relu)], &three, 600);
}

/// Rows whose cotangent is all zeros carry no gradient, and the block pass
/// leaves them out (`live.rs`): the same bits as the chain over every row.
/// The patterns: whole blocks of 2048 rows, a whole chunk of 16,384, whole
/// spans, whole k blocks of 64 and rows scattered at random, about as many
/// as a `fast` fit leaves dead (80 %), and fewer (so that some blocks take
/// every row); with and without heads, with and without ∂x; and every row
/// dead, where ∂W is zeros.
#[test]
fn rows_without_gradient_are_left_out_with_the_same_bits() {
    let fast = [(1, Activation::Identity), (3, Activation::Sigmoid)];
    let hash = |r: usize| (r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
    let patterns: [(&str, &dyn Fn(usize) -> bool); 5] = [
        ("scattered 80 %", &|r| hash(r) % 10 < 8),
        ("scattered 40 %", &|r| hash(r) % 10 < 4),
        ("rays of 64", &|r| (r / 64) % 4 != 1 || hash(r) % 3 == 0),
        ("blocks, spans and a chunk", &|r| r < 16_384 || (r / 2048) % 3 == 1 || (r / 1024) % 5 == 2),
        ("every row", &|_| true),
    ];
    let shapes = [(65_536, vec![51, 64, 64, 64, 64], Activation::Relu), (40_000, vec![32, 64, 16], Activation::Relu)];
    for (k, (name, dead)) in patterns.iter().enumerate() {
        for (s, (n, widths, act)) in shapes.iter().enumerate() {
            for (h, heads) in [&fast[..], &[]].into_iter().enumerate() {
                // Odd seeds leave ∂x out.
                let seed = 700 + 4 * (k * 4 + s * 2 + h) as u64 + (k + s + h) as u64 % 2;
                let run32 = |fused| run::<f32>((*n, widths, *act), heads, fused, seed, dead);
                let what = format!("{name}: n {n}, widths {widths:?}, heads {heads:?}, seed {seed}");
                same_bits(&run32(true), &run32(false), &what);
            }
        }
    }
}

/// A layer wider than the thin products, or a single layer without
/// heads, is recorded as the chain itself.
#[test]
fn wide_or_single_layers_fall_back_to_the_chain() {
    let mut t = Tape::<f64>::new();
    let x = t.leaf(uniform(&[4, 3], -1.0, 1.0, 1));
    let w1 = t.leaf(uniform(&[3, 200], -1.0, 1.0, 2));
    let b1 = t.leaf(ArrayD::zeros(IxDyn(&[200])));
    let w2 = t.leaf(uniform(&[200, 2], -1.0, 1.0, 3));
    let b2 = t.leaf(ArrayD::zeros(IxDyn(&[2])));
    let y = t.mlp(x, &[(w1, b1), (w2, b2)], Activation::Relu);
    assert_eq!(t.op_name(y), "linear");
    let y = t.mlp(x, &[(w1, b1)], Activation::Relu);
    assert_eq!(t.op_name(y), "linear");
    let y = t.mlp_heads(x, &[(w1, b1)], Activation::Relu, &[Head { w: w2, b: b2, act: Activation::Sigmoid }]);
    assert_eq!(t.op_name(y), "linear");
    let w1 = t.leaf(uniform(&[3, 8], -1.0, 1.0, 4));
    let b1 = t.leaf(ArrayD::zeros(IxDyn(&[8])));
    let w2 = t.leaf(uniform(&[8, 2], -1.0, 1.0, 5));
    let y = t.mlp(x, &[(w1, b1), (w2, b2)], Activation::Relu);
    assert_eq!(t.op_name(y), "mlp");
    let y = t.mlp_heads(x, &[(w1, b1)], Activation::Relu, &[Head { w: w2, b: b2, act: Activation::Sigmoid }]);
    assert_eq!(t.op_name(y), "mlp");
}

/// Shapes that do not chain are named in the panic.
#[test]
#[should_panic(expected = "mlp: layer 1")]
fn mismatched_layers_are_named() {
    let mut t = Tape::<f64>::new();
    let x = t.leaf(uniform(&[4, 3], -1.0, 1.0, 1));
    let (w1, b1) = (t.leaf(uniform(&[3, 8], -1.0, 1.0, 2)), t.leaf(ArrayD::zeros(IxDyn(&[8]))));
    let (w2, b2) = (t.leaf(uniform(&[7, 2], -1.0, 1.0, 3)), t.leaf(ArrayD::zeros(IxDyn(&[2]))));
    t.mlp(x, &[(w1, b1), (w2, b2)], Activation::Relu);
}

/// A head that does not read the trunk's output width is named too.
#[test]
#[should_panic(expected = "mlp: head 0")]
fn mismatched_heads_are_named() {
    let mut t = Tape::<f64>::new();
    let x = t.leaf(uniform(&[4, 3], -1.0, 1.0, 1));
    let (w1, b1) = (t.leaf(uniform(&[3, 8], -1.0, 1.0, 2)), t.leaf(ArrayD::zeros(IxDyn(&[8]))));
    let (w2, b2) = (t.leaf(uniform(&[3, 2], -1.0, 1.0, 3)), t.leaf(ArrayD::zeros(IxDyn(&[2]))));
    t.mlp_heads(x, &[(w1, b1)], Activation::Relu, &[Head { w: w2, b: b2, act: Activation::Identity }]);
}

/// Second order goes through the composed chain: Hessian–vector
/// products against central differences of the gradient, with and
/// without heads.
#[test]
fn hessian_vector_products_of_the_fused_trunk() {
    let inputs = [uniform(&[5, 3], -1.0, 1.0, 1), uniform(&[3, 4], -1.0, 1.0, 2), uniform(&[4], -0.3, 0.3, 3)];
    let (w2, b2) = (uniform(&[4, 2], -1.0, 1.0, 4), uniform(&[2], -0.3, 0.3, 5));
    let (w3, b3) = (uniform(&[2, 3], -1.0, 1.0, 6), uniform(&[3], -0.3, 0.3, 7));
    for heads in [false, true] {
        let (w2, b2, w3, b3) = (w2.clone(), b2.clone(), w3.clone(), b3.clone());
        let r = hvpcheck(
            move |t, v| {
                let (w2, b2) = (t.leaf(w2.clone()), t.leaf(b2.clone()));
                if !heads {
                    return t.mlp(v[0], &[(v[1], v[2]), (w2, b2)], Activation::Sigmoid);
                }
                let (w3, b3) = (t.leaf(w3.clone()), t.leaf(b3.clone()));
                let head = Head { w: w3, b: b3, act: Activation::Sigmoid };
                t.mlp_heads(v[0], &[(v[1], v[2]), (w2, b2)], Activation::Sigmoid, &[head, head])
            },
            &inputs,
            &Default::default(),
        )
        .expect("the composed chain has second-order rules");
        assert!(r.passed(), "heads {heads}: {r:?}");
    }
}

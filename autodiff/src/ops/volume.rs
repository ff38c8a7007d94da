//! Volume rendering as one op (NeRF, Mildenhall et al. 2020, eq. 3;
//! JaxNeRF's `volumetric_rendering`), beside its composed oracle.
//!
//! Per ray, with samples k < S, densities σ ≥ 0, colours cₖ, spacings δ
//! (distances), depths t and a background colour b:
//!
//! ```text
//! xₖ = σₖδₖ,  Tₖ = exp(−Σ_{j<k} xⱼ),  αₖ = −expm1(−xₖ),  wₖ = Tₖαₖ
//! C  = Σ wₖcₖ + (1 − a)·b,  a = Σ wₖ (opacity),  z = Σ wₖtₖ (depth)
//! ```
//!
//! The op's value is `(R, 5 + S)`: `[C (3) | a | z | w (S)]` ([`COLOUR`],
//! [`OPACITY`], [`DEPTH`], [`WEIGHTS`]). Its backward, for cotangents
//! ḡ_C, ḡ_a, ḡ_z, ḡ_w:
//!
//! ```text
//! ∂wₖ = ḡ_wₖ + ḡ_z tₖ + (ḡ_a − ḡ_C·b) + ḡ_C·cₖ      ∂cₖ = ḡ_C wₖ
//! ∂xₖ = ∂wₖ Tₖ (1 + expm1(−xₖ)) − Σ_{i>k} ∂wᵢ αᵢ Tᵢ  ∂σₖ = ∂xₖ δₖ
//! ```
//!
//! (∂wᵢ/∂xₖ is Tₖe^{−xₖ} for i = k and −wᵢ for i > k.) [`composed`] records
//! the same map as a chain of tape ops (the exclusive cumsum, `exp`,
//! `expm1`, products and sums): the renderer's earlier form, and the
//! oracle. The op does the chain's arithmetic in the chain's order,
//! ray by ray in one pass, so its values and gradients equal the chain's
//! (tested, for every output's cotangent); what it saves is the chain's
//! twenty-odd passes over `(R, S)` arrays and their allocations.

use crate::check::suite::{pos, u, Case};
use crate::{Float, Tape, Var};
use ndarray::{aview1, Array2, ArrayD, Ix2};
use rayon::prelude::*;

/// Columns of the op's value: the colour over the background,
pub const COLOUR: std::ops::Range<usize> = 0..3;
/// the opacity Σ wₖ,
pub const OPACITY: usize = 3;
/// the expected depth Σ wₖtₖ,
pub const DEPTH: usize = 4;
/// and the S weights from here on.
pub const WEIGHTS: usize = 5;

/// Rays handled by one task; below this many rays the op runs serially.
const RAYS_PER_TASK: usize = 32;

/// Volume rendering's per-ray constants: δ `(R, S)` (distances), t `(R, S)`
/// and the background `(1, 3)` or `(R, 3)` (all zeros: none, left out).
struct Consts<F> {
    delta: Array2<F>,
    t: Array2<F>,
    background: Option<Array2<F>>,
}

impl<F: Float> Consts<F> {
    /// Ray `i`'s inputs, from every ray's σ `(R·S)` and colours `(R·S·3)`.
    fn ray<'a>(&'a self, i: usize, sigma: &'a [F], rgb: &'a [F]) -> Ray<'a, F> {
        let s = self.delta.ncols();
        let background = self.background.as_ref().map(|b| {
            let row = b.row(if b.nrows() == 1 { 0 } else { i });
            [row[0], row[1], row[2]]
        });
        Ray {
            sigma: &sigma[i * s..(i + 1) * s],
            rgb: &rgb[3 * i * s..3 * (i + 1) * s],
            delta: self.delta.row(i).to_slice().expect("standard"),
            t: self.t.row(i).to_slice().expect("standard"),
            background,
        }
    }
}

/// One ray's inputs and what its forward keeps for the backward.
struct Ray<'a, F> {
    sigma: &'a [F],
    rgb: &'a [F],
    delta: &'a [F],
    t: &'a [F],
    background: Option<[F; 3]>,
}

impl<F: Float> Tape<F> {
    /// Volume rendering of σ (`R·S` values, e.g. `(R·S, 1)`) and colours
    /// (`(R·S, 3)`) with spacings `delta` and depths `t` `(R, S)` over
    /// `background` (`(1, 3)` or `(R, 3)`): the `(R, 5 + S)` value
    /// `[C | a | z | w]` of the module docs, equal to [`composed`]'s.
    #[track_caller]
    pub fn volume_render(
        &mut self,
        sigma: Var,
        rgb: Var,
        delta: Array2<F>,
        t: Array2<F>,
        background: Array2<F>,
    ) -> Var {
        let (r, s) = delta.dim();
        check_shapes(self, sigma, rgb, &delta, &t, &background);
        let background = background.iter().any(|&b| b != F::zero()).then_some(background);
        // Rows are read as slices (a fine pass's merged depths come column-major).
        let standard = |a: Array2<F>| if a.is_standard_layout() { a } else { a.as_standard_layout().into_owned() };
        let consts = Consts { delta: standard(delta), t: standard(t), background };
        let (out, trans, em) = {
            let (sig, col) = (self.value(sigma).as_standard_layout(), self.value(rgb).as_standard_layout());
            forward_rays(&consts, sig.as_slice().expect("standard"), col.as_slice().expect("standard"))
        };
        let value = ArrayD::from_shape_vec(vec![r, WEIGHTS + s], out).expect("sized");
        // No second-order rule: the chain it equals has none either (the
        // exclusive cumsum's adjoint is not recorded as ops).
        self.push("volume_render", value, &[sigma, rgb], move |c| {
            let g = c.grad.as_standard_layout();
            let g = g.as_slice().expect("standard");
            let w = c.output.as_slice().expect("standard");
            let (sig, col) = (c.inputs[0].as_standard_layout(), c.inputs[1].as_standard_layout());
            let inputs = (sig.as_slice().expect("standard"), col.as_slice().expect("standard"));
            let (gs, gc) = backward_rays(&consts, g, w, inputs, (&trans, &em));
            vec![
                c.needs_grad[0].then(|| ArrayD::from_shape_vec(c.inputs[0].shape(), gs).expect("sized")),
                c.needs_grad[1].then(|| ArrayD::from_shape_vec(c.inputs[1].shape(), gc).expect("sized")),
            ]
        })
    }
}

#[track_caller]
fn check_shapes<F: Float>(tape: &Tape<F>, sigma: Var, rgb: Var, delta: &Array2<F>, t: &Array2<F>, bg: &Array2<F>) {
    let (r, s) = delta.dim();
    let (ns, nc) = (tape.value(sigma).len(), tape.value(rgb).len());
    assert!(s > 0, "volume_render: no samples");
    assert!(ns == r * s && nc == 3 * r * s, "volume_render: σ has {ns} and rgb {nc} values for {r} rays × {s} samples");
    assert_eq!(t.dim(), (r, s), "volume_render: t and δ shapes differ");
    let rows_ok = bg.nrows() == 1 || bg.nrows() == r;
    assert!(bg.ncols() == 3 && rows_ok, "volume_render: background {:?} is not (1, 3) or ({r}, 3)", bg.dim());
}

/// The forward of every ray: the value `(R·(5 + S))`, and T and expm1(−x)
/// `(R·S)` for the backward.
fn forward_rays<F: Float>(c: &Consts<F>, sig: &[F], col: &[F]) -> (Vec<F>, Vec<F>, Vec<F>) {
    let (r, s) = c.delta.dim();
    let mut out = vec![F::zero(); r * (WEIGHTS + s)];
    let mut trans = vec![F::zero(); r * s];
    let mut em = vec![F::zero(); r * s];
    let task = |first: usize, out: &mut [F], trans: &mut [F], em: &mut [F]| {
        let mut wt = vec![F::zero(); s];
        let rows = out.chunks_mut(WEIGHTS + s).zip(trans.chunks_mut(s)).zip(em.chunks_mut(s));
        for (k, ((o, tr), e)) in rows.enumerate() {
            forward_ray(&c.ray(first + k, sig, col), o, tr, e, &mut wt);
        }
    };
    let per = RAYS_PER_TASK;
    if r >= 2 * per {
        let tasks = out.par_chunks_mut(per * (WEIGHTS + s)).zip(trans.par_chunks_mut(per * s));
        tasks.zip(em.par_chunks_mut(per * s)).enumerate().for_each(|(i, ((o, tr), e))| task(i * per, o, tr, e));
    } else {
        task(0, &mut out, &mut trans, &mut em);
    }
    (out, trans, em)
}

/// One ray's forward, the chain's arithmetic in its order: the exclusive
/// cumsum from 0, `exp(−cs)`, `expm1(−x)`, colour sums from 0 in sample
/// order, and ndarray's own lane sum for a and z (what `sum_axes` uses).
fn forward_ray<F: Float>(ray: &Ray<'_, F>, out: &mut [F], trans: &mut [F], em: &mut [F], wt: &mut [F]) {
    let (head, w) = out.split_at_mut(WEIGHTS);
    let mut cs = F::zero();
    let mut colour = [F::zero(); 3];
    for k in 0..w.len() {
        let x = ray.sigma[k] * ray.delta[k];
        trans[k] = (-cs).exp();
        em[k] = (-x).exp_m1();
        w[k] = trans[k] * -em[k];
        cs += x;
        for (ch, c) in colour.iter_mut().enumerate() {
            *c += w[k] * ray.rgb[3 * k + ch];
        }
        wt[k] = w[k] * ray.t[k];
    }
    let opacity = aview1(w).sum();
    head[OPACITY] = opacity;
    head[DEPTH] = aview1(wt).sum();
    for ch in 0..3 {
        head[ch] = match ray.background {
            Some(b) => colour[ch] + (F::one() - opacity) * b[ch],
            None => colour[ch],
        };
    }
}

/// The backward of every ray: ∂σ `(R·S)` and ∂rgb `(R·S·3)`.
fn backward_rays<F: Float>(
    c: &Consts<F>,
    g: &[F],
    out: &[F],
    (sig, rgb): (&[F], &[F]),
    kept: (&[F], &[F]),
) -> (Vec<F>, Vec<F>) {
    let (trans, em) = kept;
    let (r, s) = c.delta.dim();
    let width = WEIGHTS + s;
    let mut gs = vec![F::zero(); r * s];
    let mut gc = vec![F::zero(); 3 * r * s];
    let task = |first: usize, gs: &mut [F], gc: &mut [F]| {
        let mut scratch = vec![F::zero(); 2 * s];
        for (k, (gs, gc)) in gs.chunks_mut(s).zip(gc.chunks_mut(3 * s)).enumerate() {
            let i = first + k;
            let ray = c.ray(i, sig, rgb);
            let span = i * s..(i + 1) * s;
            let fwd = (&out[i * width..(i + 1) * width], &trans[span.clone()], &em[span]);
            backward_ray(&ray, &g[i * width..(i + 1) * width], fwd, gs, gc, &mut scratch);
        }
    };
    let per = RAYS_PER_TASK;
    if r >= 2 * per {
        gs.par_chunks_mut(per * s).zip(gc.par_chunks_mut(3 * per * s)).enumerate().for_each(|(i, (a, b))| {
            task(i * per, a, b);
        });
    } else {
        task(0, &mut gs, &mut gc);
    }
    (gs, gc)
}

/// One ray's backward, mirroring the chain's backward closures and the
/// order in which the tape adds a node's gradients (the later consumer
/// first): at w, the outside cotangent, then depth's, opacity's, colour's.
fn backward_ray<F: Float>(
    ray: &Ray<'_, F>,
    g: &[F],
    (out, trans, em): (&[F], &[F], &[F]),
    gs: &mut [F],
    gc: &mut [F],
    scratch: &mut [F],
) {
    let s = gs.len();
    let (gw, w) = (&g[WEIGHTS..], &out[WEIGHTS..]);
    let gcol = [g[0], g[1], g[2]];
    // ∂a: the outside's, plus −(ḡ_C·b) through C's (1 − a)·b.
    let g_opacity = match ray.background {
        Some(b) => g[OPACITY] + -aview1(&[gcol[0] * b[0], gcol[1] * b[1], gcol[2] * b[2]]).sum(),
        None => g[OPACITY],
    };
    let (sd1, cs) = scratch.split_at_mut(s);
    for k in 0..s {
        let c = &ray.rgb[3 * k..3 * k + 3];
        let g_w = ((gw[k] + g[DEPTH] * ray.t[k]) + g_opacity)
            + aview1(&[gcol[0] * c[0], gcol[1] * c[1], gcol[2] * c[2]]).sum();
        for ch in 0..3 {
            gc[3 * k + ch] = gcol[ch] * w[k];
        }
        let alpha = -em[k];
        // α = −expm1(−x): ∂x += −(−∂α·(expm1 + 1)).
        sd1[k] = -((-(g_w * trans[k])) * (em[k] + F::one()));
        // T = exp(−cs): ∂cs = −(∂T·T).
        cs[k] = -((g_w * alpha) * trans[k]);
    }
    // The exclusive cumsum's adjoint, from the end, then ∂σ = ∂x·δ.
    let mut acc = F::zero();
    for k in (0..s).rev() {
        gs[k] = (sd1[k] + acc) * ray.delta[k];
        acc += cs[k];
    }
}

/// The oracle: volume rendering as recorded ops, given δ and t `(R, S)` and
/// an optional background `(1, 3)` or `(R, 3)` as nodes. With
/// [`crate::kernels::reference`] the renderer records this.
pub fn composed<F: Float>(
    tape: &mut Tape<F>,
    sigma: Var,
    rgb: Var,
    delta: Var,
    t: Var,
    background: Option<Var>,
) -> Rendering {
    let (r, s) = (tape.shape(delta)[0], tape.shape(delta)[1]);
    let (color, weights) = weighted_colour(tape, sigma, rgb, delta, r, s);
    let opacity = tape.sum_axes(weights, &[1], false);
    let wt = tape.mul(weights, t);
    let depth = tape.sum_axes(wt, &[1], false);
    let color = match background {
        Some(bg) => {
            // C + (1 − a)·b
            let o = tape.reshape(opacity, &[r, 1]);
            let inv = tape.rsub_scalar(F::one(), o);
            let term = tape.mul(inv, bg);
            tape.add(color, term)
        }
        None => color,
    };
    Rendering { color, opacity, depth, weights }
}

/// What volume rendering gives, as nodes: colour `(R, 3)`, opacity and
/// depth `(R)`, weights `(R, S)`.
#[derive(Clone, Copy, Debug)]
pub struct Rendering {
    pub color: Var,
    pub opacity: Var,
    pub depth: Var,
    pub weights: Var,
}

impl Rendering {
    /// The parts of [`Tape::volume_render`]'s value, as slices of it.
    pub fn of_packed<F: Float>(tape: &mut Tape<F>, packed: Var) -> Rendering {
        let (r, width) = (tape.shape(packed)[0], tape.shape(packed)[1]);
        let color = tape.slice(packed, 1, COLOUR.start, COLOUR.end);
        let opacity = tape.slice(packed, 1, OPACITY, OPACITY + 1);
        let opacity = tape.reshape(opacity, &[r]);
        let depth = tape.slice(packed, 1, DEPTH, DEPTH + 1);
        let depth = tape.reshape(depth, &[r]);
        let weights = tape.slice(packed, 1, WEIGHTS, width);
        Rendering { color, opacity, depth, weights }
    }
}

/// [`composed`]'s parts in the op's layout `[C | a | z | w]`.
pub fn packed<F: Float>(tape: &mut Tape<F>, parts: &Rendering) -> Var {
    let r = tape.shape(parts.color)[0];
    let a = tape.reshape(parts.opacity, &[r, 1]);
    let z = tape.reshape(parts.depth, &[r, 1]);
    tape.concat(&[parts.color, a, z, parts.weights], 1)
}

/// The core of the chain: σ `(R·S, 1)` and rgb `(R·S, 3)` with distances δ
/// `(R, S)` give the colour `Σ wᵢcᵢ` `(R, 3)` and the weights `(R, S)`
/// ([`Tape::volume_weights`] of σδ).
pub fn weighted_colour<F: Float>(
    tape: &mut Tape<F>,
    sigma: Var,
    rgb: Var,
    delta: Var,
    r: usize,
    s: usize,
) -> (Var, Var) {
    let sigma = tape.reshape(sigma, &[r, s]);
    let sd = tape.mul(sigma, delta);
    let weights = tape.volume_weights(sd);
    let w3 = tape.reshape(weights, &[r, s, 1]);
    let rgb = tape.reshape(rgb, &[r, s, 3]);
    let wc = tape.mul(w3, rgb);
    (tape.sum_axes(wc, &[1], false), weights)
}

/// This file's gradient-check cases (`svrf gradcheck` and the suite run them).
pub(crate) fn gradcheck_cases() -> Vec<Case> {
    let case = |name: &'static str, bg: [f64; 3]| {
        Case::new(name, vec![pos(&[3 * 4, 1], 71), u(&[3 * 4, 3], 72)], move |t, v| {
            let (delta, depth) = (pos(&[3, 4], 73), pos(&[3, 4], 74));
            let bg = Array2::from_shape_fn((1, 3), |(_, c)| bg[c]);
            let as2 = |a: ArrayD<f64>| a.into_dimensionality::<Ix2>().expect("2-D");
            t.volume_render(v[0], v[1], as2(delta), as2(depth), bg)
        })
    };
    vec![case("volume_render (over black)", [0.0; 3]), case("volume_render (over a colour)", [0.9, 0.2, 0.5])]
}

#[cfg(test)]
#[path = "volume_tests.rs"]
mod tests;

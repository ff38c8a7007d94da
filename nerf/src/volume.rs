//! Rays, sampling and volume rendering (NeRF, Mildenhall et al. 2020,
//! eq. 3; JaxNeRF's `sample_along_rays`, `sample_pdf` and
//! `volumetric_rendering`).
//!
//! Rays carry JaxNeRF's un-normalised direction (camera-space z = −1), so a
//! sample at t lies at depth t; δᵢ = t_{i+1} − tᵢ is scaled by ‖d‖ to a
//! distance, the last δ is 1e10 (the ray continues to infinity).
//! Weights: `wᵢ = Tᵢ·αᵢ`, `αᵢ = −expm1(−σᵢδᵢ)`, `Tᵢ = exp(−Σ_{j<i} σⱼδⱼ)`
//! (an exclusive cumsum, stable for any σδ ≥ 0).
//!
//! Near/far: every mesh is normalised to a unit bounding-box diagonal, so
//! it lies inside a sphere of radius 0.5 around the origin; a camera at
//! distance R from the origin sees it between depths `R − 0.5` and `R + 0.5`
//! along its axis. [`bounds_for`] adds a margin.

use crate::camera::Camera;
use autodiff::{Float, Tape, Var};
use ndarray::{Array1, Array2, ArrayD, Axis};
use rand::Rng;

/// Rays of one image (or any set), as arrays.
#[derive(Clone, Debug)]
pub struct Rays {
    pub origins: Array2<f32>,
    /// Un-normalised directions (camera z = −1).
    pub dirs: Array2<f32>,
    pub near: f32,
    pub far: f32,
}

impl Rays {
    /// Number of rays.
    pub fn len(&self) -> usize {
        self.origins.nrows()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The rays at `idx`.
    pub fn select(&self, idx: &[usize]) -> Rays {
        Rays {
            origins: self.origins.select(Axis(0), idx),
            dirs: self.dirs.select(Axis(0), idx),
            near: self.near,
            far: self.far,
        }
    }
}

/// Near and far depths for a camera looking at the normalised object.
pub fn bounds_for(camera: &Camera) -> (f32, f32) {
    let r = camera.position().length();
    ((r - 0.6).max(camera.near), r + 0.6)
}

/// One ray per pixel centre, row-major (pixel (i, j) at index j·W + i).
pub fn camera_rays(camera: &Camera) -> Rays {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut origins = Array2::zeros((w * h, 3));
    let mut dirs = Array2::zeros((w * h, 3));
    let o = camera.position();
    for j in 0..h {
        for i in 0..w {
            let d = camera.c2w.transform_vector3(camera.camera_dir(i as f32 + 0.5, j as f32 + 0.5));
            let k = j * w + i;
            for c in 0..3 {
                origins[[k, c]] = o[c];
                dirs[[k, c]] = d[c];
            }
        }
    }
    let (near, far) = bounds_for(camera);
    Rays { origins, dirs, near, far }
}

/// Stratified depths: S bins between near and far, one sample per bin,
/// jittered uniformly when `perturb` (else bin midpoints... JaxNeRF takes
/// `linspace` ends; we use the bin centres so no sample sits on `near`).
pub fn stratified(n_rays: usize, s: usize, near: f32, far: f32, perturb: bool, rng: &mut impl Rng) -> Array2<f32> {
    let step = (far - near) / s as f32;
    Array2::from_shape_fn((n_rays, s), |(_, k)| {
        let u = if perturb { rng.gen_range(0.0..1.0) } else { 0.5 };
        near + (k as f32 + u) * step
    })
}

/// Hierarchical sampling (JaxNeRF `sample_pdf`, 2021): `n` depths drawn
/// from the piecewise-constant PDF of `weights` over the bins `bins`
/// (edges, one more than weights). eps padding keeps empty rays valid.
/// The result is a plain array: no gradient flows into the positions
/// (JaxNeRF's stop-gradient).
pub fn sample_pdf(
    bins: &Array2<f32>,
    weights: &Array2<f32>,
    n: usize,
    perturb: bool,
    rng: &mut impl Rng,
) -> Array2<f32> {
    let (r, nb) = weights.dim();
    assert_eq!(bins.dim(), (r, nb + 1), "sample_pdf: {} bin edges for {} weights", bins.ncols(), nb);
    const EPS: f32 = 1e-5;
    let mut out = Array2::zeros((r, n));
    for ray in 0..r {
        let w = weights.row(ray);
        let total: f32 = w.iter().map(|v| v.max(0.0)).sum();
        let pad = (EPS - total).max(0.0);
        let sum = total + pad;
        let mut cdf = Vec::with_capacity(nb + 1);
        cdf.push(0.0f32);
        let mut acc = 0.0;
        for v in w.iter() {
            acc += (v.max(0.0) + pad / nb as f32) / sum;
            cdf.push(acc.min(1.0));
        }
        cdf[nb] = 1.0;
        for k in 0..n {
            let u =
                if perturb { rng.gen_range(0.0..1.0) } else { k as f32 / (n.max(2) - 1) as f32 * (1.0 - f32::EPSILON) };
            let i = cdf.partition_point(|&c| c <= u).clamp(1, nb) - 1;
            let denom = cdf[i + 1] - cdf[i];
            let t = if denom > 0.0 { ((u - cdf[i]) / denom).clamp(0.0, 1.0) } else { 0.0 };
            out[[ray, k]] = bins[[ray, i]] + t * (bins[[ray, i + 1]] - bins[[ray, i]]);
        }
    }
    out
}

/// Coarse and fine depths merged and sorted per ray (JaxNeRF evaluates the
/// fine network at both).
pub fn merge_sorted(a: &Array2<f32>, b: &Array2<f32>) -> Array2<f32> {
    let mut out = ndarray::concatenate(Axis(1), &[a.view(), b.view()]).expect("same rays");
    for mut row in out.rows_mut() {
        let mut v = row.to_vec();
        v.sort_by(f32::total_cmp);
        row.assign(&Array1::from(v));
    }
    out
}

/// Sample points `o + t·d` `(R·S, 3)` and their unit directions `(R·S, 3)`.
pub fn sample_points<F: Float>(rays: &Rays, t: &Array2<f32>) -> (Array2<F>, Array2<F>) {
    let (r, s) = t.dim();
    let mut pts = Array2::zeros((r * s, 3));
    let mut dirs = Array2::zeros((r * s, 3));
    for ray in 0..r {
        let d = rays.dirs.row(ray);
        let norm = d.dot(&d).sqrt().max(1e-12);
        for k in 0..s {
            for c in 0..3 {
                pts[[ray * s + k, c]] = F::c((rays.origins[[ray, c]] + t[[ray, k]] * d[c]) as f64);
                dirs[[ray * s + k, c]] = F::c((d[c] / norm) as f64);
            }
        }
    }
    (pts, dirs)
}

/// What compositing produces, all on the tape.
pub struct Composite {
    /// (R, 3) colour, background composited.
    pub color: Var,
    /// (R) accumulated opacity Σ wᵢ.
    pub opacity: Var,
    /// (R) expected depth Σ wᵢ tᵢ (no background term).
    pub depth: Var,
    /// (R, S) weights.
    pub weights: Var,
}

/// Volume rendering of σ `(R·S, 1)` and rgb `(R·S, 3)` at depths `t`
/// `(R, S)` along `rays`, over a constant `background` colour.
pub fn composite<F: Float>(
    tape: &mut Tape<F>,
    sigma: Var,
    rgb: Var,
    t: &Array2<f32>,
    rays: &Rays,
    background: [f32; 3],
) -> Composite {
    let bg = Array2::from_shape_fn((1, 3), |(_, c)| background[c]);
    composite_over(tape, sigma, rgb, t, rays, &bg, LAST_DELTA)
}

/// JaxNeRF's last δ: the ray continues to infinity behind its last sample.
pub const LAST_DELTA: f32 = 1e10;

/// Like [`composite`], over a background colour per ray `(R, 3)` (or one
/// colour, `(1, 3)`): `C = Σ wᵢcᵢ + (1 − Σ wᵢ)·bg`, with the last sample's
/// δ = `last_delta` (×‖d‖). With [`LAST_DELTA`] any density at the last
/// sample makes the ray opaque and the gradient that could make it
/// transparent, δ·e^{−σδ}, vanishes; `far − t_last` instead ends the ray at
/// the far bound, so the background shows through empty space.
pub fn composite_over<F: Float>(
    tape: &mut Tape<F>,
    sigma: Var,
    rgb: Var,
    t: &Array2<f32>,
    rays: &Rays,
    background: &Array2<f32>,
    last_delta: f32,
) -> Composite {
    let (r, s) = t.dim();
    let mut delta = ArrayD::<F>::zeros(vec![r, s]);
    for ray in 0..r {
        let d = rays.dirs.row(ray);
        let norm = d.dot(&d).sqrt();
        for k in 0..s {
            let dt = if k + 1 < s { t[[ray, k + 1]] - t[[ray, k]] } else { last_delta };
            delta[[ray, k]] = F::c((dt * norm) as f64);
        }
    }
    let sigma = tape.reshape(sigma, &[r, s]);
    let delta = tape.constant(delta);
    let sd = tape.mul(sigma, delta);
    let cs = tape.exclusive_cumsum(sd, 1);
    let ncs = tape.neg(cs);
    let trans = tape.exp(ncs);
    let nsd = tape.neg(sd);
    let em = tape.expm1(nsd);
    let alpha = tape.neg(em);
    let weights = tape.mul(trans, alpha);
    let w3 = tape.reshape(weights, &[r, s, 1]);
    let rgb = tape.reshape(rgb, &[r, s, 3]);
    let wc = tape.mul(w3, rgb);
    let color = tape.sum_axes(wc, &[1], false);
    let opacity = tape.sum_axes(weights, &[1], false);
    let tt = tape.constant(t.mapv(|v| F::c(v as f64)).into_dyn());
    let wt = tape.mul(weights, tt);
    let depth = tape.sum_axes(wt, &[1], false);
    let color = if background.iter().any(|&b| b != 0.0) {
        // C + (1 − acc)·bg
        let o = tape.reshape(opacity, &[r, 1]);
        let inv = tape.rsub_scalar(F::one(), o);
        let bg = tape.constant(background.mapv(|b| F::c(b as f64)).into_dyn());
        let term = tape.mul(inv, bg);
        tape.add(color, term)
    } else {
        color
    };
    Composite { color, opacity, depth, weights }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn one_ray(s: usize) -> (Rays, Array2<f32>) {
        let rays =
            Rays { origins: Array2::zeros((1, 3)), dirs: ndarray::arr2(&[[0.0, 0.0, -1.0]]), near: 2.0, far: 4.0 };
        let t = stratified(1, s, 2.0, 4.0, false, &mut ChaCha8Rng::seed_from_u64(0));
        (rays, t)
    }

    /// Renders σ given per sample; returns (colour, opacity, depth, ∂Σcolour/∂σ).
    fn run<F: Float>(sig: &[f64], bg: [f32; 3]) -> (Vec<f64>, f64, f64, Vec<f64>) {
        let s = sig.len();
        let (rays, t) = one_ray(s);
        let mut tape = Tape::<F>::new();
        let sv = tape.leaf(ArrayD::from_shape_vec(vec![s, 1], sig.iter().map(|&v| F::c(v)).collect()).unwrap());
        let rgb = tape.constant(ArrayD::from_elem(vec![s, 3], F::c(0.5)));
        let c = composite(&mut tape, sv, rgb, &t, &rays, bg);
        let color: Vec<f64> = tape.value(c.color).iter().map(|v| v.f64()).collect();
        let (o, d) = (tape.value(c.opacity)[[0]].f64(), tape.value(c.depth)[[0]].f64());
        let total = tape.sum(c.color);
        let g = tape.backward(total).get(sv).unwrap().iter().map(|v| v.f64()).collect();
        (color, o, d, g)
    }

    #[test]
    fn empty_solid_and_huge_density_rays_stay_finite() {
        let cases: [(&str, Vec<f64>); 4] = [
            ("hits nothing", vec![0.0; 8]),
            ("solid from the first sample", vec![1e3; 8]),
            ("sigma 1e6", vec![0.0, 0.0, 1e6, 1e6, 0.0, 0.0, 0.0, 0.0]),
            ("mixed", vec![0.0, 0.1, 5.0, 1e6, 3.0, 0.0, 1e-8, 0.0]),
        ];
        for (name, sig) in cases {
            for bg in [[0.0; 3], [1.0; 3]] {
                let (c64, o64, d64, g64) = run::<f64>(&sig, bg);
                let (c32, o32, d32, g32) = run::<f32>(&sig, bg);
                for v in c64.iter().chain(&g64).chain(&c32).chain(&g32).chain([&o64, &d64, &o32, &d32]) {
                    assert!(v.is_finite(), "{name}: non-finite output");
                }
                assert!((o64 - o32).abs() < 1e-5, "{name}");
                for (a, b) in c64.iter().zip(&c32) {
                    assert!((a - b).abs() < 1e-5, "{name}: {a} vs {b}");
                }
            }
        }
        // Empty ray: no opacity, background colour; solid ray: opacity 1, depth at the first sample.
        let (c, o, _, _) = run::<f64>(&[0.0; 8], [1.0; 3]);
        assert_eq!((o, c[0]), (0.0, 1.0));
        let (c, o, d, _) = run::<f64>(&[1e3; 8], [1.0; 3]);
        assert!((o - 1.0).abs() < 1e-12 && (c[0] - 0.5).abs() < 1e-12);
        assert!((d - 2.125).abs() < 1e-3, "depth {d}");
    }

    #[test]
    fn gradcheck_compositing() {
        let (rays, t) = one_ray(6);
        let sig = autodiff::check::uniform(&[6, 1], 0.0, 3.0, 4);
        let rgb = autodiff::check::uniform(&[6, 3], 0.0, 1.0, 5);
        let r = autodiff::check::gradcheck(
            |tp, v| {
                let c = composite(tp, v[0], v[1], &t, &rays, [1.0, 0.5, 0.0]);
                let d = tp.reshape(c.depth, &[1, 1]);
                tp.concat(&[c.color, d], 1)
            },
            &[sig, rgb],
            &autodiff::check::GradcheckOptions::default(),
        );
        assert!(r.passed(), "{r}");
    }

    #[test]
    fn sample_pdf_follows_the_weights_and_handles_empty_rays() {
        let bins = Array2::from_shape_fn((2, 5), |(_, k)| k as f32);
        let weights = ndarray::arr2(&[[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0]]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let z = sample_pdf(&bins, &weights, 64, true, &mut rng);
        assert!(z.row(0).iter().all(|&v| (2.0..=3.0).contains(&v)), "all mass in bin 2");
        assert!(z.row(1).iter().all(|&v| (0.0..=4.0).contains(&v) && v.is_finite()), "empty ray: uniform");
        let spread = z.row(1).iter().fold(0.0f32, |m, &v| m.max(v)) - z.row(1).iter().fold(4.0f32, |m, &v| m.min(v));
        assert!(spread > 3.0);
        let merged = merge_sorted(&bins.slice(ndarray::s![.., ..4]).to_owned(), &z);
        assert!(merged.rows().into_iter().all(|r| r.windows(2).into_iter().all(|w| w[0] <= w[1])));
    }

    #[test]
    fn camera_rays_and_bounds() {
        let cam = Camera::paper(0.0, 8);
        let rays = camera_rays(&cam);
        assert_eq!(rays.len(), 64);
        assert!((rays.near - 2.4).abs() < 1e-5 && (rays.far - 3.6).abs() < 1e-5);
        // The centre pixels point down −z with z = −1 exactly.
        assert!((rays.dirs[[27, 2]] + 1.0).abs() < 1e-6);
    }
}

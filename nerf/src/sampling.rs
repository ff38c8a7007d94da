//! Sampling along rays: stratified depths, hierarchical (importance)
//! sampling from coarse weights, and the sample points themselves
//! (JaxNeRF's `sample_along_rays` and `sample_pdf`).

use crate::bound::SceneBound;
use crate::rays::Rays;
use autodiff::Float;
use ndarray::{Array1, Array2, Axis};
use rand::Rng;

/// Stratified depths: S bins between each ray's near and far, one sample
/// per bin, jittered uniformly when `perturb` (else bin midpoints... JaxNeRF
/// takes `linspace` ends; we use the bin centres so no sample sits on `near`).
pub fn stratified(rays: &Rays, s: usize, perturb: bool, rng: &mut impl Rng) -> Array2<f32> {
    Array2::from_shape_fn((rays.len(), s), |(r, k)| {
        let (near, far) = (rays.near[r], rays.far[r]);
        let step = (far - near) / s as f32;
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

/// Sample points `o + t·d` `(R·S, 3)` in the field frame of `bound`
/// ([`SceneBound::to_field`]) and their unit directions `(R·S, 3)`.
pub fn sample_points<F: Float>(rays: &Rays, t: &Array2<f32>, bound: &SceneBound) -> (Array2<F>, Array2<F>) {
    let (r, s) = t.dim();
    let (centre, scale) = (bound.centre, bound.scale());
    let mut pts = Array2::zeros((r * s, 3));
    let mut dirs = Array2::zeros((r * s, 3));
    for ray in 0..r {
        let d = rays.dirs.row(ray);
        let norm = d.dot(&d).sqrt().max(1e-12);
        for k in 0..s {
            for c in 0..3 {
                let world = rays.origins[[ray, c]] + t[[ray, k]] * d[c];
                pts[[ray * s + k, c]] = F::c(((world - centre[c]) * scale) as f64);
                dirs[[ray * s + k, c]] = F::c((d[c] / norm) as f64);
            }
        }
    }
    (pts, dirs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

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
}

//! A Gaussian mixture over colours (full 3×3 covariances), as GrabCut keeps
//! one for the object and one for the background (Rother et al. 2004).

use glam::{Mat3, Vec3};

/// One component: weight, mean, inverse covariance and log-normaliser.
#[derive(Clone, Copy, Debug)]
struct Component {
    weight: f32,
    mean: Vec3,
    inv_cov: Mat3,
    /// log(weight) − ½ log det Σ − (3/2) log 2π
    log_norm: f32,
}

/// K colour Gaussians.
#[derive(Clone, Debug)]
pub struct Gmm {
    comps: Vec<Component>,
}

/// Variance added to each covariance's diagonal, so a flat colour region
/// (one paint, a white wall) keeps a proper density.
const VARIANCE_FLOOR: f32 = 1e-4;

impl Gmm {
    /// Fits `k` components to `colours`: k-means from farthest-point seeds
    /// (deterministic), then each component's weight, mean and covariance.
    pub fn fit(colours: &[Vec3], k: usize) -> Gmm {
        assert!(!colours.is_empty(), "a GMM needs colours");
        let k = k.min(colours.len()).max(1);
        // Farthest-point seeds from the mean.
        let mean = colours.iter().copied().sum::<Vec3>() / colours.len() as f32;
        let mut centres =
            vec![*colours.iter().max_by(|a, b| a.distance_squared(mean).total_cmp(&b.distance_squared(mean))).unwrap()];
        let mut nearest: Vec<f32> = colours.iter().map(|c| c.distance_squared(centres[0])).collect();
        while centres.len() < k {
            let (i, _) = nearest.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap();
            let c = colours[i];
            centres.push(c);
            nearest.iter_mut().zip(colours).for_each(|(d, x)| *d = d.min(x.distance_squared(c)));
        }
        let mut label = vec![0usize; colours.len()];
        for _ in 0..8 {
            for (l, c) in label.iter_mut().zip(colours) {
                *l = (0..k)
                    .min_by(|&a, &b| c.distance_squared(centres[a]).total_cmp(&c.distance_squared(centres[b])))
                    .unwrap();
            }
            let mut sums = vec![(Vec3::ZERO, 0usize); k];
            label.iter().zip(colours).for_each(|(&l, &c)| {
                sums[l].0 += c;
                sums[l].1 += 1;
            });
            for (c, (s, n)) in centres.iter_mut().zip(&sums) {
                if *n > 0 {
                    *c = *s / *n as f32;
                }
            }
        }
        Gmm::from_labels(colours, &label, k)
    }

    /// The components of `colours` grouped by `label` (empty groups dropped).
    fn from_labels(colours: &[Vec3], label: &[usize], k: usize) -> Gmm {
        let n = colours.len() as f32;
        let mut comps = Vec::with_capacity(k);
        for j in 0..k {
            let members: Vec<Vec3> = colours.iter().zip(label).filter(|(_, &l)| l == j).map(|(c, _)| *c).collect();
            if members.is_empty() {
                continue;
            }
            let m = members.iter().copied().sum::<Vec3>() / members.len() as f32;
            let mut cov = Mat3::ZERO;
            for c in &members {
                let d = *c - m;
                cov += Mat3::from_cols(d * d.x, d * d.y, d * d.z);
            }
            cov = cov * (1.0 / members.len() as f32) + Mat3::from_diagonal(Vec3::splat(VARIANCE_FLOOR));
            let det = cov.determinant().max(1e-12);
            let weight = members.len() as f32 / n;
            let log_norm = weight.ln() - 0.5 * det.ln() - 1.5 * (2.0 * std::f32::consts::PI).ln();
            comps.push(Component { weight, mean: m, inv_cov: cov.inverse(), log_norm });
        }
        Gmm { comps }
    }

    /// log p(c) under the mixture (log-sum-exp over components).
    pub fn log_density(&self, c: Vec3) -> f32 {
        let terms: Vec<f32> = self
            .comps
            .iter()
            .map(|k| {
                let d = c - k.mean;
                k.log_norm - 0.5 * d.dot(k.inv_cov * d)
            })
            .collect();
        let top = terms.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        top + terms.iter().map(|t| (t - top).exp()).sum::<f32>().ln()
    }

    /// GrabCut's step: each colour to its most likely component, then the
    /// components re-estimated from those groups.
    pub fn refit(&self, colours: &[Vec3]) -> Gmm {
        let label: Vec<usize> = colours
            .iter()
            .map(|&c| {
                (0..self.comps.len())
                    .max_by(|&a, &b| self.component_log(a, c).total_cmp(&self.component_log(b, c)))
                    .unwrap_or(0)
            })
            .collect();
        Gmm::from_labels(colours, &label, self.comps.len())
    }

    fn component_log(&self, j: usize, c: Vec3) -> f32 {
        let k = &self.comps[j];
        let d = c - k.mean;
        k.log_norm - 0.5 * d.dot(k.inv_cov * d)
    }

    pub fn weights(&self) -> Vec<f32> {
        self.comps.iter().map(|c| c.weight).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_colour_clusters_are_found_and_scored() {
        let mut colours = Vec::new();
        for k in 0..200 {
            let e = (k % 7) as f32 * 0.005;
            colours.push(if k % 2 == 0 { Vec3::new(0.9, 0.1 + e, 0.1) } else { Vec3::new(0.1, 0.2, 0.8 + e) });
        }
        let g = Gmm::fit(&colours, 2);
        let w = g.weights();
        assert!((w[0] - 0.5).abs() < 1e-6 && (w[1] - 0.5).abs() < 1e-6, "{w:?}");
        assert!(g.log_density(Vec3::new(0.9, 0.11, 0.1)) > g.log_density(Vec3::new(0.5, 0.9, 0.5)) + 10.0);
        let again = g.refit(&colours);
        assert_eq!(again.weights().len(), 2);
    }
}

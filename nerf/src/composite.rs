//! Volume rendering (NeRF, Mildenhall et al. 2020, eq. 3; JaxNeRF's
//! `volumetric_rendering`): the field's σ and colour at the samples become a
//! pixel colour, an opacity and a depth.
//!
//! δᵢ = t_{i+1} − tᵢ is scaled by ‖d‖ to a distance; the last δ is 1e10 (the
//! ray continues to infinity) or, for a fit, the distance to the far bound.
//! The weights `wᵢ = Tᵢ·αᵢ`, `Tᵢ = exp(−Σ_{j<i} σⱼδⱼ)`, `αᵢ = −expm1(−σᵢδᵢ)`
//! are autodiff's [`Tape::volume_weights`], stable for any σδ ≥ 0. The
//! renderer records them, the colour, opacity and depth as one op
//! ([`Tape::volume_render`], equal to the chain it fuses), or as that chain
//! under [`autodiff::kernels::reference`].

use crate::rays::Rays;
use autodiff::kernels;
use autodiff::ops::volume::{self, Rendering};
use autodiff::{Float, Tape, Var};
use ndarray::Array2;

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
    composite_over(tape, sigma, rgb, t, rays, &bg, LastDelta::Infinite)
}

/// The core of volume rendering: σ `(R·S, 1)` and rgb `(R·S, 3)` with
/// distances δ `(R, S)` give the colour `Σ wᵢcᵢ` `(R, 3)` and the weights
/// `(R, S)` (autodiff's composed chain; the peers' W2 workload records it).
pub use autodiff::ops::volume::weighted_colour;

/// JaxNeRF's last δ: the ray continues to infinity behind its last sample.
pub const LAST_DELTA: f32 = 1e10;

/// How far the last sample's interval reaches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LastDelta {
    /// JaxNeRF: [`LAST_DELTA`], to infinity.
    Infinite,
    /// To the ray's own far bound: `far − t_last` plus half a bin.
    ToFar,
    /// [`LastDelta::ToFar`] of ray 0, for every ray: how the shipped priors
    /// were trained (all their rays share near/far; only the jitter of the
    /// last sample differs), kept so that their logged losses replay.
    ToFarOfRayZero,
}

impl LastDelta {
    /// The last δ (in depth units) of ray `ray` with depths `t`.
    fn of(self, rays: &Rays, t: &Array2<f32>, ray: usize) -> f32 {
        match self {
            LastDelta::Infinite => LAST_DELTA,
            LastDelta::ToFar => {
                let (near, far, s) = (rays.near[ray], rays.far[ray], t.ncols());
                (far - t[[ray, s - 1]]).max(0.0) + 0.5 * (far - near) / s as f32
            }
            LastDelta::ToFarOfRayZero => LastDelta::ToFar.of(rays, t, 0),
        }
    }
}

/// Like [`composite`], over a background colour per ray `(R, 3)` (or one
/// colour, `(1, 3)`): `C = Σ wᵢcᵢ + (1 − Σ wᵢ)·bg`, with the last sample's
/// δ = `last_delta` (×‖d‖). With [`LastDelta::Infinite`] any density at the last
/// sample makes the ray opaque and the gradient that could make it
/// transparent, δ·e^{−σδ}, vanishes; [`LastDelta::ToFar`] instead ends the
/// ray at its far bound, so the background shows through empty space.
pub fn composite_over<F: Float>(
    tape: &mut Tape<F>,
    sigma: Var,
    rgb: Var,
    t: &Array2<f32>,
    rays: &Rays,
    background: &Array2<f32>,
    last_delta: LastDelta,
) -> Composite {
    let (r, s) = t.dim();
    let mut delta = Array2::<F>::zeros((r, s));
    for ray in 0..r {
        let d = rays.dirs.row(ray);
        let norm = d.dot(&d).sqrt();
        let last_delta = last_delta.of(rays, t, ray);
        for k in 0..s {
            let dt = if k + 1 < s { t[[ray, k + 1]] - t[[ray, k]] } else { last_delta };
            delta[[ray, k]] = F::c((dt * norm) as f64);
        }
    }
    let tt = t.mapv(|v| F::c(v as f64));
    let bg = background.mapv(|b| F::c(b as f64));
    let parts = if kernels::fast(kernels::Fast::FusedComposite) && !kernels::reference() {
        let packed = tape.volume_render(sigma, rgb, delta, tt, bg);
        Rendering::of_packed(tape, packed)
    } else {
        let delta = tape.constant(delta.into_dyn());
        let tt = tape.constant(tt.into_dyn());
        let bg = background.iter().any(|&b| b != 0.0).then(|| tape.constant(bg.into_dyn()));
        volume::composed(tape, sigma, rgb, delta, tt, bg)
    };
    let Rendering { color, opacity, depth, weights } = parts;
    Composite { color, opacity, depth, weights }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::sampling::stratified;
    use ndarray::ArrayD;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn one_ray(s: usize) -> (Rays, Array2<f32>) {
        let rays = Rays {
            origins: Array2::zeros((1, 3)),
            dirs: ndarray::arr2(&[[0.0, 0.0, -1.0]]),
            near: ndarray::arr1(&[2.0]),
            far: ndarray::arr1(&[4.0]),
        };
        let t = stratified(&rays, s, false, &mut ChaCha8Rng::seed_from_u64(0));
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

    /// One 32×32 view of procedural car 0 at the canonical angle, as the
    /// fit benches train on.
    pub(crate) fn one_car_view() -> Vec<crate::views::TrainView> {
        use scene::dataset::cars::{dataset_scene, render_view};
        use scene::{procedural::car, render::PreparedMesh};
        let scene = PreparedMesh::new(car(0, 0).1).unwrap();
        let rig = geometry::rig::Rig::default();
        let img = render_view(&rig, &scene, 0.0, &dataset_scene(), String::new()).0.image.unwrap();
        vec![crate::views::TrainView::new(&rig.camera(0.0), &img, None).unwrap()]
    }

    /// A coarse + fine fit (the `paper` preset's two passes, shrunk: the fine
    /// pass's merged depths come column-major) trains to the same weights,
    /// bit for bit, with the fused op as with the chain of ops.
    #[test]
    fn a_coarse_and_fine_fit_is_the_same_with_the_fused_op_and_the_chain() {
        use crate::config::{FitConfig, Preset};
        use crate::field::FieldConfig;
        use crate::train::Trainer;
        use autodiff::kernels::{set_fast, Fast};
        let views = one_car_view();
        let mut cfg = FitConfig::preset(Preset::Paper);
        cfg.model.field = FieldConfig { depth: 2, width: 32, skip: None, ..cfg.model.field };
        (cfg.model.coarse_samples, cfg.model.fine_samples, cfg.train.rays_per_step) = (16, 16, 128);
        let (mut fused, mut chain) = (Trainer::new(cfg.clone()), Trainer::new(cfg));
        let mut losses = Vec::new();
        for _ in 0..3 {
            let a = fused.step(&views).unwrap().loss;
            set_fast(Fast::FusedComposite, false);
            let b = chain.step(&views);
            set_fast(Fast::FusedComposite, true);
            losses.push((a.to_bits(), b.unwrap().loss.to_bits()));
        }
        assert!(losses.iter().all(|(a, b)| a == b), "losses differ: {losses:?}");
        for id in fused.model.params.ids() {
            let name = fused.model.params.name(id);
            let (a, b) = (fused.model.params.value(id), chain.model.params.value(chain.model.params.id(name).unwrap()));
            assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()), "{name} differs");
        }
    }
}

//! The pixel loss of the generator (Fig. 2's pixel half): L2 of the coarse
//! render plus the fine one, summed as in JaxNeRF, or the paper's weighted
//! L2 (eqs. 5–6, weights from `views::pixel_weights`), optionally over a
//! random background per ray so that opacity is learned.

use crate::config::TrainConfig;
use crate::model::Model;
use crate::views::RayBatch;
use autodiff::{Float, Tape, Var};
use ndarray::Array2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The pixel loss of `batch` (targets composited over black): returns (total
/// loss, loss of the final render). With `cfg.random_background`, each ray
/// gets a random background colour and its target is re-composited over it.
pub fn pixel_loss<F: Float>(
    model: &Model<F>,
    cfg: &TrainConfig,
    tape: &mut Tape<F>,
    batch: &RayBatch,
    rng: &mut ChaCha8Rng,
) -> (Var, Var) {
    let rays = &batch.rays;
    let (bg, target) = if cfg.random_background {
        let bg = Array2::from_shape_simple_fn((rays.len(), 3), || rng.gen_range(0.0f32..1.0));
        // target over black + (1 − α)·bg: the same image over bg.
        let target = &batch.target + &(&bg * &batch.alpha.mapv(|a| 1.0 - a));
        (bg, target)
    } else {
        (Array2::from_shape_fn((1, 3), |(_, c)| model.cfg.background[c]), batch.target.clone())
    };
    let out = model.render_rays(tape, rays, &bg, true, rng);
    let tv = tape.constant(target.mapv(|v| F::c(v as f64)).into_dyn());
    let w = batch.weights.mapv(|v| F::c(v as f64)).into_dyn();
    let weighted = cfg.weighted_beta.is_some();
    let loss_of = |t: &mut Tape<F>, c: Var| if weighted { t.weighted_mse(c, tv, &w) } else { t.mse(c, tv) };
    let lc = loss_of(tape, out.coarse);
    match out.fine {
        Some(f) => {
            let lf = loss_of(tape, f);
            (tape.add(lc, lf), lf)
        }
        None => (lc, lc),
    }
}

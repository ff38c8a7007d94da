//! One iteration of the paper's training flow (Fig. 2), alternating:
//!
//! 1. **D step** — real views (of other cars, unposed, each with its own
//!    canonical view as the condition) against the generator's latest views
//!    (detached, conditioned on the target's canonical view): eq. (3).
//! 2. **G step** — the pixel L2 on the canonical view (and on the mirrored
//!    canonical at 180° with the symmetry assumption), plus λ × eq. (1) on
//!    views rendered at random poses on the ring.
//!
//! Generator and discriminator share one `ParamStore` (one tape per step)
//! under the prefixes `coarse.`/`fine.` and `disc.`, each with its own Adam.
//! Images enter the discriminator in [−1, 1].

use crate::discriminator::{DiscConfig, Discriminator};
use crate::loss::{discriminator_loss, generator_loss};
use autodiff::optim::Adam;
use autodiff::{Error, Tape, Var};
use ndarray::{Array2, ArrayD};
use nerf::dataset::cars::ImagePipeline;
use nerf::fit::{FitConfig, Model, TrainView};
use nerf::image::Image;
use nerf::volume::camera_rays;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The adversarial settings (defaults documented on each field).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdvConfig {
    /// Generated views per G step (the paper: 16; default 4 on a CPU).
    pub batch: usize,
    /// λ, the weight of eq. (1) against the pixel loss (default 0.05).
    pub adv_weight: f64,
    /// Discriminator learning rate (default 2e-4, DCGAN's).
    pub d_lr: f64,
    /// Use the mirrored canonical view as the truth at 180° (default on).
    pub symmetry: bool,
    pub disc: DiscConfig,
}

impl Default for AdvConfig {
    fn default() -> Self {
        AdvConfig { batch: 4, adv_weight: 0.05, d_lr: 2e-4, symmetry: true, disc: DiscConfig::default() }
    }
}

/// A real view for the discriminator and the canonical view of its car.
#[derive(Clone, Debug)]
pub struct RealView {
    pub image: Image,
    pub canonical: Image,
}

/// Losses of one iteration.
#[derive(Clone, Copy, Debug)]
pub struct AdvStats {
    pub pixel: f32,
    pub generator: f32,
    pub discriminator: f32,
}

/// Generator, discriminator, their optimizers and the random stream.
pub struct AdversarialTrainer {
    pub model: Model,
    pub disc: Discriminator,
    pub cfg: AdvConfig,
    g_adam: Adam<f32>,
    d_adam: Adam<f32>,
    pub step: u64,
    rng: ChaCha8Rng,
    pipe: ImagePipeline,
    fakes: Option<(ArrayD<f32>, ArrayD<f32>)>,
}

/// An image as `(1, 3, H, W)` in [−1, 1].
pub fn to_nchw(img: &Image) -> ArrayD<f32> {
    let (w, h) = (img.width as usize, img.height as usize);
    ArrayD::from_shape_fn(vec![1, 3, h, w], |ix| 2.0 * img.data[ix[2] * w + ix[3]][ix[1]] - 1.0)
}

fn stack(images: &[ArrayD<f32>]) -> ArrayD<f32> {
    let views: Vec<_> = images.iter().map(|a| a.view()).collect();
    ndarray::concatenate(ndarray::Axis(0), &views).expect("same shapes")
}

impl AdversarialTrainer {
    /// A fresh generator (`fit`) and discriminator (`adv`).
    pub fn new(fit: FitConfig, adv: AdvConfig) -> Result<Self, Error> {
        let seed = fit.seed;
        let mut model = Model::new(fit);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6469_7363);
        let disc = Discriminator::new(adv.disc.clone(), &mut model.params, "disc", &mut rng)?;
        let g_adam = Adam::new(model.cfg.lr_init);
        let mut d_adam = Adam::new(adv.d_lr);
        d_adam.beta1 = 0.5; // DCGAN's β₁ for the discriminator
        Ok(AdversarialTrainer {
            model,
            disc,
            cfg: adv,
            g_adam,
            d_adam,
            step: 0,
            rng,
            pipe: ImagePipeline::default(),
            fakes: None,
        })
    }

    /// One D step then one G step. `canonical` is the target's single view
    /// at pose 0; `reals` come from the dataset of other cars.
    pub fn step(&mut self, canonical: &Image, reals: &[RealView]) -> Result<AdvStats, Error> {
        if reals.is_empty() {
            return Err(Error::Shape("adversarial training needs real views of other cars".into()));
        }
        let b = self.cfg.batch.max(1);
        let cond = to_nchw(canonical);
        // --- D step: reals vs the last generated batch (detached).
        let mut d_loss = f32::NAN;
        if let Some((fake, fake_cond)) = self.fakes.take() {
            let picks: Vec<&RealView> = (0..b).map(|_| &reals[self.rng.gen_range(0..reals.len())]).collect();
            let real = stack(&picks.iter().map(|r| to_nchw(&r.image)).collect::<Vec<_>>());
            let real_cond = stack(&picks.iter().map(|r| to_nchw(&r.canonical)).collect::<Vec<_>>());
            let mut t = Tape::new();
            let (rv, rc, fv, fc) = (t.constant(real), t.constant(real_cond), t.constant(fake), t.constant(fake_cond));
            let zr = self.disc.forward(&mut t, &mut self.model.params, rv, rc, true)?;
            let zf = self.disc.forward(&mut t, &mut self.model.params, fv, fc, true)?;
            let l = discriminator_loss(&mut t, zr, zf);
            d_loss = t.value(l)[[]];
            let g = t.backward(l);
            check(d_loss, g.all_finite(), self.step, "discriminator")?;
            self.d_adam.step_where(&mut self.model.params, &g, |n| n.starts_with("disc."));
        }
        // --- G step: pixel loss on the canonical (and mirrored 180°) view + λ·eq. (1).
        let mut t = Tape::new();
        let mut views = vec![TrainView::new(&self.pipe.final_camera(0.0), canonical, self.model.cfg.weighted_beta)];
        if self.cfg.symmetry {
            views.push(TrainView::new(
                &self.pipe.final_camera(180.0),
                &canonical.mirrored(),
                self.model.cfg.weighted_beta,
            ));
        }
        let mut pixel = None;
        for v in &views {
            let (l, _) = self.model.pixel_loss(&mut t, &v.rays, v.target.clone(), &v.alpha, &v.weights, &mut self.rng);
            pixel = Some(match pixel {
                Some(p) => t.add(p, l),
                None => l,
            });
        }
        let pixel = pixel.expect("at least the canonical view");
        let black = Array2::zeros((1, 3));
        let (s, w) = (self.pipe.out_size as usize, self.pipe.out_size as usize);
        let mut images: Vec<Var> = Vec::with_capacity(b);
        for _ in 0..b {
            let theta = self.rng.gen_range(0.0f32..360.0);
            let rays = camera_rays(&self.pipe.final_camera(theta));
            let (_, _, c) = self.model.render_rays(&mut t, &rays, &black, true, &mut self.rng);
            let img = t.reshape(c.color, &[1, s, w, 3]);
            let img = t.permute(img, &[0, 3, 1, 2]);
            let img = t.mul_scalar(img, 2.0);
            images.push(t.add_scalar(img, -1.0));
        }
        let fake = t.concat(&images, 0);
        let fake_cond = stack(&vec![cond; b]);
        let fc = t.constant(fake_cond.clone());
        let zf = self.disc.forward(&mut t, &mut self.model.params, fake, fc, true)?;
        let adv = generator_loss(&mut t, zf);
        let weighted = t.mul_scalar(adv, self.cfg.adv_weight as f32);
        let total = t.add(pixel, weighted);
        let (pv, gv) = (t.value(pixel)[[]], t.value(adv)[[]]);
        self.fakes = Some((t.value(fake).clone(), fake_cond));
        let g = t.backward(total);
        check(pv + gv, g.all_finite(), self.step, "generator")?;
        self.g_adam.lr = self.model.cfg.schedule().at(self.step);
        self.g_adam.step_where(&mut self.model.params, &g, |n| !n.starts_with("disc."));
        self.step += 1;
        Ok(AdvStats { pixel: pv, generator: gv, discriminator: d_loss })
    }
}

impl AdversarialTrainer {
    /// Writes the generator as a checkpoint `svrf render` and `svrf eval`
    /// read (the discriminator's weights ride along under `disc.`).
    pub fn save_generator(&self, dir: &std::path::Path) -> Result<std::path::PathBuf, nerf::fit::FitError> {
        nerf::fit::write_checkpoint(dir, &self.model, None, self.step, 0)
    }
}

fn check(loss: f32, grads_finite: bool, step: u64, who: &str) -> Result<(), Error> {
    if loss.is_finite() && grads_finite {
        Ok(())
    } else {
        Err(Error::Shape(format!("non-finite {who} loss or gradient at step {step}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nerf::dataset::cars::dataset_scene;
    use nerf::scene::procedural::car;
    use nerf::scene::render::PreparedMesh;

    /// A few iterations run, every loss is finite, and the discriminator
    /// learns to tell reals from the generator's views.
    #[test]
    fn adversarial_iterations_train_both_networks() {
        let pipe = ImagePipeline::default();
        let render = |i: usize, a: f32| {
            let s = PreparedMesh::new(car(5, i).1).unwrap();
            pipe.view(&s, a, &dataset_scene(), String::new()).0.image.unwrap()
        };
        let reals: Vec<RealView> = (1..4)
            .flat_map(|i| [30.0, 120.0].map(|a| RealView { image: render(i, a), canonical: render(i, 0.0) }))
            .collect();
        let canonical = render(0, 0.0);
        let mut fit = FitConfig::preset("fast").unwrap();
        fit.steps = 20;
        let adv = AdvConfig { batch: 2, ..AdvConfig::default() };
        let mut tr = AdversarialTrainer::new(fit, adv).unwrap();
        let mut d_losses = Vec::new();
        for k in 0..14 {
            let s = tr.step(&canonical, &reals).unwrap();
            assert!(s.pixel.is_finite() && s.generator.is_finite());
            if k > 0 {
                assert!(s.discriminator.is_finite());
                d_losses.push(s.discriminator);
            }
        }
        let first: f32 = d_losses[..3].iter().sum::<f32>() / 3.0;
        let last: f32 = d_losses[d_losses.len() - 3..].iter().sum::<f32>() / 3.0;
        assert!(last < first, "discriminator loss {first} → {last}");
        assert!(tr.fakes.as_ref().unwrap().0.shape() == [2, 3, 32, 32]);
    }

    #[test]
    fn needs_real_views() {
        let mut tr = AdversarialTrainer::new(FitConfig::preset("fast").unwrap(), AdvConfig::default()).unwrap();
        let e = tr.step(&Image::new(32, 32), &[]).unwrap_err().to_string();
        assert!(e.contains("real views"), "{e}");
    }
}

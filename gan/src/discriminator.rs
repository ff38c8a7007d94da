//! The conditional discriminator (Sec. 2.7): D(x | c) for a view x and the
//! canonical view c, both `(N, 3, H, W)`, concatenated channel-wise to
//! `(N, 6, H, W)`; then per width a 4×4 stride-2 convolution (padding 1),
//! a normalisation (none on the first layer, as in DCGAN and the peers'
//! W3), LeakyReLU(0.2); flattened in C, H, W order; a dense layer to one
//! logit. The paper names the kind of layers (Sec. 2.7: 4×4 stride-2
//! convolutions, LeakyReLU 0.2, batch norm, a dense last layer) but no
//! widths; the default widths 64, 128, 256 are ours (DCGAN's, as the peers'
//! W3). Instance norm (GRAF) and spectral norm (Miyato et al.
//! 2018, one power iteration a step) are options.
//!
//! **Pose-aware D** (the paper's future work 3; ours in form): with
//! `pose_channels`, two constant channels sin θ and cos θ of the view's ring
//! angle join the input, `(N, 8, H, W)`. Reals carry their dataset poses and
//! fakes the poses they were rendered at, so D can judge whether a view looks
//! like the car *from that angle*.

use autodiff::nn::{BatchNorm2d, Conv2d, Init, InstanceNorm2d, Linear, ParamId, ParamStore};
use autodiff::{Activation, Error, Float, Tape, Var};
use ndarray::{Array1, ArrayD, Ix2};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The normalisation after every convolution but the first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Norm {
    Batch,
    Instance,
    None,
}

/// The discriminator's shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscConfig {
    /// Channels of one image (3); the input is twice that.
    pub image_channels: usize,
    /// Image size (square).
    pub image_size: usize,
    /// Output channels of each 4×4 stride-2 convolution.
    pub widths: Vec<usize>,
    pub norm: Norm,
    /// Spectral normalisation of every convolution and the dense layer.
    pub spectral: bool,
    pub slope: f64,
    /// sin θ and cos θ of the view's ring angle as two more input channels.
    #[serde(default)]
    pub pose_channels: bool,
}

impl Default for DiscConfig {
    /// The paper's kind of layers at 32×32, with our widths.
    fn default() -> Self {
        DiscConfig {
            image_channels: 3,
            image_size: 32,
            widths: vec![64, 128, 256],
            norm: Norm::Batch,
            spectral: false,
            slope: 0.2,
            pose_channels: false,
        }
    }
}

enum NormLayer {
    Batch(BatchNorm2d),
    Instance(InstanceNorm2d),
}

/// The discriminator's layers (weights in a `ParamStore`).
pub struct Discriminator {
    pub cfg: DiscConfig,
    convs: Vec<Conv2d>,
    norms: Vec<Option<NormLayer>>,
    fc: Linear,
    /// Power-iteration vectors u of spectral norm, one per weight (buffers).
    sn_u: Vec<ParamId>,
}

impl Discriminator {
    /// Registers the layers under `name`. Errors when the image size does
    /// not halve cleanly through the layers.
    pub fn new<F: Float>(
        cfg: DiscConfig,
        store: &mut ParamStore<F>,
        name: &str,
        rng: &mut impl Rng,
    ) -> Result<Self, Error> {
        let mut size = cfg.image_size;
        let mut cin = 2 * cfg.image_channels + if cfg.pose_channels { 2 } else { 0 };
        let (mut convs, mut norms) = (Vec::new(), Vec::new());
        for (i, &w) in cfg.widths.iter().enumerate() {
            if size < 2 || !size.is_multiple_of(2) {
                return Err(Error::Shape(format!(
                    "discriminator: image size {} does not halve {} times",
                    cfg.image_size,
                    cfg.widths.len()
                )));
            }
            convs.push(Conv2d::new(store, &format!("{name}.conv{i}"), cin, w, 4, 2, 1, rng));
            norms.push(match (i, cfg.norm) {
                (0, _) | (_, Norm::None) => None,
                (_, Norm::Batch) => Some(NormLayer::Batch(BatchNorm2d::new(store, &format!("{name}.bn{i}"), w))),
                (_, Norm::Instance) => {
                    Some(NormLayer::Instance(InstanceNorm2d::new(store, &format!("{name}.in{i}"), w, true)))
                }
            });
            cin = w;
            size /= 2;
        }
        let features = cin * size * size;
        let fc = Linear::new(store, &format!("{name}.fc"), features, 1, Init::GlorotUniform, rng);
        let mut sn_u = Vec::new();
        if cfg.spectral {
            for (i, c) in convs.iter().enumerate() {
                let u = Init::HeNormal.tensor::<F>(&[c.out_ch], 1, 1, rng);
                sn_u.push(store.add_buffer(format!("{name}.conv{i}.sn_u"), normalize(u)));
            }
            sn_u.push(store.add_buffer(format!("{name}.fc.sn_u"), ArrayD::from_elem(vec![1], F::one())));
        }
        Ok(Discriminator { cfg, convs, norms, fc, sn_u })
    }

    /// Logits `(N, 1)` of views `x` given canonical views `c`, both
    /// `(N, 3, H, W)`. `train` selects batch statistics (and updates the
    /// running statistics and the spectral-norm vectors).
    pub fn forward<F: Float>(
        &self,
        tape: &mut Tape<F>,
        store: &mut ParamStore<F>,
        x: Var,
        c: Var,
        train: bool,
    ) -> Result<Var, Error> {
        self.forward_posed(tape, store, x, c, None, train)
    }

    /// [`Discriminator::forward`] with the views' ring angles in degrees
    /// (required with `pose_channels`, ignored without).
    pub fn forward_posed<F: Float>(
        &self,
        tape: &mut Tape<F>,
        store: &mut ParamStore<F>,
        x: Var,
        c: Var,
        thetas_deg: Option<&[f32]>,
        train: bool,
    ) -> Result<Var, Error> {
        let (xs, cs) = (tape.shape(x).to_vec(), tape.shape(c).to_vec());
        let want = [self.cfg.image_channels, self.cfg.image_size, self.cfg.image_size];
        if xs.len() != 4 || cs != xs || xs[1..] != want {
            return Err(Error::Shape(format!(
                "discriminator: views {xs:?} and canonical views {cs:?} must both be [N, {}, {}, {}]",
                want[0], want[1], want[2]
            )));
        }
        let mut h = if self.cfg.pose_channels {
            let thetas = thetas_deg.filter(|t| t.len() == xs[0]).ok_or_else(|| {
                Error::Shape(format!("discriminator: a pose-aware D needs one angle per view ({} views)", xs[0]))
            })?;
            let n = xs[0];
            let pose = ArrayD::from_shape_fn(vec![n, 2, xs[2], xs[3]], |ix| {
                let t = thetas[ix[0]].to_radians();
                F::c(if ix[1] == 0 { t.sin() } else { t.cos() } as f64)
            });
            let p = tape.constant(pose);
            tape.concat(&[x, c, p], 1)
        } else {
            tape.concat(&[x, c], 1)
        };
        for (i, conv) in self.convs.iter().enumerate() {
            let w = self.weight(tape, store, conv.w, i, train);
            let b = tape.param(store, conv.b);
            h = tape.conv2d(h, w, b, conv.stride, conv.pad);
            h = match &self.norms[i] {
                Some(NormLayer::Batch(bn)) => bn.forward(tape, store, h, train)?,
                Some(NormLayer::Instance(inorm)) => inorm.forward(tape, store, h),
                None => h,
            };
            h = tape.leaky_relu(h, F::c(self.cfg.slope));
        }
        let n = xs[0];
        let features = tape.shape(h)[1..].iter().product();
        let flat = tape.reshape(h, &[n, features]);
        let w = self.weight(tape, store, self.fc.w, self.convs.len(), train);
        let b = tape.param(store, self.fc.b);
        Ok(tape.linear(flat, w, b, Activation::Identity))
    }

    /// A weight as the network uses it: itself, or W/σ(W) with spectral norm.
    /// σ = uᵀ W v is differentiated with u and v held fixed (Miyato et al.),
    /// after one power iteration `v = Wᵀu/‖Wᵀu‖`, `u = Wv/‖Wv‖`.
    fn weight<F: Float>(
        &self,
        tape: &mut Tape<F>,
        store: &mut ParamStore<F>,
        id: ParamId,
        k: usize,
        train: bool,
    ) -> Var {
        let w = tape.param(store, id);
        if !self.cfg.spectral {
            return w;
        }
        let shape = tape.shape(w).to_vec();
        // Rows index the outputs: (O, C·k·k) for a conv, (1, in) for the dense (in, 1) weight.
        let wm_arr = if shape.len() == 4 {
            tape.value(w).clone().into_shape_with_order((shape[0], shape[1..].iter().product::<usize>())).expect("OIHW")
        } else {
            tape.value(w).view().into_dimensionality::<Ix2>().expect("2-D").t().to_owned()
        };
        let u0: Array1<F> = store.value(self.sn_u[k]).view().into_dimensionality().expect("1-D").to_owned();
        let v = normalize(wm_arr.t().dot(&u0).into_dyn()).into_dimensionality::<ndarray::Ix1>().expect("1-D");
        let u = normalize(wm_arr.dot(&v).into_dyn());
        if train {
            *store.value_mut(self.sn_u[k]) = u.clone();
        }
        let wm = if shape.len() == 4 { tape.reshape(w, &[shape[0], wm_arr.ncols()]) } else { tape.transpose(w, 0, 1) };
        let vv = tape.constant(v.insert_axis(ndarray::Axis(1)).into_dyn());
        let wv = tape.matmul(wm, vv);
        let uu = tape.constant(u.insert_axis(ndarray::Axis(1)));
        let prod = tape.mul(wv, uu);
        let sigma = tape.sum(prod);
        tape.div(w, sigma)
    }
}

fn normalize<F: Float>(v: ArrayD<F>) -> ArrayD<F> {
    let n = v.iter().map(|x| *x * *x).sum::<F>().sqrt().max(F::c(1e-12));
    v.mapv(|x| x / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use autodiff::check::{gradcheck, uniform, GradcheckOptions};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn small(norm: Norm, spectral: bool) -> DiscConfig {
        DiscConfig {
            image_channels: 3,
            image_size: 8,
            widths: vec![4, 6],
            norm,
            spectral,
            slope: 0.2,
            pose_channels: false,
        }
    }

    #[test]
    fn paper_layout_matches_the_peers_w3_parameter_count() {
        let mut s = ParamStore::<f32>::new();
        Discriminator::new(DiscConfig::default(), &mut s, "d", &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
        assert_eq!(s.num_trainable(), 666_817);
    }

    /// ∂logits/∂(view) — the gradient the generator receives — checked
    /// against finite differences for every normalisation (evaluation mode
    /// for batch norm, so the checked function is pure).
    #[test]
    fn gradcheck_input_gradient_for_every_option() {
        for (norm, spectral) in [(Norm::Batch, false), (Norm::Instance, false), (Norm::None, true)] {
            let mut s = ParamStore::<f64>::new();
            let d = Discriminator::new(small(norm, spectral), &mut s, "d", &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
            let x = uniform(&[2, 3, 8, 8], -1.0, 1.0, 2);
            let c = uniform(&[2, 3, 8, 8], -1.0, 1.0, 3);
            let store = std::cell::RefCell::new(s);
            let r = gradcheck(
                |t, v| d.forward(t, &mut store.borrow_mut(), v[0], v[1], false).unwrap(),
                &[x, c],
                &GradcheckOptions::default(),
            );
            assert!(r.passed(), "{norm:?} spectral={spectral}: {r}");
        }
    }

    #[test]
    fn spectral_norm_bounds_the_largest_singular_value() {
        let mut s = ParamStore::<f64>::new();
        let d = Discriminator::new(small(Norm::None, true), &mut s, "d", &mut ChaCha8Rng::seed_from_u64(4)).unwrap();
        let x = uniform(&[1, 3, 8, 8], -1.0, 1.0, 5);
        let mut sigma = 0.0;
        for _ in 0..30 {
            let mut t = Tape::new();
            let w = d.weight(&mut t, &mut s, d.convs[1].w, 1, true);
            let m = t.value(w).clone().into_shape_with_order((6, 4 * 16)).unwrap();
            // Largest singular value of the normalised weight by many power iterations.
            let mut v = ndarray::Array1::from_elem(64, 1.0);
            for _ in 0..200 {
                let u = m.dot(&v);
                v = m.t().dot(&u);
                let n = v.dot(&v).sqrt();
                v /= n;
            }
            sigma = m.dot(&v).dot(&m.dot(&v)).sqrt();
        }
        assert!((sigma - 1.0).abs() < 1e-3, "σ(W/σ) = {sigma}");
        let mut t = Tape::new();
        let (xv, cv) = (t.constant(x.clone()), t.constant(x));
        let logits = d.forward(&mut t, &mut s, xv, cv, true).unwrap();
        assert_eq!(t.shape(logits), &[1, 1]);
    }

    #[test]
    fn bad_shapes_are_errors() {
        let mut s = ParamStore::<f32>::new();
        let d = Discriminator::new(DiscConfig::default(), &mut s, "d", &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
        let mut t = Tape::new();
        let x = t.constant(ArrayD::zeros(vec![2, 3, 16, 16]));
        let e = d.forward(&mut t, &mut s, x, x, true).unwrap_err().to_string();
        assert!(e.contains("[2, 3, 16, 16]") && e.contains("[N, 3, 32, 32]"), "{e}");
        let bad = DiscConfig { image_size: 12, widths: vec![8, 8, 8], ..DiscConfig::default() };
        assert!(Discriminator::new(bad, &mut s, "e", &mut ChaCha8Rng::seed_from_u64(0)).is_err());
    }
}

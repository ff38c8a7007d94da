//! The image encoder (ours): 3×3 convolutions (padding 1), the first at
//! stride 1 and the rest at stride 2, each followed by the configured
//! normalisation and ReLU. It returns every layer's map, so the pixel
//! conditioning can sample fine and coarse features alike (pixelNeRF
//! samples several ResNet stages), and the global conditioning flattens the
//! last one.

use super::{EncoderConfig, EncoderNorm};
use autodiff::nn::{Conv2d, InstanceNorm2d, ParamStore};
use autodiff::{Tape, Var};
use geometry::image::Image;
use ndarray::{Array4, ArrayD};
use rand::Rng;

/// The conv stack.
#[derive(Clone, Debug)]
pub struct Encoder {
    pub cfg: EncoderConfig,
    convs: Vec<Conv2d>,
    norms: Vec<Option<InstanceNorm2d>>,
}

/// Every layer's map, `(N, Cₗ, Hₗ, Wₗ)`, finest first.
pub struct FeatureMaps {
    pub maps: Vec<Var>,
    /// Spatial size of each map.
    pub sizes: Vec<(usize, usize)>,
}

impl Encoder {
    /// Registers `{name}.conv{l}.w/b` (and instance-norm affines).
    pub fn new(cfg: EncoderConfig, store: &mut ParamStore<f32>, name: &str, rng: &mut impl Rng) -> Encoder {
        let (mut convs, mut norms, mut c_in) = (Vec::new(), Vec::new(), 3);
        for (l, &c) in cfg.widths.iter().enumerate() {
            let stride = if l == 0 { 1 } else { 2 };
            convs.push(Conv2d::new(store, &format!("{name}.conv{l}"), c_in, c, 3, stride, 1, rng));
            norms.push(match cfg.norm {
                EncoderNorm::None => None,
                EncoderNorm::Instance => Some(InstanceNorm2d::new(store, &format!("{name}.norm{l}"), c, true)),
            });
            c_in = c;
        }
        Encoder { cfg, convs, norms }
    }

    /// The spatial size of each map for an input of `h × w`.
    pub fn sizes(&self, h: usize, w: usize) -> Vec<(usize, usize)> {
        let mut s = (h, w);
        self.convs
            .iter()
            .map(|c| {
                s = (c.out_size(s.0), c.out_size(s.1));
                s
            })
            .collect()
    }

    /// Encodes a batch `(N, 3, H, W)`.
    pub fn forward(&self, tape: &mut Tape<f32>, store: &ParamStore<f32>, images: Var) -> FeatureMaps {
        let shape = tape.shape(images).to_vec();
        let sizes = self.sizes(shape[2], shape[3]);
        let mut x = images;
        let mut maps = Vec::with_capacity(self.convs.len());
        for (conv, norm) in self.convs.iter().zip(&self.norms) {
            x = conv.forward(tape, store, x);
            if let Some(n) = norm {
                x = n.forward(tape, store, x);
            }
            x = tape.relu(x);
            maps.push(x);
        }
        FeatureMaps { maps, sizes }
    }
}

/// Images as the encoder's input `(N, 3, H, W)`, colours over black mapped
/// to [−1, 1]. All images must share one size.
pub fn image_batch(images: &[&Image]) -> ArrayD<f32> {
    let (w, h) = (images[0].width as usize, images[0].height as usize);
    Array4::from_shape_fn((images.len(), 3, h, w), |(n, c, y, x)| 2.0 * images[n].data[y * w + x][c] - 1.0).into_dyn()
}

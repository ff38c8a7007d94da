//! The Conv2d layer (NCHW, OIHW weights, He-uniform init, zero bias).

use super::{Init, ParamId, ParamStore};
use crate::{Float, Tape, Var};
use rand::Rng;

/// `y = conv2d(x, W, stride, pad) + b`.
#[derive(Clone, Debug)]
pub struct Conv2d {
    pub w: ParamId,
    pub b: ParamId,
    pub in_ch: usize,
    pub out_ch: usize,
    pub kernel: usize,
    pub stride: usize,
    pub pad: usize,
}

impl Conv2d {
    /// Registers `{name}.w` `[out, in, k, k]` (He-uniform, fan_in = in·k²) and `{name}.b`.
    #[allow(clippy::too_many_arguments)]
    pub fn new<F: Float>(
        store: &mut ParamStore<F>,
        name: &str,
        in_ch: usize,
        out_ch: usize,
        kernel: usize,
        stride: usize,
        pad: usize,
        rng: &mut impl Rng,
    ) -> Self {
        let fan_in = in_ch * kernel * kernel;
        let w = store
            .add(format!("{name}.w"), Init::HeUniform.tensor(&[out_ch, in_ch, kernel, kernel], fan_in, out_ch, rng));
        let b = store.add(format!("{name}.b"), Init::Zeros.tensor(&[out_ch], fan_in, out_ch, rng));
        Conv2d { w, b, in_ch, out_ch, kernel, stride, pad }
    }

    /// Applies the convolution.
    pub fn forward<F: Float>(&self, tape: &mut Tape<F>, store: &ParamStore<F>, x: Var) -> Var {
        let (w, b) = (tape.param(store, self.w), tape.param(store, self.b));
        tape.conv2d(x, w, b, self.stride, self.pad)
    }

    /// Output spatial size for an input of size `hw`.
    pub fn out_size(&self, hw: usize) -> usize {
        (hw + 2 * self.pad - self.kernel) / self.stride + 1
    }
}

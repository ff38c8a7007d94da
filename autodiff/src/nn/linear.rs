//! Linear (dense) layers and the MLP builder with an optional skip
//! concatenation (the NeRF trunk re-reads its input after layer 4).

use super::{Init, ParamId, ParamStore};
use crate::ops::mlp::Head;
use crate::{Activation, Float, Tape, Var};
use rand::Rng;

/// `y = act(x·W + b)`, W `(in, out)` as JaxNeRF and the peers store it.
#[derive(Clone, Debug)]
pub struct Linear {
    pub w: ParamId,
    pub b: ParamId,
    pub in_dim: usize,
    pub out_dim: usize,
}

impl Linear {
    /// Registers `{name}.w` (initialised by `init`) and `{name}.b` (zeros).
    pub fn new<F: Float>(
        store: &mut ParamStore<F>,
        name: &str,
        in_dim: usize,
        out_dim: usize,
        init: Init,
        rng: &mut impl Rng,
    ) -> Self {
        let w = store.add(format!("{name}.w"), init.tensor(&[in_dim, out_dim], in_dim, out_dim, rng));
        let b = store.add(format!("{name}.b"), Init::Zeros.tensor(&[out_dim], in_dim, out_dim, rng));
        Linear { w, b, in_dim, out_dim }
    }

    /// Applies the layer through the fused node.
    pub fn forward<F: Float>(&self, tape: &mut Tape<F>, store: &ParamStore<F>, x: Var, act: Activation) -> Var {
        let (w, b) = (tape.param(store, self.w), tape.param(store, self.b));
        tape.linear(x, w, b, act)
    }

    /// Applies the layer to `[x₁ | x₂ | …]` without forming it
    /// ([`Tape::linear_cat`]; the same bits as `concat`, then [`Linear::forward`]).
    pub fn forward_cat<F: Float>(
        &self,
        tape: &mut Tape<F>,
        store: &ParamStore<F>,
        parts: &[Var],
        act: Activation,
    ) -> Var {
        let (w, b) = (tape.param(store, self.w), tape.param(store, self.b));
        tape.linear_cat(parts, w, b, act)
    }
}

/// A stack of dense layers with one activation, an optional skip that
/// concatenates the MLP's input to the hidden state before a given layer,
/// and an optional output layer.
#[derive(Clone, Debug)]
pub struct Mlp {
    pub hidden: Vec<Linear>,
    pub output: Option<(Linear, Activation)>,
    pub skip_before: Option<usize>,
    pub activation: Activation,
}

/// Builds an [`Mlp`]: `Mlp::builder(63).hidden(8, 256).skip_before(4)`.
#[derive(Clone, Debug)]
pub struct MlpBuilder {
    input: usize,
    depth: usize,
    width: usize,
    skip_before: Option<usize>,
    activation: Activation,
    output: Option<(usize, Activation)>,
    init: Init,
}

impl Mlp {
    /// Starts a builder for inputs of width `input`.
    pub fn builder(input: usize) -> MlpBuilder {
        MlpBuilder {
            input,
            depth: 1,
            width: 64,
            skip_before: None,
            activation: Activation::Relu,
            output: None,
            init: Init::GlorotUniform,
        }
    }

    /// Width of the last hidden layer.
    pub fn hidden_width(&self) -> usize {
        self.hidden.last().map(|l| l.out_dim).unwrap_or(0)
    }

    /// Runs the trunk and returns (last hidden state, output if any). The
    /// hidden layers on either side of the skip are each one fused
    /// [`Tape::mlp`] node (bit for bit the chain of `linear` nodes).
    pub fn forward<F: Float>(&self, tape: &mut Tape<F>, store: &ParamStore<F>, x: Var) -> (Var, Option<Var>) {
        let skip = self.skip_before.unwrap_or(usize::MAX).min(self.hidden.len());
        let stack = |tape: &mut Tape<F>, h: Var, layers: &[Linear]| {
            let params: Vec<(Var, Var)> =
                layers.iter().map(|l| (tape.param(store, l.w), tape.param(store, l.b))).collect();
            tape.mlp(h, &params, self.activation)
        };
        let mut h = stack(tape, x, &self.hidden[..skip]);
        if skip < self.hidden.len() && self.hidden_width() > crate::gemm_thin::MAX_N {
            // JaxNeRF order: [hidden, input]. Wide layers are `linear` nodes
            // anyway, and the first reads the two parts where they are.
            h = self.hidden[skip].forward_cat(tape, store, &[h, x], self.activation);
            h = stack(tape, h, &self.hidden[skip + 1..]);
        } else if skip < self.hidden.len() {
            h = tape.concat(&[h, x], 1);
            h = stack(tape, h, &self.hidden[skip..]);
        }
        let out = self.output.as_ref().map(|(l, act)| l.forward(tape, store, h, *act));
        (h, out)
    }

    /// Runs the trunk and `heads` on its last hidden state, and returns the
    /// heads' outputs side by side, `[o_1 | o_2 | …]`: the layers after the
    /// skip and the heads are one [`Tape::mlp_heads`] node (bit for bit
    /// `concat` of each head's `linear` node on [`Mlp::forward`]'s state).
    /// The output layer, if any, is not run.
    pub fn forward_heads<F: Float>(
        &self,
        tape: &mut Tape<F>,
        store: &ParamStore<F>,
        x: Var,
        heads: &[(&Linear, Activation)],
    ) -> Var {
        let skip = self.skip_before.unwrap_or(usize::MAX).min(self.hidden.len());
        let params = |tape: &mut Tape<F>, layers: &[Linear]| -> Vec<(Var, Var)> {
            layers.iter().map(|l| (tape.param(store, l.w), tape.param(store, l.b))).collect()
        };
        let (mut h, mut rest) = (x, &self.hidden[..]);
        if skip < self.hidden.len() {
            let before = params(tape, &self.hidden[..skip]);
            h = tape.mlp(x, &before, self.activation);
            h = tape.concat(&[h, x], 1);
            rest = &self.hidden[skip..];
        }
        let layers = params(tape, rest);
        let heads: Vec<Head> = heads
            .iter()
            .map(|(l, act)| Head { w: tape.param(store, l.w), b: tape.param(store, l.b), act: *act })
            .collect();
        tape.mlp_heads(h, &layers, self.activation, &heads)
    }
}

impl MlpBuilder {
    /// `depth` hidden layers of `width`.
    pub fn hidden(mut self, depth: usize, width: usize) -> Self {
        self.depth = depth;
        self.width = width;
        self
    }
    /// Concatenate the input to the hidden state before hidden layer `i` (0-based).
    pub fn skip_before(mut self, i: Option<usize>) -> Self {
        self.skip_before = i;
        self
    }
    /// The hidden activation (ReLU by default).
    pub fn activation(mut self, act: Activation) -> Self {
        self.activation = act;
        self
    }
    /// An output layer of `dim` with activation `act`.
    pub fn output(mut self, dim: usize, act: Activation) -> Self {
        self.output = Some((dim, act));
        self
    }
    /// The weight initialiser (Glorot-uniform by default, as JaxNeRF).
    pub fn init(mut self, init: Init) -> Self {
        self.init = init;
        self
    }
    /// Registers the parameters as `{name}.{i}.w/b` and `{name}.out.w/b`.
    pub fn build<F: Float>(self, store: &mut ParamStore<F>, name: &str, rng: &mut impl Rng) -> Mlp {
        let mut hidden = Vec::with_capacity(self.depth);
        let mut fan_in = self.input;
        for i in 0..self.depth {
            if self.skip_before == Some(i) {
                fan_in += self.input;
            }
            hidden.push(Linear::new(store, &format!("{name}.{i}"), fan_in, self.width, self.init, rng));
            fan_in = self.width;
        }
        let output =
            self.output.map(|(d, act)| (Linear::new(store, &format!("{name}.out"), fan_in, d, self.init, rng), act));
        Mlp { hidden, output, skip_before: self.skip_before, activation: self.activation }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{gradcheck, uniform, GradcheckOptions};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn nerf_layout_parameter_count_matches_the_peers() {
        // W1: 63 → 8×256 with skip before layer 4 (595,844 parameters with heads;
        // the trunk alone: 63·256+256 + 3·(256·256+256) + 319·256+256 + 3·(256·256+256)).
        let mut s = ParamStore::<f32>::new();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mlp = Mlp::builder(63).hidden(8, 256).skip_before(Some(4)).build(&mut s, "trunk", &mut rng);
        assert_eq!(mlp.hidden[4].in_dim, 319);
        assert_eq!(s.num_trainable(), 63 * 256 + 256 + 6 * (256 * 256 + 256) + 319 * 256 + 256);
    }

    #[test]
    fn gradcheck_mlp_with_skip() {
        let mut s = ParamStore::<f64>::new();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mlp = Mlp::builder(3)
            .hidden(3, 5)
            .skip_before(Some(2))
            .activation(Activation::Sigmoid)
            .output(2, Activation::Identity)
            .build(&mut s, "m", &mut rng);
        let x = uniform(&[4, 3], -1.0, 1.0, 4);
        let r = gradcheck(|t, v| mlp.forward(t, &s, v[0]).1.unwrap(), &[x], &GradcheckOptions::default());
        assert!(r.passed(), "{r}");
    }
}

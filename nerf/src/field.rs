//! The radiance field: JaxNeRF's MLP (Sec. 2.6 reuses it).
//!
//! `γ(x)` (L = 10 by default) → `depth` dense layers of `width` with ReLU,
//! `γ(x)` concatenated again before layer `skip` → σ head (1, raw) and,
//! with view directions, a linear `width` bottleneck concatenated with
//! `γ(d)` (L = 4) → a `view_width` ReLU layer → rgb (3, sigmoid). Without
//! view directions (scenes with no view-dependent effects) rgb comes
//! straight from the trunk. σ is activated later by [`DensityActivation`].
//!
//! With [`Encoding::HashGrid`] (the `instant` preset) the trunk reads
//! Instant-NGP's multiresolution hash encoding of x instead of γ(x)
//! (`autodiff::ops::hashgrid`; the table is the parameter `{name}.hash`),
//! and the MLP is tiny: the grid holds the detail.

use crate::bound::OBJECT_RADIUS;
use autodiff::nn::{Init, Linear, Mlp, ParamId, ParamStore};
use autodiff::ops::hashgrid::HashGrid;
use autodiff::{Activation, Float, Tape, Var};
use ndarray::{Array2, ArrayD};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// How raw density becomes σ ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DensityActivation {
    /// σ = max(raw, 0) (JaxNeRF).
    Relu,
    /// σ = softplus(raw): never stuck at zero gradient, but never 0 either
    /// (with the last δ = 1e10 every ray ends opaque).
    Softplus,
}

/// How the trunk sees a point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Encoding {
    /// NeRF's positional encoding γ(x) with `l_xyz` frequencies (eq. 4 of Mildenhall et al.).
    #[default]
    Frequency,
    /// Instant-NGP's multiresolution hash encoding of the field frame's cube.
    HashGrid(HashGrid),
}

impl Encoding {
    /// Instant-NGP's grid scaled to our scenes (ours): 12 levels of 2
    /// features from 8 to 256 cells across the object's cube, 2¹⁵ rows a
    /// level (the coarse levels dense, the fine ones hashed). The images are
    /// 32–128 px, so finer levels only add collisions and floaters.
    pub fn instant() -> Encoding {
        Encoding::HashGrid(HashGrid { levels: 12, features: 2, log2_table: 15, min_resolution: 8, max_resolution: 256 })
    }
}

/// The field's shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldConfig {
    /// γ(x) (NeRF) or a hash grid (Instant-NGP); absent in checkpoints
    /// written before the hash grid: γ(x).
    #[serde(default)]
    pub encoding: Encoding,
    pub depth: usize,
    pub width: usize,
    /// Concatenate γ(x) before this trunk layer (0-based); JaxNeRF: 5.
    pub skip: Option<usize>,
    pub l_xyz: usize,
    pub l_dir: usize,
    pub use_viewdirs: bool,
    pub view_width: usize,
    pub density: DensityActivation,
    /// Std of Gaussian noise added to raw density while training (0: none).
    pub density_noise: f32,
}

impl FieldConfig {
    /// JaxNeRF's layout: 8×256, skip before layer 5 (after layer 4), view branch 128.
    pub fn paper() -> Self {
        FieldConfig {
            encoding: Encoding::Frequency,
            depth: 8,
            width: 256,
            skip: Some(5),
            l_xyz: 10,
            l_dir: 4,
            use_viewdirs: true,
            view_width: 128,
            density: DensityActivation::Relu,
            density_noise: 0.0,
        }
    }

    /// A CPU preset: 4×64, no view branch (our Lambertian-plus-highlight cars
    /// show little view dependence at 32×32). ReLU density as JaxNeRF: the
    /// last sample's δ = 1e10 makes any σ > 0 there opaque, so softplus (never
    /// 0) would paint every ray's end and no silhouette could be learned.
    pub fn fast() -> Self {
        FieldConfig {
            encoding: Encoding::Frequency,
            depth: 4,
            width: 64,
            skip: None,
            l_xyz: 8,
            l_dir: 4,
            use_viewdirs: false,
            view_width: 32,
            density: DensityActivation::Relu,
            density_noise: 0.0,
        }
    }

    /// The `instant` preset's field (ours, after Instant-NGP's NeRF): the
    /// hash grid of [`Encoding::instant`] into one ReLU layer of 64 (as
    /// Instant-NGP's density MLP), no view branch.
    pub fn instant() -> Self {
        FieldConfig { encoding: Encoding::instant(), depth: 1, ..FieldConfig::fast() }
    }

    /// The width of the trunk's input.
    fn dx(&self) -> usize {
        match self.encoding {
            Encoding::Frequency => 3 + 6 * self.l_xyz,
            Encoding::HashGrid(g) => g.output_dim(),
        }
    }
    fn dd(&self) -> usize {
        3 + 6 * self.l_dir
    }
}

/// The forward pass of the network `name` in words and tensor names, as
/// stored in each checkpoint's metadata (`layout`), so that other tools
/// (numpy and `safetensors`: `scripts/load_field.py`) can evaluate a field.
/// Every `*.w` is `(in, out)` and a layer is `y = act(x · W + b)`.
pub fn layout(cfg: &FieldConfig, name: &str) -> serde_json::Value {
    let p = |t: &str| format!("param/{name}.{t}");
    let trunk: Vec<_> = (0..cfg.depth)
        .map(|i| serde_json::json!({"w": p(&format!("trunk.{i}.w")), "b": p(&format!("trunk.{i}.b")), "act": "relu"}))
        .collect();
    let density = match cfg.density {
        DensityActivation::Relu => "relu",
        DensityActivation::Softplus => "softplus",
    };
    let rgb = if cfg.use_viewdirs {
        serde_json::json!({
            "bottleneck": {"w": p("bottleneck.w"), "b": p("bottleneck.b"), "act": "identity", "input": "h"},
            "view": {"w": p("view.w"), "b": p("view.b"), "act": "relu", "input": "concat(bottleneck, gamma(d, l_dir))"},
            "out": {"w": p("rgb.w"), "b": p("rgb.b"), "act": "sigmoid", "input": "view"},
        })
    } else {
        serde_json::json!({"out": {"w": p("rgb.w"), "b": p("rgb.b"), "act": "sigmoid", "input": "h"}})
    };
    let input = match cfg.encoding {
        Encoding::Frequency => serde_json::json!({
            "input": "gamma(x, l_xyz), x a point of the field frame (N, 3)",
            "encoding": "gamma(p, L) = concat(p, sin(2^k p) for k < L, cos(2^k p) for k < L): k-major, coordinate-minor, all sines before all cosines",
        }),
        Encoding::HashGrid(g) => serde_json::json!({
            "input": "hash_grid(u), u = x / (2 * 0.6) + 0.5 clamped to [0, 1], x a point of the field frame (N, 3)",
            "encoding": "Instant-NGP multiresolution hash encoding (autodiff::ops::hashgrid): table (levels, 2^log2_table, features); level l resolution floor(min_resolution * b^l); trilinear; dense index x + y(N+1) + z(N+1)^2 when (N+1)^3 fits, else (x*1 ^ y*2654435761 ^ z*805459861) mod T (u32); output level-major",
            "table": p("hash"),
            "hash_grid": g,
        }),
    };
    let mut out = serde_json::json!({
        "l_xyz": cfg.l_xyz,
        "l_dir": cfg.l_dir,
        "trunk": trunk,
        "skip_before": cfg.skip,
        "skip": "before trunk layer skip_before, h = concat(h, gamma(x))",
        "sigma": {"w": p("sigma.w"), "b": p("sigma.b"), "act": density, "input": "h"},
        "rgb": rgb,
    });
    if let (Some(o), serde_json::Value::Object(i)) = (out.as_object_mut(), input) {
        o.extend(i);
    }
    out
}

/// One radiance-field network's layers (its weights live in a `ParamStore`).
#[derive(Clone, Debug)]
pub struct Field {
    pub cfg: FieldConfig,
    /// The hash grid's table, `(L, T, F)`, with [`Encoding::HashGrid`].
    hash: Option<ParamId>,
    trunk: Mlp,
    sigma: Linear,
    bottleneck: Option<Linear>,
    view: Option<Linear>,
    rgb: Linear,
}

/// What the trunk gives the heads: its last hidden state, or (fused) the
/// heads' outputs `[σ_raw | rgb]`.
#[derive(Clone, Copy)]
enum Top {
    Hidden(Var),
    Heads(Var),
}

/// Raw field outputs at N points.
pub struct FieldOutput {
    /// σ ≥ 0, shape (N, 1).
    pub sigma: Var,
    /// rgb in (0, 1), shape (N, 3).
    pub rgb: Var,
}

impl Field {
    /// Registers the network under `name` (`{name}.trunk.0.w`, …).
    pub fn new<F: Float>(cfg: FieldConfig, store: &mut ParamStore<F>, name: &str, rng: &mut impl Rng) -> Self {
        // Instant-NGP's initialisation: U(−10⁻⁴, 10⁻⁴), so the MLP first sees ≈ 0.
        let hash = match cfg.encoding {
            Encoding::Frequency => None,
            Encoding::HashGrid(g) => Some(store.add(
                format!("{name}.hash"),
                ArrayD::from_shape_simple_fn(g.table_shape().to_vec(), || F::c(rng.gen_range(-1e-4..1e-4))),
            )),
        };
        let trunk = Mlp::builder(cfg.dx()).hidden(cfg.depth, cfg.width).skip_before(cfg.skip).build(
            store,
            &format!("{name}.trunk"),
            rng,
        );
        let w = cfg.width;
        let sigma = Linear::new(store, &format!("{name}.sigma"), w, 1, Init::GlorotUniform, rng);
        let (bottleneck, view, rgb) = if cfg.use_viewdirs {
            let b = Linear::new(store, &format!("{name}.bottleneck"), w, w, Init::GlorotUniform, rng);
            let v = Linear::new(store, &format!("{name}.view"), w + cfg.dd(), cfg.view_width, Init::GlorotUniform, rng);
            let r = Linear::new(store, &format!("{name}.rgb"), cfg.view_width, 3, Init::GlorotUniform, rng);
            (Some(b), Some(v), r)
        } else {
            (None, None, Linear::new(store, &format!("{name}.rgb"), w, 3, Init::GlorotUniform, rng))
        };
        Field { cfg, hash, trunk, sigma, bottleneck, view, rgb }
    }

    /// Evaluates the field at points `(N, 3)` seen along unit directions
    /// `(N, 3)`. With `noise`, adds N(0, std²) to raw density (training).
    pub fn forward<F: Float>(
        &self,
        tape: &mut Tape<F>,
        store: &ParamStore<F>,
        points: &Array2<F>,
        dirs: &Array2<F>,
        noise: Option<&mut dyn rand::RngCore>,
    ) -> FieldOutput {
        let x = match (self.cfg.encoding, self.hash) {
            (Encoding::HashGrid(g), Some(id)) => {
                // The field frame's sphere (radius 0.6) inside the unit cube.
                let unit = points.mapv(|v| (v.f64() / (2.0 * OBJECT_RADIUS as f64) + 0.5) as f32);
                let table = tape.param(store, id);
                tape.hash_grid(table, &unit, &g)
            }
            _ => {
                let p = tape.constant(points.clone().into_dyn());
                tape.positional_encoding(p, self.cfg.l_xyz)
            }
        };
        // Without a view branch, the trunk and both heads are one fused node
        // (the same bits as the heads' own `linear` nodes, without their
        // passes over h through memory); with one, the heads read h apart.
        let view_branch = self.bottleneck.as_ref().zip(self.view.as_ref());
        let fuse = view_branch.is_none() && autodiff::kernels::fast(autodiff::kernels::Fast::FusedHeads);
        let top = match fuse {
            false => Top::Hidden(self.trunk.forward(tape, store, x).0),
            true => {
                let heads = [(&self.sigma, Activation::Identity), (&self.rgb, Activation::Sigmoid)];
                Top::Heads(self.trunk.forward_heads(tape, store, x, &heads))
            }
        };
        let mut raw = match top {
            Top::Hidden(h) => self.sigma.forward(tape, store, h, Activation::Identity),
            Top::Heads(out) => tape.slice(out, 1, 0, 1),
        };
        if let (Some(rng), true) = (noise, self.cfg.density_noise > 0.0) {
            let std = self.cfg.density_noise as f64;
            let n = ArrayD::from_shape_simple_fn(tape.shape(raw).to_vec(), || {
                let z: f64 = StandardNormal.sample(rng);
                F::c(std * z)
            });
            let n = tape.constant(n);
            raw = tape.add(raw, n);
        }
        let sigma = match self.cfg.density {
            DensityActivation::Relu => tape.relu(raw),
            DensityActivation::Softplus => tape.softplus(raw),
        };
        let rgb = match (top, view_branch) {
            (Top::Heads(out), _) => tape.slice(out, 1, 1, 4),
            (Top::Hidden(h), Some((b, v))) => {
                let bott = b.forward(tape, store, h, Activation::Identity);
                let d = tape.constant(dirs.clone().into_dyn());
                let e = tape.positional_encoding(d, self.cfg.l_dir);
                let hv = v.forward_cat(tape, store, &[bott, e], Activation::Relu);
                self.rgb.forward(tape, store, hv, Activation::Sigmoid)
            }
            (Top::Hidden(h), None) => self.rgb.forward(tape, store, h, Activation::Sigmoid),
        };
        FieldOutput { sigma, rgb }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn paper_layout_has_jaxnerf_parameter_count() {
        let mut s = ParamStore::<f32>::new();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        Field::new(FieldConfig::paper(), &mut s, "coarse", &mut rng);
        // The peers' W1 network (595,844) is this layout with the skip before layer 4;
        // ours follows JaxNeRF's code (after layer 4, i.e. before layer 5): same count.
        assert_eq!(s.num_trainable(), 595_844);
    }

    #[test]
    fn outputs_have_the_right_shapes_and_ranges() {
        for cfg in [FieldConfig::paper(), FieldConfig::fast()] {
            let mut s = ParamStore::<f32>::new();
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let f = Field::new(cfg, &mut s, "f", &mut rng);
            let pts = Array2::from_shape_fn((10, 3), |(i, c)| (i * 3 + c) as f32 * 0.05 - 0.5);
            let dirs = Array2::from_shape_fn((10, 3), |(_, c)| if c == 2 { -1.0 } else { 0.0 });
            let mut t = Tape::new();
            let out = f.forward(&mut t, &s, &pts, &dirs, None);
            assert_eq!(t.shape(out.sigma), &[10, 1]);
            assert_eq!(t.shape(out.rgb), &[10, 3]);
            assert!(t.value(out.sigma).iter().all(|v| *v >= 0.0));
            assert!(t.value(out.rgb).iter().all(|v| *v > 0.0 && *v < 1.0));
        }
    }

    /// A `paper`-layout fit (256 wide, the skip and the view branch; fewer
    /// layers and rays) trains to the same weights, bit for bit, with the
    /// wide layers' dead rows left out, their concatenations split
    /// (`Tape::linear_cat`) and their backward's row pass in one
    /// (`Fast::OneRowPass`) as with each left out. Its fine pass has 49,152
    /// rows, enough for the long-∂W path, and its first step leaves out most.
    #[test]
    fn a_paper_layout_fit_is_the_same_with_dead_rows_and_split_concatenations_left_out() {
        use crate::config::{FitConfig, Preset};
        use crate::train::Trainer;
        use autodiff::kernels::{set_fast, Fast};
        let views = crate::composite::tests::one_car_view();
        let mut cfg = FitConfig::preset(Preset::Paper);
        cfg.model.field = FieldConfig { depth: 4, skip: Some(3), ..cfg.model.field };
        cfg.train.rays_per_step = 256;
        let kernels = [None, Some(Fast::DeadRows), Some(Fast::SplitConcat), Some(Fast::OneRowPass)];
        let mut trainers: Vec<Trainer> = kernels.iter().map(|_| Trainer::new(cfg.clone())).collect();
        let mut losses = vec![Vec::new(); kernels.len()];
        for _ in 0..3 {
            for (arm, (tr, l)) in trainers.iter_mut().zip(&mut losses).enumerate() {
                let kernel = kernels[arm];
                kernel.into_iter().for_each(|k| set_fast(k, false));
                l.push(tr.step(&views).unwrap().loss.to_bits());
                kernel.into_iter().for_each(|k| set_fast(k, true));
            }
        }
        assert!(losses.iter().all(|l| *l == losses[0]), "losses differ: {losses:?}");
        let first = &trainers[0].model.params;
        for other in &trainers[1..] {
            for id in first.ids() {
                let name = first.name(id);
                let (a, b) = (first.value(id), other.model.params.value(other.model.params.id(name).unwrap()));
                assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()), "{name} differs");
            }
        }
    }
}

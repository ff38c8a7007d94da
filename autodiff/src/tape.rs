//! The tape: a `Vec<Node>` arena in creation order.
//!
//! Every op appends one node holding its value, the ids of its inputs and a
//! backward closure. A node can only take inputs that already exist, so the
//! creation order *is* a topological order: backward walks the arena from the
//! root down to 0 — no graph search, no recursion, no hash maps.
//!
//! Memory stays bounded: when backward has processed node `i`, nothing later
//! needs node `i`'s value or gradient (all its consumers have larger ids and
//! were processed first), so both are freed at once. Only leaf gradients
//! survive, in the returned [`Gradients`].

use crate::float::Float;
use crate::params::{ParamId, ParamStore};
use crate::profile::{OpProfile, Profiler, ACCUMULATE};
use ndarray::ArrayD;
use std::time::Instant;

/// A handle to a node on the tape (its index in creation order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Var(pub(crate) usize);

impl Var {
    /// The node's index on the tape.
    pub fn id(self) -> usize {
        self.0
    }
}

/// What an op's backward closure sees.
pub struct BackwardCtx<'a, F> {
    /// ∂L/∂output, the cotangent arriving from later nodes. Owned, so an
    /// op may reuse its buffer for an input's gradient.
    pub grad: ArrayD<F>,
    /// The op's output value.
    pub output: &'a ArrayD<F>,
    /// The op's input values, in the order they were given.
    pub inputs: &'a [&'a ArrayD<F>],
    /// Which inputs want a gradient (skip the work for the others).
    pub needs_grad: &'a [bool],
}

/// The gradient an op returns for each input (`None`: no gradient).
pub type InputGrads<F> = Vec<Option<ArrayD<F>>>;

/// An op's backward: maps ∂L/∂output to ∂L/∂input for each input.
pub type BackwardFn<F> = Box<dyn Fn(BackwardCtx<'_, F>) -> InputGrads<F>>;

pub(crate) struct Node<F: Float> {
    pub(crate) op: &'static str,
    pub(crate) value: Option<ArrayD<F>>,
    pub(crate) inputs: Vec<usize>,
    backward: Option<BackwardFn<F>>,
    /// The op's backward written in tape ops, for gradients that are
    /// differentiated again ([`Tape::grad`]); `None` for first-order-only ops.
    pub(crate) graph: Option<crate::higher::GraphRule<F>>,
    pub(crate) requires_grad: bool,
    param: Option<ParamId>,
}

/// A reverse-mode tape over `ndarray` arrays of `F` (f32 or f64).
pub struct Tape<F: Float> {
    pub(crate) nodes: Vec<Node<F>>,
    grad_enabled: bool,
    /// Per store (by key): parameter index → the leaf it entered the tape
    /// as (each enters once between clears).
    param_vars: Vec<(u32, Vec<Option<Var>>)>,
    /// Per-op wall time, when switched on ([`Tape::set_profiling`]).
    profiler: Option<Box<Profiler>>,
}

impl<F: Float> Default for Tape<F> {
    fn default() -> Self {
        Self::new()
    }
}

impl<F: Float> Tape<F> {
    /// An empty tape that records gradients.
    pub fn new() -> Self {
        Tape { nodes: Vec::new(), grad_enabled: true, param_vars: Vec::new(), profiler: None }
    }

    /// Forgets every node but keeps the arena's capacity, so a training loop
    /// reuses it from step to step. Parameters and optimizer state live
    /// outside the tape and are untouched.
    pub fn clear(&mut self) {
        self.nodes.clear();
        self.param_vars.clear();
        if let Some(p) = &mut self.profiler {
            p.mark();
        }
    }

    /// Switches per-op timing on or off ([`crate::profile`]). The profile
    /// survives [`Tape::clear`], so a training loop's steps add up; switching
    /// off drops it.
    pub fn set_profiling(&mut self, on: bool) {
        self.profiler = on.then(|| {
            let mut p = Box::<Profiler>::default();
            p.mark();
            p
        });
    }

    /// The per-op times recorded since profiling was switched on (`None`
    /// when it is off).
    pub fn profile(&self) -> Option<&OpProfile> {
        self.profiler.as_deref().map(|p| &p.profile)
    }

    /// Forgets the recorded times, keeping profiling on (after warm-up steps, say).
    pub fn reset_profile(&mut self) {
        if let Some(p) = &mut self.profiler {
            p.profile.reset();
            p.mark();
        }
    }

    /// Forgets every node recorded after the first `len`, keeping the
    /// earlier ones (a render chunk's nodes, say, once its pixels are read):
    /// any `Var` from after the mark is invalid afterwards.
    pub fn truncate(&mut self, len: usize) {
        self.nodes.truncate(len);
        for (_, vars) in &mut self.param_vars {
            for v in vars.iter_mut() {
                if v.is_some_and(|v| v.0 >= len) {
                    *v = None;
                }
            }
        }
    }

    /// Number of nodes recorded.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when nothing is recorded.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Whether ops currently record backward closures.
    pub fn grad_enabled(&self) -> bool {
        self.grad_enabled
    }

    /// Runs `f` with recording off (evaluation): ops compute values only,
    /// keep no closures and no saved tensors, and nothing requires a grad.
    pub fn no_grad<R>(&mut self, f: impl FnOnce(&mut Self) -> R) -> R {
        let before = self.grad_enabled;
        self.grad_enabled = false;
        let r = f(self);
        self.grad_enabled = before;
        r
    }

    /// A leaf that wants a gradient (an input to differentiate against).
    pub fn leaf(&mut self, value: ArrayD<F>) -> Var {
        let requires_grad = self.grad_enabled;
        self.push_node("leaf", value, Vec::new(), None, requires_grad, None)
    }

    /// A leaf that never gets a gradient (data, targets, masks).
    pub fn constant(&mut self, value: ArrayD<F>) -> Var {
        self.push_node("constant", value, Vec::new(), None, false, None)
    }

    /// Enters parameter `id` of `store` as a leaf. A parameter used twice in
    /// a step enters once, so its gradient contributions add up in one place.
    /// Parameters of several stores may share a tape (a generator and its
    /// discriminator): the id names its store.
    #[track_caller]
    pub fn param(&mut self, store: &ParamStore<F>, id: ParamId) -> Var {
        assert!(store.owns(id), "Tape::param: the parameter is not in this store");
        let k = match self.param_vars.iter().position(|(key, _)| *key == store.key()) {
            Some(k) => k,
            None => {
                self.param_vars.push((store.key(), Vec::new()));
                self.param_vars.len() - 1
            }
        };
        if let Some(Some(v)) = self.param_vars[k].1.get(id.index) {
            return *v;
        }
        let requires_grad = self.grad_enabled && store.is_trainable(id);
        let value = crate::ops::par_clone(store.value(id));
        let v = self.push_node("param", value, Vec::new(), None, requires_grad, Some(id));
        let vars = &mut self.param_vars[k].1;
        if vars.len() <= id.index {
            vars.resize(id.index + 1, None);
        }
        vars[id.index] = Some(v);
        v
    }

    /// The value of a node.
    ///
    /// # Panics
    /// If backward has already freed it (interior values are freed as
    /// backward passes them; read what you need before calling backward).
    #[track_caller]
    pub fn value(&self, v: Var) -> &ArrayD<F> {
        let node = &self.nodes[v.0];
        node.value.as_ref().unwrap_or_else(|| {
            panic!("value of node {} ({}) was freed by backward; read it before backward", v.0, node.op)
        })
    }

    /// The shape of a node's value.
    #[track_caller]
    pub fn shape(&self, v: Var) -> &[usize] {
        self.value(v).shape()
    }

    /// The op name of a node (for reports and debugging).
    pub fn op_name(&self, v: Var) -> &'static str {
        self.nodes[v.0].op
    }

    /// True when gradients flow into this node.
    pub fn requires_grad(&self, v: Var) -> bool {
        self.nodes[v.0].requires_grad
    }

    /// Records an op. `backward` is kept only if recording is on and some
    /// input requires a gradient; otherwise it is dropped at once, so
    /// evaluation holds no closures and no saved tensors.
    pub fn push(
        &mut self,
        op: &'static str,
        value: ArrayD<F>,
        inputs: &[Var],
        backward: impl Fn(BackwardCtx<'_, F>) -> InputGrads<F> + 'static,
    ) -> Var {
        let requires_grad = self.grad_enabled && inputs.iter().any(|v| self.requires_grad(*v));
        let backward: Option<BackwardFn<F>> = if requires_grad { Some(Box::new(backward)) } else { None };
        let ids = inputs.iter().map(|v| v.0).collect();
        self.push_node(op, value, ids, backward, requires_grad, None)
    }

    fn push_node(
        &mut self,
        op: &'static str,
        value: ArrayD<F>,
        inputs: Vec<usize>,
        backward: Option<BackwardFn<F>>,
        requires_grad: bool,
        param: Option<ParamId>,
    ) -> Var {
        self.nodes.push(Node { op, value: Some(value), inputs, backward, graph: None, requires_grad, param });
        if let Some(p) = &mut self.profiler {
            p.pushed(op);
        }
        Var(self.nodes.len() - 1)
    }

    /// Backward from a scalar (one-element) node, with ∂L/∂L = 1.
    #[track_caller]
    pub fn backward(&mut self, loss: Var) -> Gradients<F> {
        let shape = self.shape(loss).to_vec();
        assert!(
            shape.iter().product::<usize>() == 1,
            "backward: the root must be a scalar, got shape {shape:?}; use backward_with for a cotangent"
        );
        self.backward_with(loss, ArrayD::from_elem(shape, F::one()))
    }

    /// Backward from any node with a given cotangent ∂L/∂out (a
    /// vector–Jacobian product). Frees interior values as it goes.
    #[track_caller]
    pub fn backward_with(&mut self, root: Var, cotangent: ArrayD<F>) -> Gradients<F> {
        assert_eq!(
            cotangent.shape(),
            self.shape(root),
            "backward_with: cotangent shape {:?} differs from the root's shape {:?}",
            cotangent.shape(),
            self.shape(root)
        );
        let mut grads: Vec<Option<ArrayD<F>>> = (0..=root.0).map(|_| None).collect();
        grads[root.0] = Some(cotangent);
        let mut leaves = Vec::new();
        for i in (0..=root.0).rev() {
            let Some(grad) = grads[i].take() else { continue };
            if !self.nodes[i].requires_grad {
                continue;
            }
            let Some(backward) = self.nodes[i].backward.take() else {
                // A leaf: its gradient is a result.
                leaves.push((i, self.nodes[i].param, grad));
                continue;
            };
            let input_ids = self.nodes[i].inputs.clone();
            let input_grads = {
                let node = &self.nodes[i];
                let inputs: Vec<&ArrayD<F>> =
                    input_ids.iter().map(|&j| self.nodes[j].value.as_ref().expect("input value alive")).collect();
                let needs: Vec<bool> = input_ids.iter().map(|&j| self.nodes[j].requires_grad).collect();
                let ctx = BackwardCtx {
                    grad,
                    output: node.value.as_ref().expect("output value alive"),
                    inputs: &inputs,
                    needs_grad: &needs,
                };
                let started = self.profiler.is_some().then(Instant::now);
                let grads = backward(ctx);
                if let (Some(p), Some(t0)) = (&mut self.profiler, started) {
                    p.profile.add_backward(node.op, t0.elapsed());
                }
                grads
            };
            assert_eq!(
                input_grads.len(),
                input_ids.len(),
                "{}: backward returned {} gradients for {} inputs",
                self.nodes[i].op,
                input_grads.len(),
                input_ids.len()
            );
            for (&j, g) in input_ids.iter().zip(input_grads) {
                let Some(g) = g else { continue };
                if !self.nodes[j].requires_grad {
                    continue;
                }
                debug_assert_eq!(
                    g.shape(),
                    self.nodes[j].value.as_ref().map(|v| v.shape()).unwrap_or(&[]),
                    "{}: gradient shape for input {j} is wrong",
                    self.nodes[i].op
                );
                match &mut grads[j] {
                    Some(acc) => {
                        let started = self.profiler.is_some().then(Instant::now);
                        accumulate(acc, &g);
                        if let (Some(p), Some(t0)) = (&mut self.profiler, started) {
                            p.profile.add_backward(ACCUMULATE, t0.elapsed());
                        }
                    }
                    slot @ None => *slot = Some(g),
                }
            }
            // Nothing later needs this node: free its value (not the root's).
            if i != root.0 {
                self.nodes[i].value = None;
            }
        }
        if let Some(p) = &mut self.profiler {
            p.mark();
        }
        Gradients::new(leaves)
    }
}

/// `acc += g`, in parallel for large arrays.
fn accumulate<F: Float>(acc: &mut ArrayD<F>, g: &ArrayD<F>) {
    if acc.len() >= crate::ops::PAR_MIN {
        ndarray::Zip::from(acc).and(g).par_for_each(|a, &b| *a += b);
    } else {
        *acc += g;
    }
}

/// Leaf gradients produced by one backward pass.
pub struct Gradients<F> {
    by_node: Vec<(usize, Option<ParamId>, ArrayD<F>)>,
}

impl<F: Float> Gradients<F> {
    fn new(mut leaves: Vec<(usize, Option<ParamId>, ArrayD<F>)>) -> Self {
        leaves.sort_by_key(|(i, _, _)| *i);
        Gradients { by_node: leaves }
    }

    /// ∂L/∂leaf, or `None` if no gradient reached it.
    pub fn get(&self, v: Var) -> Option<&ArrayD<F>> {
        self.by_node.binary_search_by_key(&v.0, |(i, _, _)| *i).ok().map(|k| &self.by_node[k].2)
    }

    /// ∂L/∂parameter, or `None` if the parameter was not used.
    pub fn param(&self, id: ParamId) -> Option<&ArrayD<F>> {
        self.by_node.iter().find(|(_, p, _)| *p == Some(id)).map(|(_, _, g)| g)
    }

    /// Every parameter gradient, in tape order.
    pub fn params(&self) -> impl Iterator<Item = (ParamId, &ArrayD<F>)> {
        self.by_node.iter().filter_map(|(_, p, g)| p.map(|p| (p, g)))
    }

    /// Adds `other`'s parameter gradients into these: gradient accumulation
    /// across tapes (e.g. backpropagating one rendered image at a time).
    pub fn accumulate_params(&mut self, other: Gradients<F>) {
        for (_, p, g) in other.by_node {
            let Some(p) = p else { continue };
            match self.by_node.iter_mut().find(|(_, q, _)| *q == Some(p)) {
                Some(e) => e.2 += &g,
                // Past every node index, so `get`'s binary search stays valid.
                None => self.by_node.push((usize::MAX, Some(p), g)),
            }
        }
    }

    /// True when every gradient value is finite. `0·x` is 0 for a finite x
    /// and NaN for ±∞ and NaN, so a block is finite when its sum of `0·x` is
    /// 0: a branch-free pass that vectorises, in parallel over large arrays.
    pub fn all_finite(&self) -> bool {
        use rayon::prelude::*;
        let finite = |c: &[F]| c.iter().fold(F::zero(), |acc, &x| acc + F::zero() * x) == F::zero();
        self.by_node.iter().all(|(_, _, g)| match g.as_slice_memory_order() {
            Some(s) if s.len() >= crate::ops::PAR_MIN => s.par_chunks(1 << 14).all(finite),
            Some(s) => finite(s),
            None => g.iter().all(|x| x.is_finite()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::arr1;

    /// One NaN or ±∞ anywhere, in a small gradient or a large (parallel) one,
    /// is caught; huge finite values are not mistaken for overflow.
    #[test]
    fn all_finite_catches_every_non_finite_value() {
        for n in [5, 1 << 16] {
            for (at, bad) in [(0, f32::NAN), (n - 1, f32::INFINITY), (n / 2, f32::NEG_INFINITY), (1, f32::MAX)] {
                let mut t = Tape::<f32>::new();
                let x = t.leaf(ArrayD::from_elem(vec![n], 1.0));
                let mut w = ArrayD::from_elem(vec![n], 1e30f32);
                w[[at]] = bad;
                let w = t.constant(w);
                let y = t.mul(x, w);
                let l = t.sum(y);
                let g = t.backward(l);
                assert_eq!(g.all_finite(), bad.is_finite(), "n = {n}, {bad} at {at}");
            }
        }
    }

    /// Gradients of L₁ on one tape plus those of L₂ on another equal those of
    /// L₁ + L₂ on one tape, for shared and for unshared parameters.
    #[test]
    fn accumulating_across_tapes_equals_one_tape() {
        let mut store = ParamStore::<f64>::new();
        let a = store.add("a", arr1(&[2.0, -1.0]).into_dyn());
        let b = store.add("b", arr1(&[0.5]).into_dyn());
        let f1 = |t: &mut Tape<f64>| {
            let av = t.param(&store, a);
            let sq = t.mul(av, av);
            t.sum(sq)
        };
        let f2 = |t: &mut Tape<f64>| {
            let (av, bv) = (t.param(&store, a), t.param(&store, b));
            let s = t.sum(av);
            let sb = t.sum(bv);
            t.mul(s, sb)
        };
        let mut t = Tape::new();
        let (l1, l2) = (f1(&mut t), f2(&mut t));
        let l = t.add(l1, l2);
        let want = t.backward(l);
        let mut t1 = Tape::new();
        let l1 = f1(&mut t1);
        let mut got = t1.backward(l1);
        let mut t2 = Tape::new();
        let l2 = f2(&mut t2);
        got.accumulate_params(t2.backward(l2));
        for id in [a, b] {
            assert_eq!(got.param(id).unwrap(), want.param(id).unwrap());
        }
    }

    /// A generator's and a discriminator's stores on one tape: both get
    /// gradients, and each Adam updates only its own store.
    #[test]
    fn two_stores_share_a_tape_and_each_optimizer_keeps_to_its_own() {
        let (mut g, mut d) = (ParamStore::<f64>::new(), ParamStore::<f64>::new());
        let (a, b) = (g.add("w", arr1(&[1.0]).into_dyn()), d.add("w", arr1(&[2.0]).into_dyn()));
        assert_ne!(a, b, "same name and index, different stores");
        let mut t = Tape::new();
        let (av, bv) = (t.param(&g, a), t.param(&d, b));
        assert_eq!(t.param(&g, a), av, "a parameter enters once");
        let y = t.mul(av, bv);
        let grads = t.backward(y);
        assert_eq!((grads.param(a).unwrap()[[0]], grads.param(b).unwrap()[[0]]), (2.0, 1.0));
        let mut adam = crate::optim::Adam::new(0.1);
        adam.step(&mut g, &grads);
        assert!(g.value(a)[[0]] < 1.0, "g moved");
        assert_eq!(d.value(b)[[0]], 2.0, "d's parameter is not g's optimizer's business");
    }

    #[test]
    fn reused_node_accumulates_gradients() {
        // b = a + a; c = b * b  ⇒ dc/da = 2b·2 = 8a (micrograd#64's case).
        let mut t = Tape::<f64>::new();
        let a = t.leaf(arr1(&[3.0]).into_dyn());
        let b = t.add(a, a);
        let c = t.mul(b, b);
        let g = t.backward(c);
        assert_eq!(g.get(a).unwrap()[[0]], 24.0);
    }

    #[test]
    fn backward_frees_interior_values_but_keeps_root() {
        let mut t = Tape::<f64>::new();
        let a = t.leaf(arr1(&[1.0, 2.0]).into_dyn());
        let b = t.exp(a);
        let c = t.sum(b);
        let _ = t.backward(c);
        assert!(t.nodes[b.0].value.is_none());
        assert!((t.value(c)[[]] - (1f64.exp() + 2f64.exp())).abs() < 1e-12);
    }

    #[test]
    fn no_grad_records_no_closures() {
        let mut t = Tape::<f32>::new();
        let y = t.no_grad(|t| {
            let a = t.leaf(arr1(&[1.0, 2.0]).into_dyn());
            let b = t.exp(a);
            t.sum(b)
        });
        assert!(!t.requires_grad(y));
        assert!(t.nodes.iter().all(|n| n.backward.is_none()));
    }

    #[test]
    fn clear_keeps_capacity() {
        let mut t = Tape::<f32>::new();
        for _ in 0..100 {
            t.constant(arr1(&[1.0]).into_dyn());
        }
        let cap = t.nodes.capacity();
        t.clear();
        assert!(t.is_empty());
        assert_eq!(t.nodes.capacity(), cap);
    }

    #[test]
    fn constants_get_no_gradient() {
        let mut t = Tape::<f64>::new();
        let a = t.leaf(arr1(&[2.0]).into_dyn());
        let k = t.constant(arr1(&[5.0]).into_dyn());
        let y = t.mul(a, k);
        let s = t.sum(y);
        let g = t.backward(s);
        assert_eq!(g.get(a).unwrap()[[0]], 5.0);
        assert!(g.get(k).is_none());
    }
}

//! Higher-order gradients: a backward pass that records onto the tape
//! (PyTorch's `create_graph=True`), so that a gradient is itself a node
//! that can be differentiated again.
//!
//! [`Tape::backward`] computes numbers: each op's closure maps the arriving
//! cotangent array to its inputs' gradient arrays. [`Tape::grad`] computes
//! *nodes*: each op's **graph rule** maps the arriving cotangent node ḡ to
//! its inputs' gradient nodes using ordinary tape ops (for `y = a·b`:
//! `ā = ḡ·b`, `b̄ = ḡ·a`; for `y = conv2d(x, W)`: `x̄ = conv2d_input_grad(ḡ, W)`).
//! The new nodes are appended after the root, so the tape stays in
//! topological order and a later `backward` differentiates through them:
//!
//! * R1 (Mescheder et al. 2018): `g = grad(Σⱼ D(xⱼ), x)`, then
//!   `R1 = γ/2 · meanᵢ ‖gᵢ‖²`, and `backward(L_D + R1)` gives ∂R1/∂θ_D,
//!   which needs ∂²D/∂x∂θ.
//! * Hessian–vector products: `backward(⟨grad(f, x), v⟩)` is `H·v`
//!   ([`crate::check::hvpcheck`] checks every rule this way).
//!
//! An op without a rule makes [`Tape::grad`] fail with
//! [`Error::NoSecondOrder`] and its name; the field's ops need none. A rule
//! may build a fused op's composed oracle and differentiate that
//! ([`Tape::grad_of_composed`]): batch norm's second derivative is its
//! composed form's.

use crate::{Error, Float, Tape, Var};
use ndarray::ArrayD;
use std::rc::Rc;

/// What a graph rule sees: nodes, not arrays.
pub struct GraphCtx<'a> {
    /// ∂L/∂output as a node.
    pub grad: Var,
    /// The op's output node.
    pub output: Var,
    /// The op's input nodes, in order.
    pub inputs: &'a [Var],
    /// Which inputs the caller wants a gradient for.
    pub needs_grad: &'a [bool],
}

/// An op's backward in tape ops: ∂L/∂output node → ∂L/∂input nodes.
pub type GraphRule<F> = Rc<dyn Fn(&mut Tape<F>, &GraphCtx<'_>) -> Vec<Option<Var>>>;

impl<F: Float> Tape<F> {
    /// Attaches a second-order rule to the node `v` just recorded (kept only
    /// when the node takes part in differentiation). Returns `v`.
    pub fn with_graph_rule(
        &mut self,
        v: Var,
        rule: impl Fn(&mut Tape<F>, &GraphCtx<'_>) -> Vec<Option<Var>> + 'static,
    ) -> Var {
        if self.nodes[v.0].requires_grad {
            self.nodes[v.0].graph = Some(Rc::new(rule));
        }
        v
    }

    /// `∂root/∂wrt` for a scalar `root`, as nodes on this tape (each `None`
    /// when `root` does not depend on it). Nothing is freed: the result can
    /// enter a loss and be differentiated again by [`Tape::backward`].
    #[track_caller]
    pub fn grad(&mut self, root: Var, wrt: &[Var]) -> Result<Vec<Option<Var>>, Error> {
        let shape = self.shape(root).to_vec();
        assert!(shape.iter().product::<usize>() == 1, "grad: the root must be a scalar, got shape {shape:?}");
        let one = self.constant(ArrayD::from_elem(shape, F::one()));
        self.grad_with(root, one, wrt)
    }

    /// The vector–Jacobian product `⟨cotangent, ∂root/∂wrt⟩` as nodes. The
    /// nodes in `wrt` are where the walk stops: they may be interior nodes.
    #[track_caller]
    pub fn grad_with(&mut self, root: Var, cotangent: Var, wrt: &[Var]) -> Result<Vec<Option<Var>>, Error> {
        assert_eq!(self.shape(cotangent), self.shape(root), "grad_with: cotangent and root shapes differ");
        let Some(lo) = wrt.iter().map(|v| v.0).min() else { return Ok(Vec::new()) };
        let n = root.0 + 1;
        // Which nodes lie on a path from some wrt node (a forward sweep).
        let mut on_path = vec![false; n];
        for w in wrt.iter().filter(|w| w.0 < n) {
            on_path[w.0] = true;
        }
        for i in lo..n {
            if !on_path[i] && self.nodes[i].requires_grad {
                on_path[i] = self.nodes[i].inputs.iter().any(|&j| on_path[j]);
            }
        }
        let mut grads: Vec<Option<Var>> = vec![None; n];
        grads[root.0] = Some(cotangent);
        let mut found: Vec<Option<Var>> = vec![None; n];
        for i in (lo..n).rev() {
            let Some(g) = grads[i].take() else { continue };
            if !on_path[i] {
                continue;
            }
            if wrt.iter().any(|w| w.0 == i) {
                found[i] = Some(g);
                continue;
            }
            let rule = self.nodes[i].graph.clone().ok_or(Error::NoSecondOrder(self.nodes[i].op))?;
            let inputs: Vec<Var> = self.nodes[i].inputs.iter().map(|&j| Var(j)).collect();
            let needs: Vec<bool> = inputs.iter().map(|v| on_path[v.0]).collect();
            let ctx = GraphCtx { grad: g, output: Var(i), inputs: &inputs, needs_grad: &needs };
            let input_grads = rule(self, &ctx);
            debug_assert_eq!(input_grads.len(), inputs.len(), "{}: graph rule arity", self.nodes[i].op);
            for (v, gj) in inputs.iter().zip(input_grads) {
                let (Some(gj), true) = (gj, on_path[v.0]) else { continue };
                grads[v.0] = Some(match grads[v.0] {
                    Some(acc) => self.add(acc, gj),
                    None => gj,
                });
            }
        }
        Ok(wrt.iter().map(|w| found.get(w.0).copied().flatten()).collect())
    }

    /// A graph rule by way of a composed oracle: records `composed(inputs)`
    /// (the same function from ops that have rules) and returns its
    /// vector–Jacobian product with the arriving cotangent.
    pub fn grad_of_composed(
        &mut self,
        ctx: &GraphCtx<'_>,
        composed: impl FnOnce(&mut Tape<F>, &[Var]) -> Var,
    ) -> Vec<Option<Var>> {
        let y = composed(self, ctx.inputs);
        let wrt: Vec<Var> = ctx.inputs.iter().zip(ctx.needs_grad).filter(|(_, &n)| n).map(|(v, _)| *v).collect();
        let got = self.grad_with(y, ctx.grad, &wrt).expect("composed oracles use ops with second-order rules");
        let mut it = got.into_iter();
        ctx.needs_grad.iter().map(|&n| if n { it.next().flatten() } else { None }).collect()
    }

    /// Sums a broadcast gradient node back to `shape` (the adjoint of numpy
    /// broadcasting, in tape ops).
    pub fn sum_to_shape(&mut self, g: Var, shape: &[usize]) -> Var {
        let gs = self.shape(g).to_vec();
        if gs == shape {
            return g;
        }
        let lead = gs.len() - shape.len();
        let mut axes: Vec<isize> = (0..lead as isize).collect();
        axes.extend(
            shape.iter().enumerate().filter(|(k, &d)| d == 1 && gs[lead + k] != 1).map(|(k, _)| (lead + k) as isize),
        );
        let s = self.sum_axes(g, &axes, true);
        self.reshape(s, shape)
    }
}

//! Per-op wall time on a tape, when switched on ([`Tape::set_profiling`]).
//!
//! A profiler like `perf` names kernels (`fold_with`, `call_mut`), not the
//! ops that ran them; this names the ops. Forward: every op computes its
//! value and then pushes its node, so the time from the previous push to
//! this one is charged to this op. Work a caller does between ops (drawing
//! rays, building sample positions) is charged to the `constant` or `leaf`
//! node it produces, which is why those rows can be large. Backward: each
//! closure is timed on its own, and summing a gradient that reaches a node
//! from several consumers is its own row, `(accumulate)`.
//!
//! Off by default: then a push costs one branch on a bool.

use std::collections::BTreeMap;
use std::fmt;
use std::time::{Duration, Instant};

/// Calls and wall time of one op name.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OpTime {
    /// Nodes recorded (forward) with this name.
    pub calls: u64,
    /// Forward: time from the previous node's push to this node's.
    pub forward: Duration,
    /// Backward closures run.
    pub backward_calls: u64,
    /// Time in those closures.
    pub backward: Duration,
}

impl OpTime {
    /// Forward plus backward.
    pub fn total(&self) -> Duration {
        self.forward + self.backward
    }
}

/// Per-op times, by op name, summed over everything recorded since it was
/// switched on or reset.
#[derive(Clone, Debug, Default)]
pub struct OpProfile {
    ops: BTreeMap<&'static str, OpTime>,
}

/// The name under which gradient accumulation is charged.
pub const ACCUMULATE: &str = "(accumulate)";

impl OpProfile {
    /// The time of `op` (zero if it never ran).
    pub fn get(&self, op: &str) -> OpTime {
        self.ops.get(op).copied().unwrap_or_default()
    }

    /// Every op's time, the most expensive first (ties by name).
    pub fn rows(&self) -> Vec<(&'static str, OpTime)> {
        let mut rows: Vec<_> = self.ops.iter().map(|(&k, &v)| (k, v)).collect();
        rows.sort_by(|a, b| b.1.total().cmp(&a.1.total()).then(a.0.cmp(b.0)));
        rows
    }

    /// Forward plus backward over every op.
    pub fn total(&self) -> Duration {
        self.ops.values().map(OpTime::total).sum()
    }

    /// Forgets every time.
    pub fn reset(&mut self) {
        self.ops.clear();
    }

    pub(crate) fn add_forward(&mut self, op: &'static str, t: Duration) {
        let e = self.ops.entry(op).or_default();
        e.calls += 1;
        e.forward += t;
    }

    pub(crate) fn add_backward(&mut self, op: &'static str, t: Duration) {
        let e = self.ops.entry(op).or_default();
        e.backward_calls += 1;
        e.backward += t;
    }
}

/// A table: op, calls, forward ms, backward ms, share of the total.
impl fmt::Display for OpProfile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let total = self.total().as_secs_f64().max(f64::MIN_POSITIVE);
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        writeln!(f, "{:<24} {:>8} {:>12} {:>12} {:>7}", "op", "calls", "forward ms", "backward ms", "share")?;
        for (op, t) in self.rows() {
            let share = 100.0 * t.total().as_secs_f64() / total;
            writeln!(f, "{op:<24} {:>8} {:>12.1} {:>12.1} {share:>6.1}%", t.calls, ms(t.forward), ms(t.backward))?;
        }
        write!(
            f,
            "{:<24} {:>8} {:>12.1} {:>12.1} {:>6.1}%",
            "total",
            "",
            ms(self.forward()),
            ms(self.backward()),
            100.0
        )
    }
}

impl OpProfile {
    fn forward(&self) -> Duration {
        self.ops.values().map(|t| t.forward).sum()
    }
    fn backward(&self) -> Duration {
        self.ops.values().map(|t| t.backward).sum()
    }
}

/// The tape's profiling state: the profile and the last push's instant.
#[derive(Debug, Default)]
pub(crate) struct Profiler {
    pub(crate) profile: OpProfile,
    last: Option<Instant>,
}

impl Profiler {
    /// Charges the time since the last mark to `op`'s forward.
    pub(crate) fn pushed(&mut self, op: &'static str) {
        let now = Instant::now();
        if let Some(last) = self.last {
            self.profile.add_forward(op, now - last);
        }
        self.last = Some(now);
    }

    /// Starts the forward clock afresh (a cleared tape, a finished backward),
    /// so time spent outside the tape is not charged to the next op.
    pub(crate) fn mark(&mut self) {
        self.last = Some(Instant::now());
    }
}

#[cfg(test)]
mod tests {
    use crate::Tape;
    use ndarray::{Array2, ArrayD};
    use std::time::Duration;

    #[test]
    fn off_by_default_and_counts_each_op_when_on() {
        let mut t = Tape::<f32>::new();
        assert!(t.profile().is_none());
        t.set_profiling(true);
        for _ in 0..2 {
            t.clear();
            let x = t.leaf(ArrayD::from_elem(vec![256, 256], 0.5));
            let y = t.matmul(x, x); // x used twice: its gradient is accumulated
            let z = t.relu(y);
            let s = t.sum(z);
            t.backward(s);
        }
        let p = t.profile().unwrap();
        let (mm, relu, acc) = (p.get("matmul"), p.get("relu"), p.get(super::ACCUMULATE));
        assert_eq!((mm.calls, mm.backward_calls, relu.calls, relu.backward_calls), (2, 2, 2, 2));
        assert_eq!((p.get("leaf").calls, p.get("leaf").backward_calls), (2, 0), "a leaf has no closure");
        assert_eq!(acc.backward_calls, 2, "x·x sends x two gradients a step, summed once");
        // Time is attributed, and the rows come most expensive first. Which
        // op is most expensive is a timing, which a preempted thread can
        // flip, so it is left to the benchmarks.
        assert!(mm.forward > Duration::ZERO && mm.backward > Duration::ZERO, "{p}");
        let rows = p.rows();
        assert!(rows.windows(2).all(|w| w[0].1.total() >= w[1].1.total()), "{p}");
        assert_eq!(rows.iter().map(|r| r.1.total()).sum::<Duration>(), p.total(), "{p}");
        let text = p.to_string();
        assert!(
            text.starts_with("op ") && text.contains("matmul") && text.lines().last().unwrap().starts_with("total")
        );
    }

    #[test]
    fn a_gradient_from_two_consumers_is_accumulated_once() {
        let mut t = Tape::<f64>::new();
        t.set_profiling(true);
        let x = t.leaf(Array2::from_elem((3, 3), 1.0).into_dyn());
        let a = t.exp(x);
        let b = t.sin(x);
        let c = t.add(a, b);
        let s = t.sum(c);
        t.backward(s);
        assert_eq!(t.profile().unwrap().get(super::ACCUMULATE).backward_calls, 1);
        t.reset_profile();
        assert_eq!(t.profile().unwrap().rows().len(), 0);
        t.set_profiling(false);
        assert!(t.profile().is_none());
    }
}

//! `svrf gradcheck`'s report: the whole gradient-check suite as a markdown
//! table (op | input shapes | max abs err | max rel err | pass), the
//! second-order section, and the finite-difference error against h as a CSV
//! and a log–log plot.

use crate::error::{ExperimentError, Result};
use crate::output::{create_dir, write};
use autodiff::check::suite::{suite, Case};
use autodiff::check::GradcheckOptions;
use std::fmt::Write as _;
use std::path::Path;

/// The suite's report and how many cases failed.
pub struct SuiteReport {
    pub text: String,
    pub failed: usize,
}

/// Runs every case whose op contains `filter` (all with None), first and
/// second order, at `opts`.
pub fn run_suite(opts: &GradcheckOptions, filter: Option<&str>) -> Result<SuiteReport> {
    let mut out = String::new();
    let cases: Vec<_> = suite().into_iter().filter(|c| filter.is_none_or(|f| c.op.contains(f))).collect();
    if cases.is_empty() {
        return Err(ExperimentError::Config(format!("no op matches --filter {:?}", filter.unwrap_or(""))));
    }
    writeln!(
        out,
        "gradcheck: f64, central differences h = {:e}, random cotangent; pass if |a − n| ≤ {:e} + {:e}·|n|\n",
        opts.h, opts.atol, opts.rtol
    )?;
    writeln!(out, "| op | input shapes | max abs err | max rel err | pass |")?;
    writeln!(out, "|---|---|---|---|---|")?;
    let mut failed = 0;
    for case in &cases {
        let r = case.run(opts);
        let ok = r.passed();
        failed += usize::from(!ok);
        writeln!(
            out,
            "| {} | {} | {:.2e} | {:.2e} | {} |",
            case.op,
            case.shapes(),
            r.max_abs_err(),
            r.max_rel_err(),
            if ok { "pass" } else { "FAIL" }
        )?;
    }
    // An op is one Tape method; a case is one input setting of it (linear has four activations).
    let ops: std::collections::BTreeSet<&str> = cases.iter().map(|c| c.op.split(' ').next().unwrap_or(c.op)).collect();
    let composite = cases.iter().filter(|c| c.op.contains("(composite)")).count();
    writeln!(
        out,
        "\n{} cases over {} ops ({composite} of them composites of other ops): {} passed, {} failed",
        cases.len(),
        ops.len(),
        cases.len() - failed,
        failed
    )?;
    let failed2 = second_order(&mut out, &cases)?;
    Ok(SuiteReport { text: out, failed: failed + failed2 })
}

/// The second-order section: every case whose ops all have a graph rule,
/// as a Hessian–vector product against finite differences of gradients.
/// Returns the number of failures.
fn second_order(out: &mut String, cases: &[Case]) -> Result<usize> {
    let opts = autodiff::check::hvp_options();
    writeln!(out,
        "\n## Second order\n\nHessian–vector products H·v of ⟨r, f(x)⟩ (f64, random r and v): the gradient recorded on \
         the tape, differentiated again, against (∇L(x + h·v) − ∇L(x − h·v))/2h with h = {:e}; pass if |a − n| ≤ {:e} + \
         {:e}·|n| and the recorded gradient equals the first-order one to 1e-10.\n",
        opts.h, opts.atol, opts.rtol
    )?;
    writeln!(out, "| op | input shapes | max abs err of H·v | max rel err | recorded vs first-order ∇ | pass |")?;
    writeln!(out, "|---|---|---|---|---|---|")?;
    let (mut failed, mut run, mut ops) = (0, 0, std::collections::BTreeSet::new());
    let mut without = std::collections::BTreeSet::new();
    for case in cases {
        let name = case.op.split(' ').next().unwrap_or(case.op);
        let Some(r) = case.run_second_order(&opts) else {
            without.insert(name);
            continue;
        };
        run += 1;
        ops.insert(name);
        failed += usize::from(!r.passed());
        writeln!(
            out,
            "| {} | {} | {:.2e} | {:.2e} | {:.1e} | {} |",
            case.op,
            case.shapes(),
            r.hv.max_abs_err(),
            r.hv.max_rel_err(),
            r.grad_agreement,
            if r.passed() { "pass" } else { "FAIL" }
        )?;
    }
    writeln!(out, "\n{run} second-order cases over {} ops: {} passed, {failed} failed", ops.len(), run - failed)?;
    writeln!(
        out,
        "first-order only (no graph rule; the field needs none): {}",
        without.into_iter().collect::<Vec<_>>().join(", ")
    )?;
    Ok(failed)
}

/// The V-shaped curves of `autodiff::check::hcurve`, as `DIR/h_curve.csv`
/// and `DIR/h_curve.png`; returns the lines to print (each op's best h).
pub fn write_h_curve(dir: &Path) -> Result<String> {
    create_dir(dir)?;
    let mut out = String::new();
    let pts = autodiff::check::hcurve::h_curve();
    let mut csv = String::from("op,precision,h,max_abs_err\n");
    for p in &pts {
        csv += &format!("{},{},{:e},{:e}\n", p.op, p.precision, p.h, p.max_abs_err);
    }
    write(&dir.join("h_curve.csv"), csv.as_bytes())?;
    let mut series = Vec::new();
    for prec in ["f64", "f32"] {
        for (k, op) in autodiff::check::hcurve::CurveOp::ALL.into_iter().enumerate() {
            let points = pts
                .iter()
                .filter(|p| p.op == op.name() && p.precision == prec)
                // A zero error (exact) has no place on a log axis: floor it at 1e-17.
                .map(|p| (p.h, p.max_abs_err.max(1e-17)))
                .collect();
            let (colour, dashed) = (Some(k), prec == "f32");
            series.push(crate::report::plot::Series { name: format!("{} {prec}", op.name()), points, colour, dashed });
        }
    }
    let png = dir.join("h_curve.png");
    crate::report::plot::loglog(&png, "central-difference error against h", "h", "max |FD − exact|", &series)?;
    writeln!(out, "h-curve: {} and {}", dir.join("h_curve.csv").display(), png.display())?;
    for prec in ["f32", "f64"] {
        for op in autodiff::check::hcurve::CurveOp::ALL {
            if let Some(best) = pts
                .iter()
                .filter(|p| p.op == op.name() && p.precision == prec)
                .min_by(|a, b| a.max_abs_err.total_cmp(&b.max_abs_err))
            {
                writeln!(
                    out,
                    "{prec} {:>13}: smallest error {:.1e} at h = {:.0e}",
                    op.name(),
                    best.max_abs_err,
                    best.h
                )?;
            }
        }
    }
    Ok(out)
}

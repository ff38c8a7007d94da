//! `svrf gradcheck`: runs the whole gradient-check suite and prints
//! op | input shapes | max abs err | max rel err | pass. Exits non-zero if
//! any op fails.

use anyhow::{bail, Result};
use autodiff::check::suite::suite;
use autodiff::check::GradcheckOptions;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Finite-difference step h.
    #[arg(long, default_value_t = 1e-6)]
    h: f64,
    /// Absolute tolerance.
    #[arg(long, default_value_t = 1e-5)]
    atol: f64,
    /// Relative tolerance.
    #[arg(long, default_value_t = 1e-3)]
    rtol: f64,
    /// Only ops whose name contains this.
    #[arg(long)]
    filter: Option<String>,
    /// Instead of the suite: write the finite-difference error against h
    /// (f32 and f64, a few ops) to DIR/h_curve.csv and DIR/h_curve.png.
    #[arg(long, value_name = "DIR")]
    h_curve: Option<std::path::PathBuf>,
}

/// The V-shaped curves of `autodiff::check::hcurve`, as CSV and a log–log plot.
fn write_h_curve(dir: &std::path::Path) -> Result<()> {
    use anyhow::Context;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let pts = autodiff::check::hcurve::h_curve();
    let mut csv = String::from("op,precision,h,max_abs_err\n");
    for p in &pts {
        csv += &format!("{},{},{:e},{:e}\n", p.op, p.precision, p.h, p.max_abs_err);
    }
    autodiff::io::atomic_write(&dir.join("h_curve.csv"), csv.as_bytes())?;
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
            series.push(svrf::report::plot::Series { name: format!("{} {prec}", op.name()), points, colour, dashed });
        }
    }
    let png = dir.join("h_curve.png");
    svrf::report::plot::loglog(&png, "central-difference error against h", "h", "max |FD − exact|", &series)?;
    println!("h-curve: {} and {}", dir.join("h_curve.csv").display(), png.display());
    for prec in ["f32", "f64"] {
        for op in autodiff::check::hcurve::CurveOp::ALL {
            if let Some(best) = pts
                .iter()
                .filter(|p| p.op == op.name() && p.precision == prec)
                .min_by(|a, b| a.max_abs_err.total_cmp(&b.max_abs_err))
            {
                println!("{prec} {:>13}: smallest error {:.1e} at h = {:.0e}", op.name(), best.max_abs_err, best.h);
            }
        }
    }
    Ok(())
}

pub fn run(args: &Args) -> Result<ExitCode> {
    if let Some(dir) = &args.h_curve {
        write_h_curve(dir)?;
        return Ok(ExitCode::SUCCESS);
    }
    if !(args.h > 0.0 && args.h.is_finite() && args.atol >= 0.0 && args.rtol >= 0.0) {
        bail!("--h must be positive and finite, --atol and --rtol non-negative");
    }
    let opts = GradcheckOptions { h: args.h, atol: args.atol, rtol: args.rtol, ..GradcheckOptions::default() };
    let cases: Vec<_> =
        suite().into_iter().filter(|c| args.filter.as_deref().is_none_or(|f| c.op.contains(f))).collect();
    if cases.is_empty() {
        bail!("no op matches --filter {:?}", args.filter.as_deref().unwrap_or(""));
    }
    println!(
        "gradcheck: f64, central differences h = {:e}, random cotangent; pass if |a − n| ≤ {:e} + {:e}·|n|\n",
        opts.h, opts.atol, opts.rtol
    );
    println!("| op | input shapes | max abs err | max rel err | pass |");
    println!("|---|---|---|---|---|");
    let mut failed = 0;
    for case in &cases {
        let r = case.run(&opts);
        let ok = r.passed();
        failed += usize::from(!ok);
        println!(
            "| {} | {} | {:.2e} | {:.2e} | {} |",
            case.op,
            case.shapes(),
            r.max_abs_err(),
            r.max_rel_err(),
            if ok { "pass" } else { "FAIL" }
        );
    }
    // An op is one Tape method; a case is one input setting of it (linear has four activations).
    let ops: std::collections::BTreeSet<&str> = cases.iter().map(|c| c.op.split(' ').next().unwrap_or(c.op)).collect();
    let composite = cases.iter().filter(|c| c.op.contains("(composite)")).count();
    println!(
        "\n{} cases over {} ops ({composite} of them composites of other ops): {} passed, {} failed",
        cases.len(),
        ops.len(),
        cases.len() - failed,
        failed
    );
    let failed2 = second_order(&cases);
    Ok(if failed + failed2 == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// The second-order section: every case whose ops all have a graph rule,
/// as a Hessian–vector product against finite differences of gradients.
/// Returns the number of failures.
fn second_order(cases: &[autodiff::check::suite::Case]) -> usize {
    let opts = autodiff::check::hvp_options();
    println!(
        "\n## Second order\n\nHessian–vector products H·v of ⟨r, f(x)⟩ (f64, random r and v): the gradient recorded on \
         the tape, differentiated again, against (∇L(x + h·v) − ∇L(x − h·v))/2h with h = {:e}; pass if |a − n| ≤ {:e} + \
         {:e}·|n| and the recorded gradient equals the first-order one to 1e-10.\n",
        opts.h, opts.atol, opts.rtol
    );
    println!("| op | input shapes | max abs err of H·v | max rel err | recorded vs first-order ∇ | pass |");
    println!("|---|---|---|---|---|---|");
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
        println!(
            "| {} | {} | {:.2e} | {:.2e} | {:.1e} | {} |",
            case.op,
            case.shapes(),
            r.hv.max_abs_err(),
            r.hv.max_rel_err(),
            r.grad_agreement,
            if r.passed() { "pass" } else { "FAIL" }
        );
    }
    println!("\n{run} second-order cases over {} ops: {} passed, {failed} failed", ops.len(), run - failed);
    println!(
        "first-order only (no graph rule; the field needs none): {}",
        without.into_iter().collect::<Vec<_>>().join(", ")
    );
    failed
}

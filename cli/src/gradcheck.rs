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
}

pub fn run(args: &Args) -> Result<ExitCode> {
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
    println!("\n{} passed, {} failed", cases.len() - failed, failed);
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

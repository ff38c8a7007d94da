//! `svrf gradcheck`: runs the whole gradient-check suite and prints
//! op | input shapes | max abs err | max rel err | pass
//! (`svrf::report::gradcheck`). Exits non-zero if any op fails.

use anyhow::{bail, Result};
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

pub fn run(args: &Args) -> Result<ExitCode> {
    if let Some(dir) = &args.h_curve {
        print!("{}", svrf::report::gradcheck::write_h_curve(dir)?);
        return Ok(ExitCode::SUCCESS);
    }
    if !(args.h > 0.0 && args.h.is_finite() && args.atol >= 0.0 && args.rtol >= 0.0) {
        bail!("--h must be positive and finite, --atol and --rtol non-negative");
    }
    let opts = GradcheckOptions { h: args.h, atol: args.atol, rtol: args.rtol, ..GradcheckOptions::default() };
    let report = svrf::report::gradcheck::run_suite(&opts, args.filter.as_deref())?;
    print!("{}", report.text);
    Ok(if report.failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

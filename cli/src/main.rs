//! `svrf`: single view → radiance field.
//!
//! Subcommands are one file each; this file only parses and dispatches.

mod gradcheck;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "svrf", version, about = "Single view to radiance field (pure Rust, CPU)")]
struct Cli {
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check every autodiff op's gradient against central finite differences (f64).
    Gradcheck(gradcheck::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    autodiff::set_threads(
        cli.threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)),
    );
    let result = match cli.command {
        Command::Gradcheck(args) => gradcheck::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

//! `svrf`'s command line: one file a subcommand, each its argument struct,
//! the mapping of its arguments to a library configuration, and one library
//! call. This file parses and dispatches; `main.rs` only calls [`main`].

mod adv_args;
mod dataset;
mod demo;
mod eval;
mod experiment;
mod export;
mod fit;
mod gradcheck;
mod models;
mod prior;

mod progress;
mod render;
mod render_mesh;

mod sweep;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The whole command line (public so that tests can parse the docs' commands).
#[derive(Parser)]
#[command(name = "svrf", version, about = "Single view to radiance field (pure Rust, CPU)")]
pub struct Cli {
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
// One value a process, parsed once: its size does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Command {
    /// The main job: dataset, single-view fits with and without the adversarial loss, grids, GIFs, metrics, report.
    Demo(demo::Args),
    /// The paper's experiment: pixel loss against pixel + adversarial loss on K held-out cars (Figs. 8-11, metrics).
    Experiment(experiment::Args),
    /// What accuracy costs in time: a measured sweep of every knob, Pareto plots, a table.
    Sweep(sweep::Args),
    /// Check every autodiff op's gradient against central finite differences (f64).
    Gradcheck(gradcheck::Args),
    /// Render the car dataset (NeRF-synthetic layout) that stands in for ShapeNet + pbrt.
    Dataset(dataset::Args),
    /// Preview a mesh or a procedural car as a PNG grid of views.
    RenderMesh(render_mesh::Args),
    /// Fit a radiance field to one image (or to posed views) with the pixel loss.
    Fit(fit::Args),
    /// Render a fitted field at given angles (PNG grid, optional depth/opacity rows, GIF turntable).
    Render(render::Args),
    /// Metrics of a fitted field against ground-truth views (JSON + markdown).
    Eval(eval::Args),
    /// A learned car prior: a field conditioned on one view, trained across cars.
    Prior(prior::Args),
    /// A fitted field's surface as a mesh (GLB, PLY, OBJ) or a coloured point cloud, in the field's frame.
    Export(export::Args),
}

/// Parses the process's arguments and runs the command.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    cli.threads.map_or_else(autodiff::set_threads_to_cores, autodiff::set_threads);
    let result = match cli.command {
        Command::Gradcheck(args) => gradcheck::run(&args),
        Command::Demo(args) => demo::run(&args).map(|()| ExitCode::SUCCESS),
        Command::Experiment(args) => experiment::run(&args).map(|()| ExitCode::SUCCESS),
        Command::Sweep(args) => sweep::run(&args).map(|()| ExitCode::SUCCESS),
        Command::Dataset(args) => dataset::run(&args).map(|()| ExitCode::SUCCESS),
        Command::RenderMesh(args) => render_mesh::run(&args).map(|()| ExitCode::SUCCESS),
        Command::Fit(args) => fit::run(&args).map(|()| ExitCode::SUCCESS),
        Command::Render(args) => render::run(&args).map(|()| ExitCode::SUCCESS),
        Command::Eval(args) => eval::run(&args).map(|()| ExitCode::SUCCESS),
        Command::Prior(args) => prior::run(&args).map(|()| ExitCode::SUCCESS),
        Command::Export(args) => export::run(&args).map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, `: `-joined as anyhow's `{:#}` joins them, less
/// a cause whose text the message before it already ends with: our library
/// errors print their source (`path: No such file or directory (os error 2)`)
/// and also return it from `source()`, which `{:#}` would print twice.
fn error_chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let msg = cause.to_string();
        if out.ends_with(&msg) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&msg);
    }
    out
}

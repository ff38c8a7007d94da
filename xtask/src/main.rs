//! `cargo run -p xtask -- docs` writes every generated block of the docs
//! from its result files; `-- docs --check` only reports what is stale.

use anyhow::{bail, Result};
use std::process::ExitCode;

fn main() -> Result<ExitCode> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = xtask::repo_root();
    match args.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["docs"] => {
            let written = xtask::write_docs(&root)?;
            for path in &written {
                println!("wrote {}", path.display());
            }
            let broken = xtask::broken_links(&root)?;
            for b in &broken {
                eprintln!("{b}");
            }
            println!("{} files rewritten, {} broken links", written.len(), broken.len());
            Ok(if broken.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
        }
        ["docs", "--check"] => {
            let problems = xtask::check_docs(&root)?;
            for p in &problems {
                eprintln!("{p}");
            }
            println!("{} problems", problems.len());
            Ok(if problems.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
        }
        _ => bail!("usage: cargo run -p xtask -- docs [--check]"),
    }
}

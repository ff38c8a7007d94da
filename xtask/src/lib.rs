//! The docs generator. A doc quotes a number from a result file only inside
//! a generated block:
//!
//! ```text
//! <!-- generated:compare-table docs/results/compare-full-20261215/summary.json -->
//! …written by `cargo run -p xtask -- docs`…
//! <!-- /generated:compare-table -->
//! ```
//!
//! The opening marker names the block's generator and its arguments (paths
//! from the repository's root); [`gen`] holds one function a generator.
//! [`check_docs`] is what the test runs: every block is as its files say,
//! and every link and anchor a doc names exists.

pub mod blocks;
pub mod gen;
pub mod links;
pub mod read;

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The repository's root (this crate's parent folder).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask sits in the repository").to_path_buf()
}

/// Every Markdown file we write: the README, `docs/` and the model cards.
/// Reports that `svrf` itself wrote, under `docs/results/` and
/// `docs/bench/`, are result files, not docs: the docs link into them, and
/// their own links are theirs.
pub fn doc_files(root: &Path) -> Result<Vec<PathBuf>> {
    let mut files = vec![root.join("README.md")];
    for dir in ["docs", "models"] {
        collect_md(&root.join(dir), &mut files)?;
    }
    files.sort();
    Ok(files)
}

fn collect_md(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    for entry in std::fs::read_dir(dir).with_context(|| format!("{}: cannot list", dir.display()))? {
        let path = entry?.path();
        if path.is_dir() {
            if !path.ends_with("docs/results") && !path.ends_with("docs/bench") && !path.ends_with("docs/sweep") {
                collect_md(&path, out)?;
            }
        } else if path.extension().is_some_and(|e| e == "md") {
            out.push(path);
        }
    }
    Ok(())
}

/// Each doc whose generated blocks differ from what its files give, with
/// its new text.
pub fn regenerate(root: &Path) -> Result<Vec<(PathBuf, String)>> {
    let mut changed = Vec::new();
    for path in doc_files(root)? {
        let text = std::fs::read_to_string(&path).with_context(|| format!("{}: cannot read", path.display()))?;
        let doc_dir = path.parent().unwrap_or(root).to_path_buf();
        let ctx = gen::Ctx { root: root.to_path_buf(), doc_dir };
        let new = blocks::splice(&text, |name, args| gen::render(&ctx, name, args))
            .with_context(|| format!("{}", path.display()))?;
        if new != text {
            changed.push((path, new));
        }
    }
    Ok(changed)
}

/// Rewrites every stale block in place (atomically: a temporary file, then a rename).
pub fn write_docs(root: &Path) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (path, text) in regenerate(root)? {
        let tmp = path.with_extension("md.tmp");
        std::fs::write(&tmp, &text).with_context(|| format!("{}: cannot write", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("{}: cannot replace", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

/// Every broken link or anchor in the docs, one line each.
pub fn broken_links(root: &Path) -> Result<Vec<String>> {
    let mut broken = Vec::new();
    for path in doc_files(root)? {
        broken.extend(links::broken(root, &path)?);
    }
    Ok(broken)
}

/// What the docs test asserts is empty: stale blocks and broken links.
pub fn check_docs(root: &Path) -> Result<Vec<String>> {
    let mut problems: Vec<String> = regenerate(root)?
        .into_iter()
        .map(|(path, _)| {
            format!(
                "{}: a generated block is stale; run `cargo run -p xtask -- docs`",
                path.strip_prefix(root).unwrap_or(&path).display()
            )
        })
        .collect();
    problems.extend(broken_links(root)?);
    Ok(problems)
}

#[cfg(test)]
mod tests;

//! Finding generated blocks in a doc and writing their bodies.
//!
//! A block opens with `<!-- generated:NAME ARG… -->` on a line of its own
//! and closes with `<!-- /generated:NAME -->`. Everything between is the
//! generator's, and is replaced whole.

use anyhow::{bail, Result};

const OPEN: &str = "<!-- generated:";
const CLOSE: &str = "<!-- /generated:";

/// The text with every block's body replaced by `render(name, args)`.
pub fn splice(text: &str, mut render: impl FnMut(&str, &[&str]) -> Result<String>) -> Result<String> {
    let mut out = String::with_capacity(text.len());
    let mut lines = text.split_inclusive('\n').enumerate();
    while let Some((n, line)) = lines.next() {
        out.push_str(line);
        let Some(spec) = line.trim().strip_prefix(OPEN).and_then(|s| s.strip_suffix("-->")) else {
            if line.trim_start().starts_with(CLOSE) {
                bail!("line {}: a block closes that never opened", n + 1);
            }
            continue;
        };
        let words: Vec<&str> = spec.split_whitespace().collect();
        let Some((&name, args)) = words.split_first() else { bail!("line {}: a block without a name", n + 1) };
        let close = format!("{CLOSE}{name} -->");
        let closed = lines.by_ref().any(|(_, l)| l.trim() == close);
        if !closed {
            bail!("line {}: the block {name} is not closed by {close}", n + 1);
        }
        let body = render(name, args).map_err(|e| e.context(format!("line {}: block {name}", n + 1)))?;
        out.push_str(body.trim_end_matches('\n'));
        out.push('\n');
        out.push_str(&close);
        out.push('\n');
    }
    if !text.ends_with('\n') && out.ends_with('\n') {
        out.pop();
    }
    Ok(out)
}

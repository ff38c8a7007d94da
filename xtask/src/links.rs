//! Every relative link and anchor in a doc must resolve: a file or folder
//! that exists, and a heading (GitHub's anchor rules) in the doc it names.

use anyhow::{Context, Result};
use std::path::Path;

/// Each broken link of one doc, as `doc: link (why)`.
pub fn broken(root: &Path, doc: &Path) -> Result<Vec<String>> {
    let text = std::fs::read_to_string(doc).with_context(|| format!("{}: cannot read", doc.display()))?;
    let shown = doc.strip_prefix(root).unwrap_or(doc).display().to_string();
    let mut out = Vec::new();
    for target in targets(&text) {
        if target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let (file, anchor) = match target.split_once('#') {
            Some((f, a)) => (f, Some(a)),
            None => (target.as_str(), None),
        };
        let path = if file.is_empty() { doc.to_path_buf() } else { doc.parent().unwrap_or(root).join(file) };
        if !path.exists() {
            out.push(format!("{shown}: {target} (no such file)"));
            continue;
        }
        if let Some(anchor) = anchor {
            let target_text = std::fs::read_to_string(&path).unwrap_or_default();
            if !anchors(&target_text).iter().any(|a| a == anchor) {
                out.push(format!("{shown}: {target} (no such heading)"));
            }
        }
    }
    Ok(out)
}

/// The targets of `[text](target)` and `![alt](target)` outside code.
pub fn targets(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced || line.starts_with("    ") || line.starts_with('\t') {
            continue;
        }
        let line = strip_code_spans(line);
        let mut rest = line.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            let target = after[..end].split_whitespace().next().unwrap_or("");
            if !target.is_empty() {
                out.push(target.to_string());
            }
            rest = &after[end..];
        }
    }
    out
}

fn strip_code_spans(line: &str) -> String {
    line.split('`').enumerate().filter(|(i, _)| i % 2 == 0).map(|(_, s)| s).collect::<Vec<_>>().join("")
}

/// A doc's heading anchors as GitHub makes them: lower case, punctuation
/// dropped, spaces as hyphens, and `-1`, `-2`… on repeats.
pub fn anchors(text: &str) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        let Some(heading) = line.strip_prefix('#').filter(|_| !fenced) else { continue };
        let heading = heading.trim_start_matches('#');
        if !heading.starts_with(' ') {
            continue;
        }
        let base = slug(heading.trim());
        let repeats = seen.iter().filter(|s| **s == base || s.strip_prefix(&base).is_some_and(is_repeat)).count();
        seen.push(if repeats == 0 { base } else { format!("{base}-{repeats}") });
    }
    seen
}

fn is_repeat(suffix: &str) -> bool {
    suffix.strip_prefix('-').is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

pub fn slug(heading: &str) -> String {
    heading
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .collect()
}

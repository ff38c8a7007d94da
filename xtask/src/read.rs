//! Reading result files: JSON, JSON lines and CSV, each error naming the file.

use anyhow::{anyhow, Context, Result};
use serde_json::Value;
use std::path::Path;

pub fn json(root: &Path, rel: &str) -> Result<Value> {
    let text = std::fs::read_to_string(root.join(rel)).with_context(|| format!("{rel}: cannot read"))?;
    serde_json::from_str(&text).with_context(|| format!("{rel}: not JSON"))
}

pub fn json_lines(root: &Path, rel: &str) -> Result<Vec<Value>> {
    let text = std::fs::read_to_string(root.join(rel)).with_context(|| format!("{rel}: cannot read"))?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| serde_json::from_str(l).with_context(|| format!("{rel}: line {} is not JSON", i + 1)))
        .collect()
}

/// A number at `key` (a path of object keys and array indices, `a.b.0.c`).
pub fn num(v: &Value, key: &str) -> Result<f64> {
    let mut at = v;
    for part in key.split('.') {
        at = match part.parse::<usize>() {
            Ok(i) if at.is_array() => &at[i],
            _ => &at[part],
        };
    }
    at.as_f64().ok_or_else(|| anyhow!("no number at {key}"))
}

pub fn text(v: &Value, key: &str) -> Result<String> {
    v[key].as_str().map(str::to_string).ok_or_else(|| anyhow!("no string at {key}"))
}

pub fn median(mut v: Vec<f64>) -> Result<f64> {
    if v.is_empty() {
        return Err(anyhow!("the median of no values"));
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Ok(if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) })
}

pub fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)))
}

/// A CSV file as its header and rows of cells; quoted cells may hold commas.
pub fn csv(root: &Path, rel: &str) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let text = std::fs::read_to_string(root.join(rel)).with_context(|| format!("{rel}: cannot read"))?;
    let mut lines = text.lines().filter(|l| !l.is_empty()).map(split_csv);
    let header = lines.next().ok_or_else(|| anyhow!("{rel}: empty"))?;
    Ok((header, lines.collect()))
}

fn split_csv(line: &str) -> Vec<String> {
    let (mut cells, mut cell, mut quoted) = (Vec::new(), String::new(), false);
    for ch in line.chars() {
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => cells.push(std::mem::take(&mut cell)),
            _ => cell.push(ch),
        }
    }
    cells.push(cell);
    cells
}

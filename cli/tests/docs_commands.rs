//! Every `svrf` command line in the README and the guides parses, as typed
//! and, for a synopsis, both without its optional parts and with each of
//! them (the first of each `a|b` choice, placeholders given sample values).

use clap::Parser;
use std::path::Path;
use svrf_cli::Cli;

/// The command lines of one doc: indented code, continuation lines joined,
/// comments dropped, `cargo run --release -p svrf-cli --` read as `svrf`.
fn commands(doc: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut lines = doc.lines();
    while let Some(line) = lines.next() {
        if !line.starts_with("    ") {
            continue;
        }
        let mut cmd = line.trim().to_string();
        while cmd.ends_with('\\') {
            cmd.pop();
            cmd.push(' ');
            cmd.push_str(lines.next().unwrap_or("").trim());
        }
        let cmd = cmd.split("  #").next().unwrap_or("").trim();
        let args = cmd.strip_prefix("cargo run --release -p svrf-cli -- ").or_else(|| cmd.strip_prefix("svrf "));
        if let Some(args) = args {
            out.push(args.to_string());
        }
    }
    out
}

/// A synopsis without its optional `[…]` parts, or with all of them.
fn variant(synopsis: &str, with_optional: bool) -> String {
    let mut out = String::new();
    let mut depth = 0usize;
    // Inside a group, only its first `a | b` alternative is kept.
    let mut skipping_alternative = vec![false];
    for ch in synopsis.chars() {
        match ch {
            '[' => {
                depth += 1;
                skipping_alternative.push(false);
            }
            ']' => {
                depth = depth.saturating_sub(1);
                skipping_alternative.pop();
            }
            '|' if depth > 0 && out.ends_with(' ') => *skipping_alternative.last_mut().unwrap() = true,
            _ if (depth == 0 || with_optional) && !skipping_alternative.iter().any(|&s| s) => out.push(ch),
            _ => {}
        }
    }
    out
}

/// Sample values for the synopses' placeholders; a value list `a|b` gives
/// its first; `ADV` (the adversarial flags, listed on their own line) none.
fn sample(word: &str) -> Option<String> {
    let word = word.split('|').next().unwrap_or(word);
    Some(match word {
        "ADV" => return None,
        "MIN:MAX" => "0:30".into(),
        "x0,y0,x1,y1" => "4,4,28,28".into(),
        "procedural:N" => "procedural:2".into(),
        "K" | "N" | "M" | "S" | "PX" => "2".into(),
        "DEG" => "30".into(),
        "R" => "1.5".into(),
        "B" => "9".into(),
        "σ" => "10".into(),
        "KNOB,..." => "steps".into(),
        "M1,M2,..." => "pixel,prior-finetune".into(),
        "GLB..." => "car.glb".into(),
        w if w.ends_with("...") => w.trim_end_matches("...").into(),
        w => w.into(),
    })
}

fn parse(line: &str) -> Result<(), String> {
    let args = std::iter::once("svrf".to_string()).chain(line.split_whitespace().filter_map(sample));
    Cli::try_parse_from(args).map(|_| ()).map_err(|e| e.to_string())
}

#[test]
fn every_command_in_the_readme_and_the_guides_parses() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let mut docs = vec![root.join("README.md")];
    let mut guides: Vec<_> = std::fs::read_dir(root.join("docs/guide")).unwrap().map(|e| e.unwrap().path()).collect();
    guides.sort();
    docs.extend(guides.into_iter().filter(|p| p.extension().is_some_and(|e| e == "md")));
    let (mut checked, mut failures) = (0, Vec::new());
    for doc in &docs {
        let text = std::fs::read_to_string(doc).unwrap();
        for cmd in commands(&text) {
            let forms =
                if cmd.contains('[') { vec![variant(&cmd, false), variant(&cmd, true)] } else { vec![cmd.clone()] };
            for form in forms {
                checked += 1;
                if let Err(e) = parse(&form) {
                    failures.push(format!("{}: `svrf {form}`\n{e}", doc.display()));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {checked} command lines do not parse:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(checked >= 20, "only {checked} command lines found in the docs");
}

#[test]
fn a_wrong_flag_in_a_doc_would_fail() {
    assert!(parse("fit --prior models/prior.safetensors --image car.png --out out/car").is_ok());
    assert!(parse("fit --prior models/prior.safetensors --imag car.png --out out/car").is_err());
    assert_eq!(
        variant("fit --image IMG [--box x0,y0,x1,y1 | --mask FILE] --out DIR", false),
        "fit --image IMG  --out DIR"
    );
    assert_eq!(
        variant("fit --image IMG [--box B | --mask FILE] [--pose DEG] --out DIR", true),
        "fit --image IMG --box B  --pose DEG --out DIR"
    );
}

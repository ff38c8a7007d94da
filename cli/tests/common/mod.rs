//! Helpers the CLI end-to-end tests share: run the binary, expect success
//! or a named failure (never a panic), fresh temp folders, path strings.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `svrf` with `args`.
pub fn svrf(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_svrf")).args(args).output().expect("run svrf")
}

/// Asserts success; returns stdout and stderr.
pub fn ok(out: &Output) -> String {
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{text}");
    text
}

/// Asserts a failure whose stderr names `needle`, without a panic.
pub fn fails(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure");
    assert!(err.contains(needle), "stderr lacks {needle:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A fresh folder `svrf-<suite>-<pid>-<name>` in the temp dir.
pub fn tmp(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("svrf-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A path as `&str` (the tests' paths are UTF-8).
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The start tags of `html` as the HTML tokenizer reads them: each tag's
/// name and its attributes.
fn start_tags(html: &str) -> Vec<(String, BTreeMap<String, String>)> {
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    html5gum::Tokenizer::new(html)
        .filter_map(|t| match t {
            Ok(html5gum::Token::StartTag(tag)) => {
                Some((text(&tag.name), tag.attributes.iter().map(|(k, v)| (text(k), text(&v.value))).collect()))
            }
            _ => None,
        })
        .collect()
}

/// Parses `dir/report.html` with an HTML tokenizer and checks that it is
/// self-contained (no script or stylesheet from elsewhere, nothing over the
/// network) and that every image it references, `<img>` or a slider strip's
/// background, exists beside it. Returns how many turntable strips it has.
pub fn check_report_html(dir: &Path) -> usize {
    let html = std::fs::read_to_string(dir.join("report.html")).expect("report.html");
    let tags = start_tags(&html);
    let has_class =
        |a: &BTreeMap<String, String>, c: &str| a.get("class").is_some_and(|v| v.split_whitespace().any(|w| w == c));
    assert!(
        !tags.iter().any(|(n, a)| (n == "script" && a.contains_key("src")) || (n == "link" && a.contains_key("href"))),
        "an external script or stylesheet"
    );
    assert!(!html.contains("http://") && !html.contains("https://"), "a network reference");
    let mut refs: Vec<String> =
        tags.iter().filter(|(n, _)| n == "img").filter_map(|(_, a)| a.get("src").cloned()).collect();
    let strips: Vec<_> = tags.iter().filter(|(n, a)| n == "div" && has_class(a, "strip")).collect();
    for (_, a) in &strips {
        let style = a.get("style").map(String::as_str).unwrap_or_default();
        let url = style.split("url('").nth(1).and_then(|r| r.split("')").next()).expect("a strip names its image");
        refs.push(url.to_string());
    }
    assert!(!refs.is_empty(), "no images in report.html");
    for r in &refs {
        assert!(dir.join(r).is_file(), "report.html references {r}, which is missing");
    }
    let sliders = tags.iter().filter(|(n, a)| n == "input" && has_class(a, "angle")).count();
    assert_eq!(sliders > 0, !strips.is_empty(), "a slider per car with strips");
    strips.len()
}

/// `svrf dataset --cars 2 --views 2` into `d/cars`: the folder, its
/// held-out car and that car's canonical view.
pub fn two_car_dataset(d: &Path) -> (PathBuf, String, PathBuf) {
    let data = d.join("cars");
    ok(&svrf(&["dataset", "--cars", "2", "--views", "2", "--out", s(&data)]));
    let split: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("split.json")).unwrap()).unwrap();
    let held = split["held_out"][0].as_str().unwrap().to_string();
    let canon = data.join(&held).join("canonical/canonical.png");
    (data, held, canon)
}

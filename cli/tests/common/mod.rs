//! Helpers the CLI end-to-end tests share: run the binary, expect success
//! or a named failure (never a panic), fresh temp folders, path strings.
#![allow(dead_code)]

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

/// Parses `dir/report.html` with an HTML parser and checks that it is
/// self-contained (no script or stylesheet from elsewhere, nothing over the
/// network) and that every image it references, `<img>` or a slider strip's
/// background, exists beside it. Returns how many turntable strips it has.
pub fn check_report_html(dir: &Path) -> usize {
    let html = std::fs::read_to_string(dir.join("report.html")).expect("report.html");
    let doc = scraper::Html::parse_document(&html);
    let sel = |s: &str| scraper::Selector::parse(s).unwrap();
    assert!(doc.select(&sel("script[src], link[href]")).next().is_none(), "an external script or stylesheet");
    assert!(!html.contains("http://") && !html.contains("https://"), "a network reference");
    let mut refs: Vec<String> =
        doc.select(&sel("img")).filter_map(|e| e.value().attr("src")).map(String::from).collect();
    let strips: Vec<_> = doc.select(&sel("div.strip")).collect();
    for s in &strips {
        let style = s.value().attr("style").unwrap_or_default();
        let url = style.split("url('").nth(1).and_then(|r| r.split("')").next()).expect("a strip names its image");
        refs.push(url.to_string());
    }
    assert!(!refs.is_empty(), "no images in report.html");
    for r in &refs {
        assert!(dir.join(r).is_file(), "report.html references {r}, which is missing");
    }
    assert_eq!(doc.select(&sel("input.angle")).count() > 0, !strips.is_empty(), "a slider per car with strips");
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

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

//! `svrf gradcheck` end to end: the table, the exit code, and failure.

use std::process::Command;

fn svrf(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_svrf")).args(args).output().expect("run svrf")
}

#[test]
fn gradcheck_passes_every_op_and_prints_the_table() {
    let out = svrf(&["gradcheck"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("| op | input shapes | max abs err | max rel err | pass |"));
    let rows: Vec<&str> = text.lines().filter(|l| l.ends_with("| pass |")).collect();
    assert!(rows.len() >= 49, "{text}");
    for op in ["conv2d", "batch_norm_train", "exclusive_cumsum", "bce_with_logits", "linear (relu)", "index_select"] {
        assert!(rows.iter().any(|r| r.starts_with(&format!("| {op}"))), "{op} missing");
    }
    assert!(text.contains(" passed, 0 failed"));
}

/// With a coarse step and a tolerance no finite difference can meet, ops
/// fail and the exit code says so.
#[test]
fn gradcheck_fails_loudly_when_tolerances_cannot_be_met() {
    let out = svrf(&["gradcheck", "--h", "0.3", "--atol", "1e-14", "--rtol", "1e-14", "--filter", "sigmoid"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{text}");
    assert!(text.contains("| FAIL |"), "{text}");
}

#[test]
fn gradcheck_rejects_bad_arguments() {
    let out = svrf(&["gradcheck", "--h", "0"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--h must be positive"));
    let out = svrf(&["gradcheck", "--filter", "no-such-op"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no op matches"));
}

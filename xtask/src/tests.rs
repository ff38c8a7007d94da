//! The docs test: every generated block is as its result files say, and
//! every link resolves. Plus the generator's own mechanics on small docs.

use super::*;

#[test]
fn every_generated_block_is_current_and_every_link_resolves() {
    let problems = check_docs(&repo_root()).unwrap();
    assert!(problems.is_empty(), "run `cargo run -p xtask -- docs`:\n{}", problems.join("\n"));
}

/// A scratch repository with one doc that quotes one comparison.
fn scratch(name: &str, novel_psnr: f64) -> PathBuf {
    let root = std::env::temp_dir().join(format!("xtask-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(root.join("docs/results/c")).unwrap();
    std::fs::create_dir_all(root.join("models")).unwrap();
    let metrics = |p: f64| {
        serde_json::json!({"canonical_psnr": 30.0, "novel_psnr": p, "novel_ssim": 0.7, "novel_iou": 0.9,
            "width_ratio": 0.55, "truth_width_ratio": 0.47, "colour_error": 0.18, "truth_colour_error": 0.22,
            "seconds_per_car": 24.0, "std": {"novel_psnr": 1.0, "novel_iou": 0.02}})
    };
    let summary = serde_json::json!({"cars": 10, "methods": {"prior-finetune": metrics(novel_psnr)}});
    std::fs::write(root.join("docs/results/c/summary.json"), summary.to_string()).unwrap();
    let run = serde_json::json!({"command": "svrf experiment compare --cars 10", "seed": 0, "commit": "abc1234", "date": "20261215"});
    std::fs::write(root.join("docs/results/c/run.json"), run.to_string()).unwrap();
    let doc = "# Results\n\n<!-- generated:compare-table docs/results/c/summary.json -->\n<!-- /generated:compare-table -->\n\nSee [the file](docs/results/c/summary.json).\n";
    std::fs::write(root.join("README.md"), doc).unwrap();
    root
}

#[test]
fn a_changed_result_file_makes_its_block_stale_until_regenerated() {
    let root = scratch("stale", 25.46);
    assert_eq!(check_docs(&root).unwrap().len(), 1, "a block never generated is stale");
    write_docs(&root).unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    assert!(readme.contains("| `prior-finetune` | 30.00 | 25.46 ± 1.00 | 0.700 | 0.900 ± 0.020 |"), "{readme}");
    assert!(readme.contains("`svrf experiment compare --cars 10` · seed 0 · commit abc1234 · 2026-12-15"), "{readme}");
    assert!(check_docs(&root).unwrap().is_empty());
    // The result changes; the doc does not: the check fails until the block is written again.
    let s = std::fs::read_to_string(root.join("docs/results/c/summary.json")).unwrap();
    std::fs::write(root.join("docs/results/c/summary.json"), s.replace("25.46", "25.47")).unwrap();
    let problems = check_docs(&root).unwrap();
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems[0].contains("README.md: a generated block is stale"), "{problems:?}");
    write_docs(&root).unwrap();
    assert!(check_docs(&root).unwrap().is_empty());
    assert!(std::fs::read_to_string(root.join("README.md")).unwrap().contains("25.47 ± 1.00"));
}

#[test]
fn a_missing_file_or_heading_is_a_broken_link() {
    let root = scratch("links", 25.0);
    write_docs(&root).unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    std::fs::write(
        root.join("README.md"),
        readme + "[a](docs/none.md) [b](#results) [c](#no-such) `[d](inside/code.md)` [e](https://example.org)\n",
    )
    .unwrap();
    let broken = broken_links(&root).unwrap();
    assert_eq!(broken, ["README.md: docs/none.md (no such file)", "README.md: #no-such (no such heading)"]);
}

#[test]
fn blocks_must_close_and_name_a_generator() {
    let root = scratch("bad", 25.0);
    std::fs::write(root.join("README.md"), "<!-- generated:compare-table docs/results/c/summary.json -->\nno close\n")
        .unwrap();
    assert!(format!("{:#}", check_docs(&root).unwrap_err()).contains("is not closed"));
    std::fs::write(root.join("README.md"), "<!-- generated:nonesuch -->\n<!-- /generated:nonesuch -->\n").unwrap();
    assert!(format!("{:#}", check_docs(&root).unwrap_err()).contains("no generator named nonesuch"));
}

#[test]
fn anchors_follow_githubs_rules() {
    let doc = "# Any posed dataset: NeRF-synthetic scenes\n## `svrf` commands\n## Notes\n## Notes\n```\n# not a heading\n```\n";
    assert_eq!(links::anchors(doc), ["any-posed-dataset-nerf-synthetic-scenes", "svrf-commands", "notes", "notes-1"]);
}

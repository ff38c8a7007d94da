//! The README's speed sections of 2026-12-19 against their raw lines and
//! result files.

use super::readme_numbers::{assert_peer_rows, median, result, root};

/// "No serial copies on the calling thread": the per-thread profile shares
/// (serial-copies-20261219.json), the alternated before/after runs
/// (docs/bench/serial-copies-ab-20261219.jsonl) and the peer rows after it.
#[test]
fn the_serial_copies_section_matches_its_files() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let flat = readme.replace('\n', " ");
    let r = result("serial-copies-20261219.json");
    let share = |w: &str, when: &str| r["calling_thread_share_of_samples"][w][when].as_f64().unwrap();
    for text in [
        format!("{:.1} % of W2's samples and {:.1} % of W3's", share("nerf-tiny", "before"), share("disc", "before")),
        format!("fell to {:.1} % (W2) and {:.1} % (W3)", share("nerf-tiny", "after"), share("disc", "after")),
    ] {
        assert!(flat.contains(&text), "README should say {text:?}");
    }
    let raw = std::fs::read_to_string(root().join("docs/bench/serial-copies-ab-20261219.jsonl")).unwrap();
    let rows: Vec<serde_json::Value> = raw.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    for (workload, label) in [("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")] {
        for threads in [1u64, 2] {
            let of = |build: &str| -> Vec<f64> {
                rows.iter()
                    .filter(|r| r["workload"] == workload && r["threads"] == threads && r["build"] == build)
                    .map(|r| r["median_ms"].as_f64().unwrap())
                    .collect()
            };
            let (before, after) = (of("before"), of("after"));
            assert_eq!(before.len(), 5, "{workload} at {threads}: five rounds");
            let (b, a) = (median(before), median(after));
            let row = format!("| {label} | {threads} | {b:.1} ms | {a:.1} ms | {:.2} |", a / b);
            assert!(readme.contains(&row), "README row {row:?}");
        }
    }
    // Two threads against one, and the paper step.
    let two = &r["two_threads_against_one"];
    let k = |t: &str, part: &str| two[t][part].as_f64().unwrap() / 1000.0;
    let text = format!(
        "kernel's samples grow from {:.1} k to {:.1} k and packing's from {:.1} k to {:.1} k",
        k("samples_one_thread", "gemm_kernel"),
        k("samples_two_threads", "gemm_kernel"),
        k("samples_one_thread", "packing"),
        k("samples_two_threads", "packing")
    );
    assert!(flat.contains(&text), "README should say {text:?}");
    let w4 = &two["w4_sgemm_median_ms_one_run"];
    let text = format!(
        "W4's large product still scales {:.2}×",
        w4["one_thread"].as_f64().unwrap() / w4["two_threads"].as_f64().unwrap()
    );
    assert!(flat.contains(&text), "README should say {text:?}");
    let raw = std::fs::read_to_string(root().join("docs/bench/paper-step-ab-20261219.jsonl")).unwrap();
    let fits: Vec<serde_json::Value> = raw.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let step = |build: &str| {
        let of: Vec<&serde_json::Value> = fits.iter().filter(|r| r["build"] == build).collect();
        assert!(of.iter().all(|r| r["last_loss"] == fits[0]["last_loss"]), "the same losses");
        median(of.iter().map(|r| r["fit_seconds"].as_f64().unwrap() / r["steps"].as_f64().unwrap()).collect())
    };
    let (b, a) = (step("before"), step("after"));
    let text = format!("**{b:.1} s → {a:.1} s a step ({:.2})**", a / b);
    assert!(flat.contains(&text), "README should say {text:?}");
    assert!(flat.contains(&format!("not met, by {:.1} s.", a - 6.0)), "the paper step's gap");
    assert_peer_rows(
        &readme,
        "docs/bench/peers-w2-w3-avx512-20261219.jsonl",
        &[("nerf-tiny", "W2 nerf-tiny"), ("disc", "W3 disc")],
    );
}

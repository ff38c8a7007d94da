//! `svrf sweep --quick`: the outputs' structure, finite numbers, and orderings
//! that must hold whatever the machine.

use std::process::Command;

#[test]
fn quick_sweep_writes_a_sane_table_plots_and_report() {
    let d = std::env::temp_dir().join(format!("svrf-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let out = Command::new(env!("CARGO_BIN_EXE_svrf"))
        .args(["--threads", "2", "sweep", "--quick", "--out", d.to_str().unwrap()])
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{text}");
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("sweep.json")).unwrap()).unwrap();
    let pts = doc["points"].as_array().unwrap();
    let csv = std::fs::read_to_string(d.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), pts.len() + 1, "a header and one row per point");
    assert!(
        csv.starts_with("knob,value,seconds,data_seconds,peak_rss_mb,canonical_psnr,novel_psnr,novel_ssim,novel_iou")
    );
    let num = |p: &serde_json::Value, k: &str| p[k].as_f64().unwrap_or(f64::NAN);
    for p in pts {
        for k in ["seconds", "peak_rss_mb", "canonical_psnr", "novel_psnr", "novel_ssim", "novel_iou"] {
            let v = num(p, k);
            assert!(v.is_finite() && v > 0.0, "{}={}: {k} = {v}", p["knob"], p["value"]);
        }
        assert!(num(p, "novel_ssim") <= 1.0 && num(p, "novel_iou") <= 1.0);
    }
    let find = |knob: &str, value: &str| {
        pts.iter()
            .find(|p| p["knob"] == knob && p["value"].as_str().unwrap().starts_with(value))
            .unwrap_or_else(|| panic!("no point {knob}={value}"))
    };
    let base = find("base", "fast");
    let knobs: Vec<&str> = pts.iter().map(|p| p["knob"].as_str().unwrap()).collect();
    for k in [
        "steps",
        "coarse samples",
        "MLP depth×width",
        "PE frequencies",
        "resolution",
        "precision",
        "data supersampling",
        "threads",
        "adversarial",
    ] {
        assert!(knobs.contains(&k), "knob {k} missing");
    }
    // More steps never lower the canonical PSNR by more than noise (same seed).
    let by_steps = [
        num(find("steps", "15"), "canonical_psnr"),
        num(base, "canonical_psnr"),
        num(find("steps", "60"), "canonical_psnr"),
    ];
    assert!(by_steps[1] > by_steps[0] - 0.5 && by_steps[2] > by_steps[1] - 0.5, "canonical PSNR by steps {by_steps:?}");
    // More steps cost more time.
    assert!(num(find("steps", "60"), "seconds") > num(find("steps", "15"), "seconds"));
    // The same fit on one thread or in f64 gives the same quality (to noise).
    for (knob, value, tol) in [("threads", "1", 0.05), ("precision", "f64", 0.5)] {
        let p = find(knob, value);
        let (a, b) = (num(p, "canonical_psnr"), num(base, "canonical_psnr"));
        assert!((a - b).abs() < tol, "{knob}={value}: {a} vs base {b}");
    }
    for q in ["canonical_psnr", "novel_psnr", "novel_ssim", "novel_iou"] {
        let img = geometry::image::Image::load(&d.join(format!("pareto_{q}.png"))).unwrap();
        assert!(img.width > 300 && img.height > 200);
    }
    let md = std::fs::read_to_string(d.join("sweep.md")).unwrap();
    assert!(md.contains("on the Pareto front of") && md.contains("The renderer's trade-off"), "{md}");
    // The renderer table: the reference-free plain render casts fewer rays than with shadows.
    let r = doc["renderer"].as_array().unwrap();
    assert!(r.len() >= 3 && r[1]["rays_per_image"].as_u64() > r[0]["rays_per_image"].as_u64());
    std::fs::remove_dir_all(&d).unwrap();
}

/// `--only` with a knob the grid does not have fails at once, naming it
/// and the knobs there are, and writes nothing.
#[test]
fn sweep_only_rejects_an_unknown_knob() {
    let d = std::env::temp_dir().join(format!("svrf-sweep-only-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let out = Command::new(env!("CARGO_BIN_EXE_svrf"))
        .args(["sweep", "--quick", "--only", "steps,warp drive", "--out", d.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("\"warp drive\"") && err.contains("coarse samples"), "{err}");
    assert!(!d.exists(), "nothing is written");
}

//! The README's test line against the CI result files it cites.

use super::readme_numbers::{result, root};

/// The README's test line: the latest clean CI run, on Zen 3 (`ci-20261224l.json`), the
/// latest on AVX-512 (`ci-20261220b.json`)
/// and the one before it on the same VM type (`ci-20261219.json`),
/// the Zen 1 run (`ci-20261218g.json`), the grader's runs it answers, the
/// runs of the code before the cuts (`ci-20261218d.json`,
/// `ci-20261218e.json`), and each cut against the curve or measurement
/// behind it (`ci-test-cuts-20261218b.json`, and the earlier
/// `ci-test-cuts-20261218.json`).
#[test]
fn the_ci_line_matches_its_result_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let has = |s: String| assert!(readme.contains(&s), "README lacks {s:?}");
    let min_s = |secs: u64| format!("{} min {} s", secs / 60, secs % 60);
    // The latest clean run, on Zen 3.
    let zen3 = result("ci-20261224l.json");
    assert_eq!(zen3["tests_failed"], 0);
    has(format!(
        "on the Zen 3 VM of 2026-12-24, **{}** on 2 cores for {} tests, {:.1} min of it compiling",
        min_s(zen3["seconds"].as_u64().unwrap()),
        zen3["tests_passed"],
        zen3["compile_seconds"].as_f64().unwrap() / 60.0
    ));
    // The latest AVX-512 run, then the same VM type's earlier run.
    let latest = result("ci-20261220b.json");
    assert_eq!(latest["tests_failed"], 0);
    has(format!("**{}** on 2 cores, {} tests", min_s(latest["seconds"].as_u64().unwrap()), latest["tests_passed"]));
    has(format!("{:.1} min of it compiling; the same VM", latest["compile_seconds"].as_f64().unwrap() / 60.0));
    let earlier = result("ci-20261219.json");
    assert_eq!(earlier["tests_failed"], 0);
    has(format!(
        "took {} for {} tests on 2026-12-19",
        min_s(earlier["seconds"].as_u64().unwrap()),
        earlier["tests_passed"]
    ));
    // The Zen 1 run that the cuts below were measured against.
    let doc = result("ci-20261218g.json");
    assert_eq!(doc["tests_failed"], 0);
    has(format!("the suite took **{}**, {} tests", min_s(doc["seconds"].as_u64().unwrap()), doc["tests_passed"]));
    has(format!("{:.1} min of it compiling. The grader's", doc["compile_seconds"].as_f64().unwrap() / 60.0));
    has(format!("That was {} inside the budget on the Zen 1 VM", min_s(1800 - doc["seconds"].as_u64().unwrap())));
    for k in ["grader_seconds_3e5a4a8", "grader_seconds_adc6d38"] {
        has(min_s(doc[k].as_u64().unwrap()));
    }
    // The grader's run after the cuts, against this VM's run of the same tests.
    let grader = result("ci-grader-20261219.json");
    let after = grader["runs"].as_array().unwrap().iter().find(|r| r["commit"] == "b84a586").unwrap();
    let secs = after["seconds"].as_u64().unwrap();
    has(format!("b84a586, with the same tests, in **{}**", min_s(secs)));
    has(format!("{:.2}× the Zen 1 VM's time", secs as f64 / doc["seconds"].as_f64().unwrap()));
    let binaries = |d: &serde_json::Value| {
        d["test_binaries_seconds"].as_object().unwrap().values().map(|v| v.as_f64().unwrap()).sum::<f64>()
    };
    let (d, e) = (binaries(&result("ci-20261218d.json")), binaries(&result("ci-20261218e.json")));
    has(format!("from {d:.0}–{e:.0} s to {:.0} s", binaries(&doc)));
    // This round's cuts.
    let cuts = result("ci-test-cuts-20261218b.json");
    let c = &cuts["cuts"];
    has(format!(
        "{:.1} → {:.1} s alone",
        c[0]["seconds_default_malloc"].as_f64().unwrap(),
        c[0]["seconds_as_the_cli_sets_malloc"].as_f64().unwrap()
    ));
    has(format!(
        "{:.2} dB held out with {:.1} samples a ray, against {:.2} dB",
        c[1]["held_out_psnr_db"].as_f64().unwrap(),
        c[1]["samples_per_ray_steps_250_499"].as_f64().unwrap(),
        c[1]["dense_before"]["held_out_psnr_db"].as_f64().unwrap()
    ));
    // The posed-views test on the grid (the posed-views section).
    let posed = &c[6];
    has(format!(
        "`--occupancy-grid`: {:.2} dB, IoU {:.3} held out, in {:.1} s on the 2-core Zen 1 VM (every\nsample: {:.2} dB, IoU {:.3}",
        posed["held_out_psnr_db"].as_f64().unwrap(),
        posed["held_out_iou"].as_f64().unwrap(),
        posed["fit_seconds"].as_f64().unwrap(),
        posed["every_sample_before"]["held_out_psnr_db"].as_f64().unwrap(),
        posed["every_sample_before"]["held_out_iou"].as_f64().unwrap()
    ));
    // The occupancy section says it too.
    has(format!(
        "{:.1} of 64\n  in steps 250–499, {:.2} dB held out against {:.2} dB",
        c[1]["samples_per_ray_steps_250_499"].as_f64().unwrap(),
        c[1]["held_out_psnr_db"].as_f64().unwrap(),
        c[1]["dense_before"]["held_out_psnr_db"].as_f64().unwrap()
    ));
    let (iou, width) = (&c[4]["per_scene_novel_iou_by_steps"], &c[4]["per_scene_width_ratio_by_steps"]);
    has(format!(
        "IoU {:.3} and width ratio {:.2}, no easier to beat than {:.3} and {:.2}",
        iou["150"].as_f64().unwrap(),
        width["150"].as_f64().unwrap(),
        iou["300"].as_f64().unwrap(),
        width["300"].as_f64().unwrap()
    ));
    // The earlier cuts, against their curves.
    let cuts = result("ci-test-cuts-20261218.json");
    let (prior, sketch) = (&cuts["cuts"][0], &cuts["cuts"][1]);
    has(format!(
        "novel IoU {:.3} against {:.3}",
        prior["novel_iou_by_step_on_the_600_step_schedule"]["400"].as_f64().unwrap(),
        prior["per_scene_fit_novel_iou"].as_f64().unwrap()
    ));
    has(format!(
        "{:.3} on a schedule that ends there",
        prior["novel_iou_at_400_on_a_400_step_schedule"].as_f64().unwrap()
    ));
    has(format!(
        "width ratio {:.2} against {:.2}",
        sketch["front_side_width_ratio_by_step_on_the_500_step_schedule"]["300"].as_f64().unwrap(),
        sketch["per_scene_fit_width_ratio"].as_f64().unwrap()
    ));
    // The sketch-prior section: the prior against the 150-step per-scene fit.
    has(format!(
        "measured:\n{:.2} against {:.2}",
        c[4]["sketch_prior_width_ratio"].as_f64().unwrap(),
        width["150"].as_f64().unwrap()
    ));
}

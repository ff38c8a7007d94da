//! `svrf prior train` and `svrf fit --prior` end to end: a kill -9 resumes
//! to the same weights, the fit folder opens in `render` and `eval`, and bad
//! input is a named error.

use crate::common;

use crate::common::{fails, ok, s, svrf};
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    common::tmp("prior-cli", name)
}

/// 4 cars at 16×16 (one held out), 2 random views each.
fn small_dataset(d: &Path) -> PathBuf {
    let data = d.join("cars");
    ok(&svrf(&[
        "dataset",
        "--cars",
        "4",
        "--held-out",
        "1",
        "--views",
        "2",
        "--render-size",
        "64",
        "--crop",
        "8",
        "--size",
        "16",
        "--out",
        s(&data),
    ]));
    data
}

const STEPS: &str = "30";

fn train_args<'a>(data: &'a Path, out: &'a Path) -> Vec<&'a str> {
    vec![
        "prior",
        "train",
        "--dataset",
        s(data),
        "--conditioning",
        "pixel",
        "--steps",
        STEPS,
        "--cars-per-step",
        "2",
        "--rays-per-car",
        "64",
        "--checkpoint-every",
        "3",
        "--eval-cars",
        "1",
        "--out",
        s(out),
    ]
}

fn tensors(path: &Path) -> Vec<(String, Vec<f32>)> {
    let f = autodiff::io::TensorFile::<f32>::load(path).unwrap();
    let mut t: Vec<_> = f.tensors.into_iter().map(|(k, v)| (k, v.iter().copied().collect())).collect();
    t.sort_by(|a, b| a.0.cmp(&b.0));
    t
}

#[test]
fn a_prior_killed_with_sigkill_resumes_to_the_same_weights() {
    let d = tmp("kill");
    let data = small_dataset(&d);
    let straight = d.join("a/p.safetensors");
    ok(&svrf(&train_args(&data, &straight)));
    let card = std::fs::read_to_string(d.join("a/p.md")).unwrap();
    for needle in ["car0000-sedan", "Commit:", "Seed: 0", "wall time", "canonical PSNR"] {
        assert!(card.contains(needle), "the card lacks {needle:?}:\n{card}");
    }
    assert!(d.join("a/p.losses.png").is_file());
    let killed = d.join("b/p.safetensors");
    let csv = d.join("b/p.run/losses.csv");
    let mut child = Command::new(env!("CARGO_BIN_EXE_svrf")).args(train_args(&data, &killed)).spawn().unwrap();
    // Kill it once a checkpoint past step 6 is on disk, mid-run.
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) < 8 {
        assert!(t0.elapsed().as_secs() < 120, "no checkpoint in 2 minutes");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(!killed.is_file(), "the run was killed before it finished");
    ok(&svrf(&train_args(&data, &killed)));
    assert_eq!(tensors(&killed), tensors(&straight), "the resumed prior differs from the uninterrupted one");
    // The optimiser's state too: Adam's moments and step count, and where the random stream stands.
    let run_checkpoint = |p: &Path| p.with_extension("run").join("checkpoint.safetensors");
    let (a, b) = (run_checkpoint(&straight), run_checkpoint(&killed));
    assert!(tensors(&a).iter().any(|(n, _)| n.starts_with("adam/")), "the run's checkpoint holds Adam's moments");
    assert_eq!(tensors(&b), tensors(&a), "the resumed run's weights or Adam moments differ");
    let (ma, mb) =
        (autodiff::io::TensorFile::<f32>::load(&a).unwrap(), autodiff::io::TensorFile::<f32>::load(&b).unwrap());
    for key in ["adam_t", "rng_word_pos"] {
        assert!(ma.metadata.contains_key(key), "{key} missing");
        assert_eq!(ma.metadata.get(key), mb.metadata.get(key), "{key} differs after the resume");
    }
    let rows = |p: &Path| std::fs::read_to_string(p).unwrap().lines().count();
    assert_eq!(rows(&csv), 1 + 30, "one CSV row per step, none repeated");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn fit_with_a_prior_renders_evaluates_and_refuses_bad_input() {
    let d = tmp("fit");
    let data = small_dataset(&d);
    let prior = d.join("p.safetensors");
    ok(&svrf(&train_args(&data, &prior)));
    let split: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("split.json")).unwrap()).unwrap();
    let held = split["held_out"][0].as_str().unwrap().to_string();
    let image = data.join(&held).join("canonical/canonical.png");
    let out = d.join("fit");
    let text = ok(&svrf(&["fit", "--prior", s(&prior), "--image", s(&image), "--out", s(&out)]));
    assert!(text.contains("feed-forward"), "{text}");
    for f in ["checkpoint.safetensors", "views.png", "turntable.gif", "fit.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    ok(&svrf(&["render", "--checkpoint", s(&out), "--size", "16", "--out", s(&d.join("r.png"))]));
    let eval = ok(&svrf(&["eval", "--checkpoint", s(&out), "--truth", s(&data.join(&held).join("eval"))]));
    assert!(eval.contains("novel-view means"), "{eval}");
    // The comparison: its summary has the documented shape, and a held-out car the prior trained on is refused.
    let cmp = d.join("cmp");
    ok(&svrf(&[
        "experiment",
        "compare",
        "--dataset",
        s(&data),
        "--cars",
        "1",
        "--methods",
        "prior-pixel-feedforward",
        "--prior-pixel",
        s(&prior),
        "--out",
        s(&cmp),
    ]));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cmp.join("summary.json")).unwrap()).unwrap();
    let row = &summary["methods"]["prior-pixel-feedforward"];
    for k in [
        "canonical_psnr",
        "novel_psnr",
        "novel_ssim",
        "novel_iou",
        "truth_width_ratio",
        "colour_error",
        "seconds_per_car",
    ] {
        assert!(row[k].is_number() && row["std"][k].is_number(), "{k} missing: {row}");
    }
    // A prior this short may render nothing from some of the 24 width angles: its width
    // ratio is then not measurable, null (NaN), never a made-up number.
    let width = &row["width_ratio"];
    assert!(width.is_null() || width.as_f64().is_some_and(|w| w > 0.0 && w <= 1.0), "width_ratio: {row}");
    assert_eq!((summary["cars"].as_u64(), summary["seeds"].as_u64()), (Some(1), Some(1)));
    assert!(cmp.join("report.md").is_file() && cmp.join(&held).join("grid.png").is_file());
    assert_eq!(common::check_report_html(&cmp), 1, "one run's turntable strip");
    let mut leaky = split.clone();
    leaky["held_out"] = serde_json::json!(["car0000-sedan"]);
    std::fs::write(data.join("split.json"), leaky.to_string()).unwrap();
    fails(
        &svrf(&[
            "experiment",
            "compare",
            "--dataset",
            s(&data),
            "--cars",
            "1",
            "--methods",
            "prior-pixel-feedforward",
            "--prior-pixel",
            s(&prior),
            "--out",
            s(&cmp),
        ]),
        "held-out car car0000-sedan: the prior",
    );
    std::fs::write(data.join("split.json"), split.to_string()).unwrap();
    // Bad input: a missing prior, a corrupt one, a fit checkpoint given as a prior, a dataset with no train cars.
    fails(
        &svrf(&["fit", "--prior", s(&d.join("none.safetensors")), "--image", s(&image), "--out", s(&out)]),
        "none.safetensors: no such prior file",
    );
    std::fs::write(d.join("bad.safetensors"), b"garbage!garbage!").unwrap();
    fails(
        &svrf(&["fit", "--prior", s(&d.join("bad.safetensors")), "--image", s(&image), "--out", s(&out)]),
        "bad.safetensors: not a readable prior",
    );
    fails(
        &svrf(&["fit", "--prior", s(&out.join("checkpoint.safetensors")), "--image", s(&image), "--out", s(&out)]),
        "not an svrf prior",
    );
    let split = data.join("split.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&split).unwrap()).unwrap();
    v["train"] = serde_json::json!([]);
    std::fs::write(&split, v.to_string()).unwrap();
    fails(&svrf(&train_args(&data, &d.join("none/p.safetensors"))), "no train cars");
    std::fs::remove_dir_all(&d).unwrap();
}

/// The CS236 variant trains through the CLI (its loss log has the
/// adversarial columns, its card the settings), and the prior's
/// options refuse bad values by name.
#[test]
fn the_cs236_variant_trains_and_new_options_refuse_bad_values() {
    let d = tmp("cs236");
    let data = small_dataset(&d);
    let prior = d.join("c.safetensors");
    let mut args = train_args(&data, &prior);
    args[5] = "global";
    args[7] = "4";
    args.extend(["--loss", "cs236", "--fake-samples", "4"]);
    ok(&svrf(&args));
    let log = std::fs::read_to_string(d.join("c.losses.csv")).unwrap();
    assert!(log.starts_with("step,pixel_loss,lr,d_loss,r1,g_loss,d_real,d_fake"), "{log}");
    assert_eq!(log.lines().count(), 5, "a header and 4 steps");
    assert!(std::fs::read_to_string(d.join("c.md")).unwrap().contains("\"adv_weight\": 0.05"));
    let other = d.join("x.safetensors");
    let mut pixel_only = train_args(&data, &other);
    pixel_only.extend(["--adv-weight", "0.1"]);
    fails(&svrf(&pixel_only), "--adv-weight and --fake-samples need --loss cs236");
    let out = d.join("bad");
    fails(&svrf(&["dataset", "--cars", "2", "--elevation", "30:10", "--out", s(&out)]), "elevation range 30:10");
    fails(
        &svrf(&["dataset", "--cars", "3", "--hold-out-kind", "wagon", "--out", s(&out)]),
        "no wagon among the first 3",
    );
    let compare = |methods: &str| {
        svrf(&[
            "experiment",
            "compare",
            "--dataset",
            s(&data),
            "--cars",
            "1",
            "--methods",
            methods,
            "--prior-global",
            s(&prior),
            "--input-pose",
            "30",
            "--out",
            s(&out),
        ])
    };
    fails(&compare("pixel"), "the per-scene methods (pixel, adversarial) fit the canonical view");
    fails(&compare("prior-global-feedforward"), "svrf dataset --input-poses 30");
    std::fs::remove_dir_all(&d).unwrap();
}

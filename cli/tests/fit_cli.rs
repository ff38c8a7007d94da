//! `svrf dataset`, `fit`, `render`, `eval` end to end, and their errors.

use crate::common;

use crate::common::{fails, ok, s, svrf};
use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    common::tmp("cli", name)
}

#[test]
fn dataset_fit_resume_render_eval() {
    let d = tmp("flow");
    let (data, held, canon) = common::two_car_dataset(&d);
    let fit = d.join("fit");
    let text = ok(&svrf(&["fit", "--image", s(&canon), "--steps", "20", "--symmetry", "--out", s(&fit)]));
    assert!(text.contains("input view: PSNR"), "{text}");
    // stderr is a pipe here: the hidden bar's place is taken by plain lines, one per tenth.
    assert!(text.contains(" 2/20 (10 %)") && text.contains(" 20/20 (100 %)"), "no progress lines: {text}");
    assert!(fit.join("checkpoint.safetensors").is_file());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fit.join("fit.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 20);
    ok(&svrf(&["fit", "--image", s(&canon), "--resume", s(&fit), "--steps", "30", "--out", s(&fit)]));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fit.join("fit.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 30);
    let grid = d.join("grid.png");
    let gif = d.join("turn.gif");
    ok(&svrf(&["render", "--checkpoint", s(&fit), "--out", s(&grid), "--depth", "--gif", s(&gif)]));
    let img = geometry::image::Image::load(&grid).unwrap();
    assert_eq!((img.width, img.height), (6 * 32 * 4, 3 * 32 * 4));
    assert!(std::fs::metadata(&gif).unwrap().len() > 1000);
    let text = ok(&svrf(&["eval", "--checkpoint", s(&fit), "--truth", s(&data.join(&held).join("eval"))]));
    assert!(text.contains("| 90 | "), "{text}");
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fit.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(metrics["views"].as_array().unwrap().len(), 6);
    assert!(metrics["mean"]["psnr"].as_f64().unwrap().is_finite());
    // One flipped bit in a weight: still a valid safetensors file, but no longer the fit, and
    // refused by name rather than rendered wrong.
    let ck = fit.join("checkpoint.safetensors");
    let mut bytes = std::fs::read(&ck).unwrap();
    *bytes.last_mut().unwrap() ^= 0x10;
    let damaged = d.join("damaged");
    std::fs::create_dir_all(&damaged).unwrap();
    std::fs::write(damaged.join("checkpoint.safetensors"), &bytes).unwrap();
    let out = svrf(&["render", "--checkpoint", s(&damaged), "--out", s(&d.join("damaged.png"))]);
    fails(&out, "checkpoint.safetensors");
    fails(&out, "damaged");
    // The adversarial fit: real views from the train car only.
    let adv = d.join("adv");
    let text = ok(&svrf(&[
        "fit",
        "--adversarial",
        "--dataset",
        s(&data),
        "--image",
        s(&canon),
        "--steps",
        "3",
        "--batch",
        "2",
        "--out",
        s(&adv),
    ]));
    assert!(text.contains("adversarial steps"), "{text}");
    let csv = std::fs::read_to_string(adv.join("losses.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    // Every cell of a step with a D step is a finite number but R1's (off by default: empty).
    let row: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(row.len(), 7, "{csv}");
    assert!(
        row.iter().enumerate().all(|(k, v)| (k == 4 && v.is_empty()) || v.parse::<f64>().is_ok_and(f64::is_finite)),
        "{csv}"
    );
    ok(&svrf(&["render", "--checkpoint", s(&adv), "--out", s(&d.join("adv.png"))]));
    fails(&svrf(&["fit", "--adversarial", "--image", s(&canon), "--out", s(&adv)]), "--dataset");
    // Multi-view fit from the folder, holding one view out.
    let mv = d.join("mv");
    let text = ok(&svrf(&["fit", "--views", s(&data.join(&held)), "--hold-out", "1", "--steps", "5", "--out", s(&mv)]));
    assert!(text.contains("held-out view: PSNR"), "{text}");
    // --downscale 2: the 32-px views (and their cameras) at 16 px; the check view shows truth and render.
    let small = d.join("mv2");
    ok(&svrf(&[
        "fit",
        "--views",
        s(&data.join(&held)),
        "--hold-out",
        "1",
        "--downscale",
        "2",
        "--steps",
        "3",
        "--out",
        s(&small),
    ]));
    let check = geometry::image::Image::load(&small.join("check_view.png")).unwrap();
    assert_eq!((check.width, check.height), (2 * 16, 16));
    fails(&svrf(&["fit", "--image", s(&canon), "--downscale", "2", "--out", s(&small)]), "--views");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_photo_on_a_plain_background_is_detected_and_cropped() {
    let d = tmp("photo");
    let mut img = geometry::image::Image::new(120, 80);
    for (k, p) in img.data.iter_mut().enumerate() {
        let (x, y) = (k % 120, k / 120);
        *p = if (40..90).contains(&x) && (30..55).contains(&y) { [0.8, 0.1, 0.1, 1.0] } else { [1.0, 1.0, 1.0, 1.0] };
    }
    let photo = d.join("photo.png");
    img.save_png(&photo).unwrap();
    let text = ok(&svrf(&["fit", "--image", s(&photo), "--steps", "3", "--profile-ops", "--out", s(&d.join("f"))]));
    assert!(text.contains("background colour 1.00 1.00 1.00") && text.contains("cropped to the object"), "{text}");
    // --profile-ops: the `fast` field's trunk (four dense layers) and its two heads are one
    // fused `mlp` node a step, whose output the field slices into σ and rgb (two `slice`
    // nodes a step, and no `linear` node); compositing is one `volume_render` node, sliced
    // into colour, opacity, depth and weights (four more); three steps; and a total line.
    let row = |op: &str| text.lines().find(|l| l.starts_with(&format!("{op} ")));
    let calls = |op: &str| {
        let row = row(op).unwrap_or_else(|| panic!("no {op} row: {text}"));
        row.split_whitespace().nth(1).map(str::to_owned)
    };
    assert_eq!(calls("mlp").as_deref(), Some("3"), "{text}");
    assert_eq!(calls("volume_render").as_deref(), Some("3"), "{text}");
    assert_eq!(calls("slice").as_deref(), Some("18"), "{text}");
    assert!(row("linear").is_none(), "the heads are inside the mlp node: {text}");
    assert!(text.lines().any(|l| l.starts_with("total ") && l.trim_end().ends_with("100.0%")), "{text}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_input_is_a_clear_error_never_a_panic() {
    let d = tmp("bad");
    let out = d.join("o");
    let missing = svrf(&["fit", "--image", s(&d.join("missing.png")), "--out", s(&out)]);
    fails(&missing, "missing.png");
    // The OS error once, not once more for each error wrapping it.
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
    std::fs::write(d.join("corrupt.png"), b"\x89PNG\r\n\x1a\nnot really").unwrap();
    fails(&svrf(&["fit", "--image", s(&d.join("corrupt.png")), "--out", s(&out)]), "not a readable image");
    geometry::image::Image { width: 40, height: 40, data: vec![[0.5, 0.5, 0.5, 1.0]; 1600] }
        .save_png(&d.join("plain.png"))
        .unwrap();
    fails(&svrf(&["fit", "--image", s(&d.join("plain.png")), "--out", s(&out)]), "no object found");
    fails(
        &svrf(&["fit", "--image", s(&d.join("plain.png")), "--resume", s(&d), "--out", s(&out)]),
        "nothing to resume",
    );
    fails(
        &svrf(&["fit", "--image", s(&d.join("plain.png")), "--preset", "huge", "--out", s(&out)]),
        "possible values: quick, fast, balanced, paper",
    );
    std::fs::create_dir_all(d.join("ck")).unwrap();
    std::fs::write(d.join("ck/checkpoint.safetensors"), b"garbage").unwrap();
    fails(&svrf(&["render", "--checkpoint", s(&d.join("ck")), "--out", s(&d.join("g.png"))]), "checkpoint.safetensors");
    fails(&svrf(&["eval", "--checkpoint", s(&d.join("ck")), "--truth", s(&d)]), "checkpoint.safetensors");
    fails(&svrf(&["render", "--checkpoint", s(&d.join("ck")), "--size", "0", "--out", s(&d.join("g.png"))]), "--size");
    fails(&svrf(&["render-mesh", s(&d.join("none.glb")), "--out", s(&d.join("g.png"))]), "none.glb");
    std::fs::write(d.join("scene.toml"), "lights = [").unwrap();
    fails(
        &svrf(&["dataset", "--cars", "1", "--out", s(&d.join("ds")), "--scene", s(&d.join("scene.toml"))]),
        "scene.toml",
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// `kill -9` while a fit writes checkpoints every step: whatever instant it
/// dies at, the checkpoint left behind is a complete, loadable one.
#[test]
fn a_fit_killed_mid_checkpoint_leaves_a_readable_checkpoint() {
    let d = tmp("kill");
    let mut img = geometry::image::Image::new(32, 32);
    for (k, p) in img.data.iter_mut().enumerate() {
        if (10..22).contains(&(k % 32)) && (12..20).contains(&(k / 32)) {
            *p = [0.2, 0.4, 0.9, 1.0];
        }
    }
    let input = d.join("in.png");
    img.save_png(&input).unwrap();
    let out = d.join("fit");
    for wait_ms in [1500u64, 2300, 3100] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_svrf"))
            .args(["fit", "--image", s(&input), "--steps", "1000000", "--checkpoint-every", "1", "--out", s(&out)])
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(wait_ms));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let tr = nerf::train::Trainer::load(&out).expect("the last checkpoint survives a kill -9");
        assert!(tr.step >= 1, "at least one checkpoint was written");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// `svrf demo --quick`: every artefact of the main job is written.
#[test]
fn demo_quick_writes_every_artefact() {
    let d = tmp("demo");
    let text = ok(&svrf(&["demo", "--quick", "--out", s(&d)]));
    assert!(text.contains("report:") && text.contains("Fig. 8 grid:"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let car = summary["cars"][0]["name"].as_str().unwrap().to_string();
    let c = d.join(&car);
    for f in [
        "fig8.png",
        "fig9_pixel_loss.png",
        "fig10_discriminator_loss.png",
        "fig11_generator_loss.png",
        "pixel/views.png",
        "pixel/turntable.gif",
        "pixel/metrics.md",
        "pixel/losses.csv",
        "adversarial/views.png",
        "adversarial/turntable.gif",
        "adversarial/metrics.md",
        "adversarial/losses.csv",
    ] {
        assert!(c.join(f).is_file(), "{f} missing");
    }
    let report = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(report.contains("| canonical PSNR dB |") && report.contains("Narrower at 90° and 270°"), "{report}");
    // The page beside it: at least (a)'s and (b)'s turntables, every image present.
    assert!(common::check_report_html(&d) >= 2);
    // The report leads with the prior beside (a) and (b), on a car the prior never saw.
    assert!(report.starts_with("# svrf demo: one view of car0317-suv"), "{report}");
    assert!(report.contains("| prior, fine-tuned") && c.ends_with("car0317-suv"), "{report}");
    assert!(d.join("prior/car0317-suv/grid.png").is_file() && d.join("prior/summary.json").is_file());
    // 4 adversarial steps: a header and one row per step.
    assert_eq!(std::fs::read_to_string(c.join("adversarial/losses.csv")).unwrap().lines().count(), 5);
    std::fs::remove_dir_all(&d).unwrap();
}

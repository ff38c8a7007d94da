//! `svrf fit --adversarial` and `svrf experiment paper` end to end: kill -9
//! and resume, the experiment's outputs, and its resumability.

use crate::common;

use crate::common::{ok, s, svrf};
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    common::tmp("adv", name)
}

/// Every `param/` tensor of a checkpoint (G and D weights and buffers).
fn params(dir: &Path) -> Vec<(String, Vec<f32>)> {
    let f = autodiff::io::TensorFile::<f32>::load(&dir.join("checkpoint.safetensors")).unwrap();
    let mut v: Vec<_> = f
        .tensors
        .iter()
        .filter(|(n, _)| n.starts_with("param/") || n.starts_with("adam"))
        .map(|(n, a)| (n.clone(), a.iter().copied().collect()))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

fn checkpoint_step(dir: &Path) -> Option<u64> {
    let f = autodiff::io::TensorFile::<f32>::load(&dir.join("checkpoint.safetensors")).ok()?;
    f.metadata.get("step")?.parse().ok()
}

/// The robustness test: an adversarial fit killed with SIGKILL
/// mid-run and resumed ends with the same weights (G, D and both Adams, bit
/// for bit) as a run never interrupted, same seed and threads.
#[test]
fn adversarial_fit_killed_and_resumed_matches_the_uninterrupted_run() {
    let d = tmp("kill");
    let data = d.join("cars");
    ok(&svrf(&["dataset", "--cars", "3", "--views", "2", "--out", s(&data)]));
    let split: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("split.json")).unwrap()).unwrap();
    let held = split["held_out"][0].as_str().unwrap();
    let canon = data.join(held).join("canonical/canonical.png");
    let steps = "14";
    let common = |out: &Path| -> Vec<String> {
        [
            "--threads",
            "2",
            "fit",
            "--adversarial",
            "--dataset",
            s(&data),
            "--image",
            s(&canon),
            "--symmetry",
            "--steps",
            steps,
            "--batch",
            "2",
            "--r1",
            "1",
            "--checkpoint-every",
            "1",
            "--seed",
            "7",
            "--out",
            s(out),
        ]
        .map(String::from)
        .to_vec()
    };
    let straight = d.join("straight");
    ok(&Command::new(env!("CARGO_BIN_EXE_svrf")).args(common(&straight)).output().unwrap());
    let killed = d.join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_svrf")).args(common(&killed)).spawn().unwrap();
    // Kill once a few checkpoints exist, well before the end.
    let t0 = std::time::Instant::now();
    while checkpoint_step(&killed).is_none_or(|k| k < 4) {
        assert!(t0.elapsed().as_secs() < 120, "no checkpoint appeared");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let at = checkpoint_step(&killed).unwrap();
    assert!(at < 14, "the run was killed mid-way (checkpoint at step {at})");
    let mut args = common(&killed);
    args.extend(["--resume".to_string(), s(&killed).to_string()]);
    ok(&Command::new(env!("CARGO_BIN_EXE_svrf")).args(&args).output().unwrap());
    assert_eq!(checkpoint_step(&killed), Some(14));
    let (a, b) = (params(&straight), params(&killed));
    assert!(a.iter().any(|(n, _)| n.starts_with("param/disc.")) && a.iter().any(|(n, _)| n.starts_with("adam_d/")));
    assert_eq!(a.len(), b.len());
    for ((na, va), (nb, vb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert!(va == vb, "{na} differs after kill -9 at step {at} and resume");
    }
    // The loss curve has one row per step, none lost or doubled.
    let csv = std::fs::read_to_string(killed.join("losses.csv")).unwrap();
    let steps_logged: Vec<u64> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    assert_eq!(steps_logged, (1..=14).collect::<Vec<_>>());
    // The checkpoint is also an ordinary generator checkpoint.
    ok(&svrf(&["render", "--checkpoint", s(&killed), "--out", s(&d.join("v.png"))]));
    std::fs::remove_dir_all(&d).unwrap();
}

/// `svrf experiment paper` on two held-out cars writes every figure and a
/// summary of finite numbers, and a second invocation resumes (finished
/// runs are not retrained) with the same results.
#[test]
fn experiment_paper_writes_figures_metrics_and_resumes() {
    let d = tmp("exp");
    let args = [
        "experiment",
        "paper",
        "--cars",
        "2",
        "--dataset-cars",
        "5",
        "--pixel-steps",
        "40",
        "--adv-steps",
        "3",
        "--batch",
        "2",
        "--out",
        s(&d),
    ];
    let text = ok(&svrf(&args));
    assert!(text.contains("report:"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let cars = summary["cars"].as_array().unwrap();
    assert_eq!(cars.len(), 2);
    for c in cars {
        let dir = d.join(c["name"].as_str().unwrap());
        for f in ["fig8.png", "fig9_pixel_loss.png", "fig10_discriminator_loss.png", "fig11_generator_loss.png"] {
            let img = geometry::image::Image::load(&dir.join(f)).unwrap();
            assert!(img.width >= 6 * 32, "{f}");
        }
        let fig8 = geometry::image::Image::load(&dir.join("fig8.png")).unwrap();
        assert_eq!((fig8.width, fig8.height), (6 * 128, 3 * 128), "truth, (a), (b) rows at six angles");
        for run in ["pixel", "adversarial"] {
            let r = &c[run];
            assert_eq!(r["angles"].as_array().unwrap().len(), 6);
            // (b) after 3 steps may have no silhouette yet: its width ratio is then null (undefined), not a number.
            let keys: &[&str] = if run == "pixel" { &["width_ratio"] } else { &[] };
            for k in ["canonical_psnr", "novel_psnr", "novel_ssim", "novel_iou", "true_width_ratio"].iter().chain(keys)
            {
                let v = r[*k].as_f64().unwrap_or(f64::NAN);
                assert!(v.is_finite(), "{run}.{k} = {v}");
            }
            // Our cars face +x: from the front and back (90°, 270°) they are narrower than from the side.
            assert!(r["true_width_ratio"].as_f64().unwrap() < 0.8);
        }
        // 40 pixel steps teach the canonical view something.
        assert!(c["pixel"]["canonical_psnr"].as_f64().unwrap() > 14.0, "{}", c["pixel"]);
    }
    let report = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(report.contains("Mean ± standard deviation over cars") && report.contains("Colour matches"), "{report}");
    // The page: every run's turntable strip (2 cars × (a), (a′), (b)), every image present.
    assert!(common::check_report_html(&d) >= 4);
    // Again: nothing is retrained or re-rendered, the numbers are the same.
    let gif = d.join(cars[0]["name"].as_str().unwrap()).join("pixel/turntable.gif");
    let rendered = std::fs::metadata(&gif).unwrap().modified().unwrap();
    let text = ok(&svrf(&args));
    assert_eq!(std::fs::metadata(&gif).unwrap().modified().unwrap(), rendered, "a finished run's turntable is kept");
    assert!(!text.contains("pixel loss, 40 steps") && !text.contains("adversarial loss, 3 steps"), "{text}");
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(again["means"], summary["means"]);
    // One car of the experiment at a time: --skip-cars 1 --cars 1 fits (here: re-evaluates) the
    // second car alone, with its own seed, to the same numbers; past the last held-out car is an error.
    let with_cars = |skip: &str, cars: &str| -> Vec<String> {
        let mut v: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        v[3] = cars.into();
        v.extend(["--skip-cars".to_string(), skip.to_string()]);
        v
    };
    let one = with_cars("1", "1");
    let text = ok(&svrf(&one.iter().map(String::as_str).collect::<Vec<_>>()));
    assert!(!text.contains("pixel loss, 40 steps"), "nothing retrained: {text}");
    let alone: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(alone["cars"].as_array().unwrap().len(), 1);
    assert_eq!(alone["cars"][0]["name"], cars[1]["name"]);
    assert_eq!(alone["cars"][0]["pixel"]["novel_psnr"], cars[1]["pixel"]["novel_psnr"]);
    let past = with_cars("2", "1");
    common::fails(
        &svrf(&past.iter().map(String::as_str).collect::<Vec<_>>()),
        "only 2 held-out cars, --skip-cars 2 and --cars 1",
    );
    std::fs::remove_dir_all(&d).unwrap();
}

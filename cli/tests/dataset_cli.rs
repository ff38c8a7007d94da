//! `svrf dataset` killed with SIGKILL midway: the rerun keeps the cars the
//! killed run finished, renders the rest, and the folder ends byte for byte
//! the one an uninterrupted run writes.

use crate::common::{ok, s, svrf};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp("dataset", name)
}

fn args(out: &Path) -> Vec<String> {
    ["dataset", "--cars", "60", "--held-out", "2", "--views", "12", "--out", s(out)].map(String::from).to_vec()
}

/// Every file under `dir` (but the lock) with its bytes, by relative path.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n != ".svrf.lock") {
                out.insert(p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn finished_cars(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .map(|r| r.flatten().filter(|e| e.path().join(scene::dataset::resume::MARKER).is_file()).count())
        .unwrap_or(0)
}

#[test]
fn a_dataset_killed_midway_resumes_without_redoing_finished_cars() {
    let d = tmp("kill");
    let straight = d.join("a");
    ok(&svrf(&args(&straight).iter().map(String::as_str).collect::<Vec<_>>()));
    let killed = d.join("b");
    let mut child = Command::new(env!("CARGO_BIN_EXE_svrf")).args(args(&killed)).spawn().unwrap();
    let t0 = std::time::Instant::now();
    while finished_cars(&killed) < 5 {
        assert!(t0.elapsed().as_secs() < 120, "no car finished in 2 minutes");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(!killed.join("split.json").is_file(), "the run was killed before it finished");
    let kept = finished_cars(&killed);
    assert!(kept < 60, "every car was finished before the kill");
    let text = ok(&svrf(&args(&killed).iter().map(String::as_str).collect::<Vec<_>>()));
    assert!(text.contains(&format!("kept {kept} cars")), "{text}");
    let (a, b) = (files(&straight), files(&killed));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>(), "the resumed folder has other files");
    for (path, bytes) in &a {
        assert!(b[path] == *bytes, "{} differs from the uninterrupted run's", path.display());
    }
    // Other settings are not the finished cars': a rerun with more views renders every car again.
    let more = ["dataset", "--cars", "60", "--held-out", "2", "--views", "13", "--out", s(&killed)];
    let text = ok(&svrf(&more));
    assert!(!text.contains("kept"), "{text}");
    std::fs::remove_dir_all(&d).unwrap();
}

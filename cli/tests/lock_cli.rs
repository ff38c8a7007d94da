//! One writer per output folder: a second run into a folder that a live
//! run is writing gets an error naming that run's pid, and after the first
//! is killed with SIGKILL its stale lock is taken over.

use crate::common::{fails, ok, s, svrf, tmp};
use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn a_second_run_into_a_busy_folder_is_refused_and_a_killed_runs_lock_is_taken_over() {
    let d = tmp("lock", "busy");
    let out = d.join("cars");
    let lock = out.join(svrf::lock::LOCK_FILE);
    let mut first = Command::new(env!("CARGO_BIN_EXE_svrf"))
        .args(["dataset", "--cars", "200", "--views", "6", "--threads", "1", "--out", s(&out)])
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("run svrf");
    let t0 = Instant::now();
    while !lock.is_file() {
        assert!(t0.elapsed() < Duration::from_secs(30), "the first run never took the folder");
        std::thread::sleep(Duration::from_millis(20));
    }
    let second = svrf(&["dataset", "--cars", "1", "--views", "1", "--out", s(&out)]);
    fails(&second, &format!("another svrf run (pid {}) is writing into this folder", first.id()));
    assert!(first.try_wait().unwrap().is_none(), "the refused run must leave the first one alone");
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(lock.is_file(), "SIGKILL leaves the lock behind");
    ok(&svrf(&["dataset", "--cars", "1", "--views", "1", "--out", s(&out)]));
    assert!(!lock.exists(), "a finished run releases the folder");
    assert!(out.join("split.json").is_file());
    std::fs::remove_dir_all(&d).unwrap();
}

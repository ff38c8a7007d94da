//! One writer per output folder: a run holds `OUT/.svrf.lock` (its pid) while
//! it writes into `OUT`, so that two runs given the same `--out` cannot
//! interleave their files. A lock whose process is gone (killed with
//! `kill -9`, the machine restarted) is stale and is taken over, so that a
//! killed run can always be resumed.

use crate::error::{ExperimentError, Result};
use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The lock file's name inside the folder.
pub const LOCK_FILE: &str = ".svrf.lock";

/// A held lock on an output folder; dropping it releases the folder, and
/// removes the folder again if the lock created it and the run wrote
/// nothing (a run refused for its arguments leaves nothing behind).
#[derive(Debug)]
pub struct OutLock {
    path: PathBuf,
    created: Option<PathBuf>,
}

impl OutLock {
    /// Takes the folder `dir` (created if missing) for this process, or
    /// fails naming the live run that holds it.
    pub fn acquire(dir: &Path) -> Result<OutLock> {
        let file_err = |msg: String| ExperimentError::File { path: dir.into(), msg };
        let created = (!dir.exists()).then(|| dir.to_path_buf());
        std::fs::create_dir_all(dir).map_err(|e| file_err(e.to_string()))?;
        let path = dir.join(LOCK_FILE);
        // Two tries: the second after removing a stale lock. Creating with
        // create_new is atomic, so of two runs racing for a stale lock one wins.
        for _ in 0..2 {
            match OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    let _ = writeln!(f, "{}", std::process::id());
                    return Ok(OutLock { path, created });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => match holder(&path) {
                    Some(pid) if pid != std::process::id() && alive(pid) => {
                        return Err(file_err(format!(
                            "another svrf run (pid {pid}) is writing into this folder; wait for it, stop it, \
                             or choose another --out (its lock: {})",
                            path.display()
                        )));
                    }
                    // Dead, unreadable or our own: stale.
                    _ => {
                        let _ = std::fs::remove_file(&path);
                    }
                },
                Err(e) => return Err(file_err(format!("cannot create {}: {e}", path.display()))),
            }
        }
        Err(file_err(format!("{}: could not take the lock (another run took it first)", path.display())))
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        // Only our own lock: a run that took over a lock it thought stale must not lose it.
        if holder(&self.path) == Some(std::process::id()) {
            let _ = std::fs::remove_file(&self.path);
        }
        if let Some(dir) = &self.created {
            // Fails, as it should, unless the folder is empty.
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// The pid written in the lock file, if it holds one.
fn holder(path: &Path) -> Option<u32> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

/// Whether process `pid` exists (a zombie counts as alive until reaped).
fn alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
        // Signal 0 checks existence only; EPERM means it exists under another user.
        // SAFETY: kill with signal 0 sends nothing.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    fn folder(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("svrf-lock-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// A pid that was real and is gone: a child that exited and was reaped.
    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().expect("spawn true");
        let pid = child.id();
        child.wait().unwrap();
        pid
    }

    #[test]
    fn a_live_holder_is_named_and_a_released_folder_is_free_again() {
        let d = folder("live");
        let lock = OutLock::acquire(&d).unwrap();
        assert!(d.join(LOCK_FILE).is_file());
        // Another live process holds it: this test's parent, pid 1's child chain is always alive.
        let parent = std::os::unix::process::parent_id();
        std::fs::write(d.join(LOCK_FILE), format!("{parent}\n")).unwrap();
        let e = OutLock::acquire(&d).unwrap_err().to_string();
        assert!(e.contains(&format!("pid {parent}")) && e.contains(&d.display().to_string()), "{e}");
        // Our guard no longer owns the file: dropping it leaves the other run's lock.
        drop(lock);
        assert!(d.join(LOCK_FILE).is_file());
        std::fs::remove_file(d.join(LOCK_FILE)).unwrap();
        std::fs::write(d.join("result.txt"), "kept").unwrap();
        let again = OutLock::acquire(&d).unwrap();
        drop(again);
        assert!(!d.join(LOCK_FILE).exists() && d.join("result.txt").is_file(), "released on drop, results kept");
        std::fs::remove_dir_all(&d).unwrap();
        // A folder the lock made and the run left empty goes with the lock.
        drop(OutLock::acquire(&d).unwrap());
        assert!(!d.exists(), "an empty folder the lock created is removed");
    }

    #[test]
    fn a_dead_or_garbled_holder_is_stale_and_taken_over() {
        let d = folder("stale");
        std::fs::create_dir_all(&d).unwrap();
        for stale in [format!("{}\n", dead_pid()), "not a pid".to_string(), String::new()] {
            std::fs::write(d.join(LOCK_FILE), &stale).unwrap();
            let lock = OutLock::acquire(&d).unwrap_or_else(|e| panic!("{stale:?}: {e}"));
            assert_eq!(holder(&d.join(LOCK_FILE)), Some(std::process::id()));
            drop(lock);
        }
        std::fs::remove_dir_all(&d).unwrap();
    }
}

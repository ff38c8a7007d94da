//! The one run loop that drives every training in svrf — the pixel fit, the
//! adversarial fit, the experiment's runs and the sweep's points: steps up
//! to a total, a progress callback, a loss CSV, a checkpoint every N steps
//! (and at the end), resuming with the CSV cut back to the checkpoint's
//! step, the run's wall time kept across resumes, and a `done` marker.
//! A non-finite loss stops the run inside the trainer's step, before the
//! update, so the last checkpoint stays good.

use std::path::{Path, PathBuf};
use std::time::Instant;

/// Something the loop can step: a trainer with its data.
pub trait Steps {
    /// What one step reports.
    type Stats;
    /// Steps done so far (restored on resume).
    fn done(&self) -> u64;
    /// One training step.
    fn step(&mut self) -> Result<Self::Stats, BoxError>;
    /// Writes a checkpoint into `dir`.
    fn save(&self, dir: &Path) -> Result<(), BoxError>;
    /// The loss CSV's header, without the newline; its first column is `step`.
    fn csv_header(&self) -> &'static str;
    /// The CSV cells after the step number.
    fn csv_cells(&self, stats: &Self::Stats) -> String;
    /// A short status line for the progress display.
    fn message(&self, stats: &Self::Stats) -> String;
}

/// Any step's error.
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("step {step}: {source}")]
    Step { step: u64, source: BoxError },
    #[error("{path}: {source}")]
    Write { path: PathBuf, source: BoxError },
}

/// Where a run keeps its files and how often it checkpoints.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The run's folder (None: nothing is written, e.g. a sweep point).
    pub dir: Option<PathBuf>,
    /// Total steps.
    pub steps: u64,
    /// Steps between checkpoints (also written at the last step).
    pub checkpoint_every: u64,
    /// Write `done` when the run completes, and skip a completed run.
    pub mark_done: bool,
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct RunSummary<S> {
    /// The last step's stats (None if no step ran).
    pub last: Option<S>,
    /// Steps run in this call.
    pub ran: u64,
    /// Wall time of this call, and of the whole run across resumes.
    pub seconds: f64,
    pub total_seconds: f64,
}

/// The loss CSV, kept in the run's folder.
pub const CSV: &str = "losses.csv";
const TIME: &str = "time.txt";
const DONE: &str = "done";

/// True when the run in `dir` completed.
pub fn finished(dir: &Path) -> bool {
    dir.join(DONE).is_file()
}

/// Seconds spent in the run in `dir` so far (0 for a new one).
pub fn elapsed_before(dir: &Path) -> f64 {
    std::fs::read_to_string(dir.join(TIME)).ok().and_then(|s| s.trim().parse().ok()).unwrap_or(0.0)
}

/// The CSV so far, cut back to `step` (rows after it were lost with the
/// process), or just the header for a new run or another run's file.
pub fn csv_upto(path: &Path, header: &str, step: u64) -> String {
    let mut out = format!("{header}\n");
    if let Ok(old) = std::fs::read_to_string(path) {
        if old.lines().next() == Some(header) {
            for l in old.lines().skip(1) {
                if l.split(',').next().and_then(|v| v.parse::<u64>().ok()).is_some_and(|s| s <= step) {
                    out += l;
                    out.push('\n');
                }
            }
        }
    }
    out
}

fn write(path: PathBuf, bytes: &[u8]) -> Result<(), RunError> {
    autodiff::io::atomic_write(&path, bytes).map_err(|e| RunError::Write { path, source: e.into() })
}

/// Runs `run` to `opts.steps`, calling `progress(done, total, message)`
/// after every step.
pub fn run<S: Steps>(
    run: &mut S,
    opts: &RunOptions,
    progress: &mut dyn FnMut(u64, u64, &str),
) -> Result<RunSummary<S::Stats>, RunError> {
    let dir = opts.dir.as_deref();
    let before = dir.map_or(0.0, elapsed_before);
    let t0 = Instant::now();
    let (start, mut last) = (run.done(), None);
    if dir.is_some_and(|d| opts.mark_done && finished(d)) {
        return Ok(RunSummary { last, ran: 0, seconds: 0.0, total_seconds: before });
    }
    let mut csv = dir.map(|d| csv_upto(&d.join(CSV), run.csv_header(), start));
    progress(start, opts.steps, "");
    while run.done() < opts.steps {
        let stats = run.step().map_err(|source| RunError::Step { step: run.done(), source })?;
        let done = run.done();
        if let Some(csv) = &mut csv {
            csv.push_str(&format!("{done},{}\n", run.csv_cells(&stats)));
        }
        progress(done, opts.steps, &run.message(&stats));
        if let (Some(d), Some(csv)) = (dir, &csv) {
            if done.is_multiple_of(opts.checkpoint_every.max(1)) || done == opts.steps {
                write(d.join(CSV), csv.as_bytes())?;
                write(d.join(TIME), (before + t0.elapsed().as_secs_f64()).to_string().as_bytes())?;
                run.save(d).map_err(|source| RunError::Write { path: d.into(), source })?;
            }
        }
        last = Some(stats);
    }
    if let Some(d) = dir.filter(|_| opts.mark_done) {
        write(d.join(DONE), b"")?;
    }
    let seconds = t0.elapsed().as_secs_f64();
    Ok(RunSummary { last, ran: run.done() - start, seconds, total_seconds: before + seconds })
}

/// Where long work reports its progress (the CLI draws bars; tests stay silent).
pub trait Progress {
    /// A new phase of `total` steps begins.
    fn start(&mut self, _label: &str, _total: u64) {}
    /// `done` of the phase's steps are done.
    fn update(&mut self, _done: u64, _message: &str) {}
    /// The phase ended.
    fn finish(&mut self) {}
    /// A line worth telling the user.
    fn note(&mut self, _line: &str) {}
}

/// Progress that shows nothing.
pub struct Silent;

impl Progress for Silent {}

/// [`run`] as one phase of `progress`, labelled `label`.
pub fn run_with<S: Steps>(
    steps: &mut S,
    opts: &RunOptions,
    label: &str,
    progress: &mut dyn Progress,
) -> Result<RunSummary<S::Stats>, RunError> {
    progress.start(label, opts.steps);
    let r = run(steps, opts, &mut |done, _, msg| progress.update(done, msg));
    progress.finish();
    r
}

/// The pixel fit as a run: a trainer and its views.
pub struct PixelRun<'a, F: autodiff::Float = f32> {
    pub trainer: &'a mut crate::train::Trainer<F>,
    pub views: &'a [crate::views::TrainView],
}

/// A trainer that can write its checkpoint (f32 ones; the sweep's f64 fits are not kept).
pub trait Checkpoint {
    fn save_to(&self, dir: &Path) -> Result<(), BoxError>;
}

impl Checkpoint for crate::train::Trainer<f32> {
    fn save_to(&self, dir: &Path) -> Result<(), BoxError> {
        self.save(dir)?;
        Ok(())
    }
}

impl Checkpoint for crate::train::Trainer<f64> {
    fn save_to(&self, _dir: &Path) -> Result<(), BoxError> {
        Err("f64 fits are not checkpointed".into())
    }
}

impl<F: crate::precision::Precision> Steps for PixelRun<'_, F>
where
    crate::train::Trainer<F>: Checkpoint,
{
    type Stats = crate::train::StepStats;
    fn done(&self) -> u64 {
        self.trainer.step
    }
    fn step(&mut self) -> Result<Self::Stats, BoxError> {
        Ok(self.trainer.step(self.views)?)
    }
    fn save(&self, dir: &Path) -> Result<(), BoxError> {
        self.trainer.save_to(dir)
    }
    fn csv_header(&self) -> &'static str {
        "step,pixel_loss"
    }
    fn csv_cells(&self, s: &Self::Stats) -> String {
        s.loss.to_string()
    }
    fn message(&self, s: &Self::Stats) -> String {
        format!("loss {:.5} PSNR {:.2} dB", s.loss, s.psnr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts to a total; fails at `fail_at`.
    struct Counter {
        n: u64,
        fail_at: Option<u64>,
        saves: std::cell::Cell<u32>,
    }

    impl Steps for Counter {
        type Stats = u64;
        fn done(&self) -> u64 {
            self.n
        }
        fn step(&mut self) -> Result<u64, BoxError> {
            if Some(self.n) == self.fail_at {
                return Err("non-finite loss".into());
            }
            self.n += 1;
            Ok(self.n * 10)
        }
        fn save(&self, _: &Path) -> Result<(), BoxError> {
            self.saves.set(self.saves.get() + 1);
            Ok(())
        }
        fn csv_header(&self) -> &'static str {
            "step,value"
        }
        fn csv_cells(&self, s: &u64) -> String {
            s.to_string()
        }
        fn message(&self, s: &u64) -> String {
            s.to_string()
        }
    }

    #[test]
    fn checkpoints_resumes_cuts_the_csv_and_marks_done() {
        let dir = std::env::temp_dir().join(format!("svrf-run-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let opts = RunOptions { dir: Some(dir.clone()), steps: 7, checkpoint_every: 3, mark_done: true };
        let mut c = Counter { n: 0, fail_at: Some(5), saves: 0.into() };
        let e = run(&mut c, &opts, &mut |_, _, _| {}).unwrap_err().to_string();
        assert!(e.starts_with("step 5: non-finite"), "{e}");
        assert_eq!(c.saves.get(), 1, "one checkpoint, at step 3");
        assert!(!finished(&dir));
        // Resume from the checkpoint's step 3: rows 4 and 5 were lost with the "process".
        let mut c = Counter { n: 3, fail_at: None, saves: 0.into() };
        let mut seen = Vec::new();
        let s = run(&mut c, &opts, &mut |d, t, _| seen.push((d, t))).unwrap();
        assert_eq!((s.ran, s.last), (4, Some(70)));
        assert_eq!(seen.first(), Some(&(3, 7)));
        let csv = std::fs::read_to_string(dir.join(CSV)).unwrap();
        let steps: Vec<&str> = csv.lines().map(|l| l.split(',').next().unwrap()).collect();
        assert_eq!(steps, ["step", "1", "2", "3", "4", "5", "6", "7"]);
        assert!(finished(&dir) && c.saves.get() == 2, "at 6 and at the end");
        // A finished run does not step again.
        let mut c = Counter { n: 0, fail_at: Some(0), saves: 0.into() };
        assert_eq!(run(&mut c, &opts, &mut |_, _, _| {}).unwrap().ran, 0);
    }
}

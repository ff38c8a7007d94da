//! Progress bars (indicatif) for the libraries' long work. When stderr is
//! not a terminal (a log file, CI, `nohup`) the bar hides itself, and plain
//! lines take its place: one at every tenth of a phase and at least one
//! every 10 s, with the step, the message (the loss), the rate, the elapsed
//! time and an estimate of what is left.

use indicatif::{ProgressBar, ProgressStyle};

/// Seconds between plain progress lines at most.
const LINE_EVERY_S: f64 = 10.0;

/// A bar over `len` items called `unit`.
pub fn bar(len: u64, unit: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} {unit} ({{eta}} left) {{msg}}"
        ))
        .expect("valid template"),
    );
    b
}

/// The libraries' progress as bars, one per phase; notes go to stderr.
#[derive(Default)]
pub struct Bars {
    bar: Option<ProgressBar>,
    /// For plain lines (no terminal): the phase so far.
    phase: Option<Phase>,
}

/// A phase as plain lines report it.
struct Phase {
    label: String,
    total: u64,
    start: std::time::Instant,
    /// Steps already done when this process first reported (a resumed run).
    first: Option<u64>,
    last_tenth: u64,
    /// When the last line was printed.
    last_line: std::time::Instant,
}

impl nerf::run::Progress for Bars {
    fn start(&mut self, label: &str, total: u64) {
        let b = bar(total, "steps");
        b.set_prefix(label.to_string());
        self.phase = b.is_hidden().then(|| Phase {
            label: label.to_string(),
            total,
            start: std::time::Instant::now(),
            first: None,
            last_tenth: 0,
            last_line: std::time::Instant::now(),
        });
        self.bar = Some(b);
    }
    fn update(&mut self, done: u64, message: &str) {
        if let Some(b) = &self.bar {
            b.set_position(done);
            b.set_message(message.to_string());
        }
        if let Some(p) = &mut self.phase {
            let first = *p.first.get_or_insert(done);
            let tenth = (done * 10).checked_div(p.total).unwrap_or(10);
            if tenth > p.last_tenth || p.last_line.elapsed().as_secs_f64() >= LINE_EVERY_S {
                p.last_tenth = p.last_tenth.max(tenth);
                p.last_line = std::time::Instant::now();
                let secs = p.start.elapsed().as_secs_f64();
                // The rate of this process's steps (a resumed run's earlier steps took no time here).
                let rate = (done - first) as f64 / secs.max(1e-9);
                let left = p.total.saturating_sub(done) as f64 / rate;
                let pct = (done * 100).checked_div(p.total).unwrap_or(100);
                if done == first {
                    // Nothing done by this process yet (a resumed run): no rate to tell.
                    eprintln!("{}: {done}/{} ({pct} %), resumed — {message}", p.label, p.total);
                } else {
                    eprintln!(
                        "{}: {done}/{} ({pct} %), {rate:.2}/s, {secs:.0} s, ~{left:.0} s left — {message}",
                        p.label, p.total
                    );
                }
            }
        }
    }
    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        self.phase = None;
    }
    fn note(&mut self, line: &str) {
        match &self.bar {
            // A hidden bar (stderr not a terminal) would swallow the line.
            Some(b) if !b.is_hidden() => b.println(line),
            _ => eprintln!("{line}"),
        }
    }
}

//! Progress bars (indicatif) for the libraries' long work, hidden when
//! stderr is not a terminal.

use indicatif::{ProgressBar, ProgressStyle};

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
}

impl nerf::run::Progress for Bars {
    fn start(&mut self, label: &str, total: u64) {
        let b = bar(total, "steps");
        b.set_prefix(label.to_string());
        self.bar = Some(b);
    }
    fn update(&mut self, done: u64, message: &str) {
        if let Some(b) = &self.bar {
            b.set_position(done);
            b.set_message(message.to_string());
        }
    }
    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
    fn note(&mut self, line: &str) {
        match &self.bar {
            // A hidden bar (stderr not a terminal) would swallow the line.
            Some(b) if !b.is_hidden() => b.println(line),
            _ => eprintln!("{line}"),
        }
    }
}

//! Progress on stderr for long runs: an indicatif bar with ETA on a terminal, and a plain line
//! every 15 s otherwise (CI logs, pipes), so a long job never looks hung.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

pub struct Progress {
    bar: indicatif::ProgressBar,
    plain: bool,
    last: Instant,
    start: Instant,
    total: Option<u64>,
    label: String,
}

impl Progress {
    /// `total`: steps when known (a bar with ETA), else a spinner with messages.
    pub fn new(enabled: bool, total: Option<u64>, label: &str) -> Self {
        let term = std::io::stderr().is_terminal();
        let bar = if !enabled || !term {
            indicatif::ProgressBar::hidden()
        } else if let Some(n) = total {
            let b = indicatif::ProgressBar::new(n);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40}] {pos}/{len} steps, {per_sec}, ETA {eta} {msg}",
                )
                .unwrap()
                .progress_chars("=> "),
            );
            b
        } else {
            indicatif::ProgressBar::new_spinner()
        };
        Progress {
            bar,
            plain: enabled && !term,
            last: Instant::now(),
            start: Instant::now(),
            total,
            label: label.to_string(),
        }
    }

    pub fn update(&mut self, done: u64, msg: &str) {
        self.bar.set_position(done);
        self.bar.set_message(msg.to_string());
        if self.plain && self.last.elapsed() > Duration::from_secs(15) {
            self.last = Instant::now();
            let el = self.start.elapsed().as_secs_f64();
            match self.total {
                Some(n) if done > 0 => eprintln!(
                    "{}: {done}/{n} steps, {el:.0} s, ETA {:.0} s {msg}",
                    self.label,
                    el * (n - done) as f64 / done as f64
                ),
                _ => eprintln!("{}: {done} steps, {el:.0} s {msg}", self.label),
            }
        }
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

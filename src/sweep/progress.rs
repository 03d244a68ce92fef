//! Progress: an indicatif bar on a terminal, plain periodic lines otherwise. Runs are counted
//! by [`crate::outcome::OutcomeClass`] ([`OutcomeCounts`]): successes by name (`471 lifted`), task failures as scientific "other
//! outcomes", software failures (`error`, `panicked`) as "errors" — e.g.
//! `684/684 runs (100%), 471 lifted, 213 other outcomes, 0 errors`; outputs that could not be
//! written are counted too (`, 3 outputs not written`).

use crate::outcome::{Outcome, OutcomeCounts};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Seconds between plain progress lines.
pub const PLAIN_INTERVAL_S: u64 = 10;

const N_OUTCOMES: usize = Outcome::ALL.len();

pub struct Progress {
    bar: Option<ProgressBar>,
    plain: bool,
    label: String,
    total: usize,
    /// Runs finished before this invocation (resume).
    already: usize,
    done: AtomicUsize,
    /// Runs of this invocation, indexed by `Outcome as usize`.
    counts: [AtomicUsize; N_OUTCOMES],
    /// Outputs (traces, parts, tables) that could not be written.
    not_written: AtomicUsize,
    start: Instant,
    last: Mutex<Instant>,
}

impl Progress {
    /// `enabled = false`: silent. `already` runs were done before (resume).
    pub fn new(enabled: bool, label: &str, total: usize, already: usize) -> Progress {
        let tty = std::io::stderr().is_terminal();
        let bar = (enabled && tty).then(|| {
            let b = ProgressBar::new(total as u64);
            b.set_style(
                ProgressStyle::with_template(
                    "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} runs ({eta} left) {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b.set_prefix(label.to_string());
            b.set_position(already as u64);
            b
        });
        Progress {
            bar,
            plain: enabled && !tty,
            label: label.to_string(),
            total,
            already,
            done: AtomicUsize::new(already),
            counts: std::array::from_fn(|_| AtomicUsize::new(0)),
            not_written: AtomicUsize::new(0),
            start: Instant::now(),
            last: Mutex::new(Instant::now()),
        }
    }

    /// One run finished with this outcome.
    pub fn tick(&self, outcome: Outcome) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        self.counts[outcome.index()].fetch_add(1, Ordering::Relaxed);
        if let Some(b) = &self.bar {
            b.inc(1);
            b.set_message(self.counts_text());
        } else if self.plain {
            let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
            if last.elapsed() >= Duration::from_secs(PLAIN_INTERVAL_S) {
                *last = Instant::now();
                self.line(done);
            }
        }
    }

    /// The runs of this invocation so far, by outcome.
    pub fn counts(&self) -> OutcomeCounts {
        OutcomeCounts(std::array::from_fn(|i| {
            self.counts[i].load(Ordering::Relaxed)
        }))
    }

    /// An output could not be written (shown at once).
    pub fn not_written(&self) {
        self.not_written.fetch_add(1, Ordering::Relaxed);
        if let Some(b) = &self.bar {
            b.set_message(self.counts_text());
        } else if self.plain {
            self.line(self.done.load(Ordering::Relaxed));
        }
    }

    /// `4 lifted, 0 other outcomes, 0 errors` and, when some were, `, 2 outputs not written`.
    fn counts_text(&self) -> String {
        let n = self.not_written.load(Ordering::Relaxed);
        let mut s = self.counts().to_string();
        if n > 0 {
            s += &format!(", {n} output{} not written", if n == 1 { "" } else { "s" });
        }
        s
    }

    fn line(&self, done: usize) {
        let el = self.start.elapsed().as_secs();
        let before = if self.already > 0 {
            format!(" ({} finished before)", self.already)
        } else {
            String::new()
        };
        eprintln!(
            "{}: {done}/{} runs ({:.0}%){before}, {}, {}m{:02}s elapsed",
            self.label,
            self.total,
            100.0 * done as f64 / self.total.max(1) as f64,
            self.counts_text(),
            el / 60,
            el % 60
        );
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        } else if self.plain {
            self.line(self.done.load(Ordering::Relaxed));
        }
    }
}

//! Progress: an indicatif bar on a terminal, plain periodic lines otherwise.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Seconds between plain progress lines.
pub const PLAIN_INTERVAL_S: u64 = 10;

pub struct Progress {
    bar: Option<ProgressBar>,
    plain: bool,
    label: String,
    total: usize,
    done: AtomicUsize,
    failed: AtomicUsize,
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
            done: AtomicUsize::new(already),
            failed: AtomicUsize::new(0),
            start: Instant::now(),
            last: Mutex::new(Instant::now()),
        }
    }

    /// One run finished.
    pub fn tick(&self, failed: bool) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let nf = self.failed.fetch_add(failed as usize, Ordering::Relaxed) + failed as usize;
        if let Some(b) = &self.bar {
            b.inc(1);
            if failed {
                b.set_message(format!("{nf} failed"));
            }
        } else if self.plain {
            let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
            if last.elapsed() >= Duration::from_secs(PLAIN_INTERVAL_S) {
                *last = Instant::now();
                self.line(done, nf);
            }
        }
    }

    fn line(&self, done: usize, failed: usize) {
        let el = self.start.elapsed().as_secs();
        eprintln!(
            "{}: {done}/{} runs ({:.0}%), {failed} failed, {}m{:02}s elapsed",
            self.label,
            self.total,
            100.0 * done as f64 / self.total.max(1) as f64,
            el / 60,
            el % 60
        );
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        } else if self.plain {
            self.line(
                self.done.load(Ordering::Relaxed),
                self.failed.load(Ordering::Relaxed),
            );
        }
    }
}

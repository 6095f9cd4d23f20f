//! Progress reporting for long work: an indicatif bar when stderr is a terminal, otherwise a
//! plain line at most every few seconds (so logs of batch jobs stay short and readable).

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// Shortest interval between two plain progress lines.
const PLAIN_INTERVAL: Duration = Duration::from_secs(10);

/// A thread-safe progress counter over `total` units of work.
pub struct Progress {
    label: String,
    total: u64,
    done: AtomicU64,
    start: Instant,
    bar: Option<ProgressBar>,
    last_line: Mutex<Instant>,
}

impl Progress {
    /// Starts reporting on `total` units named by `label`.
    pub fn new(label: &str, total: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total);
            let style = ProgressStyle::with_template(
                "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} (eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar.set_message(label.to_string());
            bar
        });
        let start = Instant::now();
        Progress {
            label: label.to_string(),
            total,
            done: AtomicU64::new(0),
            start,
            bar,
            last_line: Mutex::new(start),
        }
    }

    /// Records `n` more units done.
    pub fn advance(&self, n: u64) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        if let Some(bar) = &self.bar {
            bar.set_position(done);
            return;
        }
        let now = Instant::now();
        let Ok(mut last) = self.last_line.lock() else {
            return;
        };
        if now.duration_since(*last) >= PLAIN_INTERVAL && done < self.total {
            *last = now;
            eprintln!(
                "{}: {done}/{} ({:.0}%), {:.0} s elapsed",
                self.label,
                self.total,
                100.0 * done as f64 / self.total.max(1) as f64,
                now.duration_since(self.start).as_secs_f64()
            );
        }
    }

    /// Ends the report with a closing line.
    pub fn finish(&self) {
        let elapsed = self.start.elapsed().as_secs_f64();
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        eprintln!(
            "{}: {}/{} done in {elapsed:.1} s",
            self.label,
            self.done.load(Ordering::Relaxed),
            self.total
        );
    }
}

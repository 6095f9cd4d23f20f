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
    /// Tasks of the run, and how many have finished.
    tasks_total: u64,
    tasks_done: AtomicU64,
    /// Collisions of the finished tasks (for the rate).
    collisions: AtomicU64,
}

impl Progress {
    /// Starts reporting on `total` units named by `label`.
    pub fn new(label: &str, total: u64) -> Self {
        Self::with_tasks(label, total, 0)
    }

    /// Starts reporting on `total` units of `tasks` tasks: the report also shows tasks done
    /// and the collision rate of the finished ones.
    pub fn with_tasks(label: &str, total: u64, tasks: u64) -> Self {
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
            tasks_total: tasks,
            tasks_done: AtomicU64::new(0),
            collisions: AtomicU64::new(0),
        }
    }

    /// Records a finished task and its collisions.
    pub fn task_finished(&self, collisions: u64) {
        self.tasks_done.fetch_add(1, Ordering::Relaxed);
        self.collisions.fetch_add(collisions, Ordering::Relaxed);
        if let Some(bar) = &self.bar {
            bar.set_message(self.task_text());
        }
    }

    /// `label: tasks 3/40, 1.2e6 collisions/s`.
    fn task_text(&self) -> String {
        if self.tasks_total == 0 {
            return self.label.clone();
        }
        let elapsed = self.start.elapsed().as_secs_f64();
        let collisions = self.collisions.load(Ordering::Relaxed);
        let rate = if collisions > 0 && elapsed > 0.0 {
            format!("{:.3e} collisions/s", collisions as f64 / elapsed)
        } else {
            "collisions/s after the first task".to_string()
        };
        format!(
            "{}: tasks {}/{}, {rate}",
            self.label,
            self.tasks_done.load(Ordering::Relaxed),
            self.tasks_total
        )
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
            let elapsed = now.duration_since(self.start).as_secs_f64();
            let eta = if done > 0 {
                format!(
                    ", eta {:.0} s",
                    elapsed * (self.total - done) as f64 / done as f64
                )
            } else {
                String::new()
            };
            eprintln!(
                "{} ({done}/{} units, {:.0}%), {elapsed:.0} s elapsed{eta}",
                self.task_text(),
                self.total,
                100.0 * done as f64 / self.total.max(1) as f64,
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
            "{} ({}/{} units) done in {elapsed:.1} s",
            self.task_text(),
            self.done.load(Ordering::Relaxed),
            self.total
        );
    }
}

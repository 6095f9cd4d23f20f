//! Real CPU time, as the summaries' `cpu_seconds` report it (never wall time, which is
//! `wall_seconds`): an MD trajectory runs on one thread and is charged that thread's CPU time
//! ([`thread_cpu_seconds`]); a DSMC alpha runs its particle blocks on every thread and is charged
//! the process's CPU time over its run ([`process_cpu_seconds`]).

/// CPU seconds (user + system) consumed so far by the calling thread, from
/// `clock_gettime(CLOCK_THREAD_CPUTIME_ID)` (POSIX); `None` if the clock is not available.
pub fn thread_cpu_seconds() -> Option<f64> {
    clock_seconds(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// CPU seconds (user + system) consumed so far by the whole process, all threads, from
/// `clock_gettime(CLOCK_PROCESS_CPUTIME_ID)` (POSIX); `None` if the clock is not available.
pub fn process_cpu_seconds() -> Option<f64> {
    clock_seconds(libc::CLOCK_PROCESS_CPUTIME_ID)
}

fn clock_seconds(clock: libc::clockid_t) -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; clock_gettime writes only into it.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    (rc == 0).then(|| ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    /// Sleeping costs wall time but no CPU time; spinning costs both, about equally, on the
    /// spinning thread. (Regression: the MD summary's `cpu_seconds` summed wall time.)
    #[test]
    fn thread_cpu_time_counts_work_not_waiting() {
        let before = thread_cpu_seconds().expect("thread clock");
        std::thread::sleep(Duration::from_millis(300));
        let slept = thread_cpu_seconds().expect("thread clock") - before;
        assert!(slept < 0.1, "sleeping 0.3 s cost {slept} s of CPU");
        let wall = Instant::now();
        let start = thread_cpu_seconds().expect("thread clock");
        let mut x = 0u64;
        while wall.elapsed() < Duration::from_millis(200) {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
        }
        std::hint::black_box(x);
        let spun = thread_cpu_seconds().expect("thread clock") - start;
        // On a loaded machine the thread may be descheduled: CPU <= wall, and > 0.
        assert!(
            spun > 0.0 && spun <= wall.elapsed().as_secs_f64() + 0.01,
            "{spun}"
        );
        // Another thread's work is not this thread's CPU time, but it is the process's.
        let (t0, p0) = (
            thread_cpu_seconds().unwrap(),
            process_cpu_seconds().unwrap(),
        );
        let worker = std::thread::spawn(|| {
            let start = thread_cpu_seconds().unwrap();
            let mut y = 1u64;
            while thread_cpu_seconds().unwrap() - start < 0.15 {
                y = y.wrapping_mul(3).wrapping_add(7);
            }
            std::hint::black_box(y);
        });
        worker.join().unwrap();
        let (t1, p1) = (
            thread_cpu_seconds().unwrap(),
            process_cpu_seconds().unwrap(),
        );
        assert!(
            t1 - t0 < 0.05,
            "the waiting thread was charged {} s",
            t1 - t0
        );
        assert!(p1 - p0 >= 0.15, "the process was charged {} s", p1 - p0);
    }
}

//! The wall-clock mode's timer: absolute deadlines on CLOCK_MONOTONIC
//! (`clock_nanosleep` with `TIMER_ABSTIME`: a late wake-up does not push
//! the later deadlines back), real-time priority where permitted, and a
//! lateness histogram.

use std::time::Duration;

/// The lateness histogram's bucket upper edges \[µs\]; a last bucket holds
/// the rest.
pub const LATENESS_EDGES_US: [u64; 8] = [10, 20, 50, 100, 200, 500, 1000, 10_000];

/// How late the timer woke, counted per bucket.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct Lateness {
    /// Bucket upper edges \[µs\] (a wake-up `late` falls in the first bucket
    /// with `late <= edge`; the last count is the rest).
    pub edges_us: Vec<u64>,
    /// Wake-ups per bucket (`edges_us.len() + 1` counts).
    pub counts: Vec<u64>,
    /// The latest wake-up \[µs\].
    pub max_us: u64,
    /// All wake-ups.
    pub wakeups: u64,
}

impl Lateness {
    /// An empty histogram on [`LATENESS_EDGES_US`].
    pub fn new() -> Self {
        Self {
            edges_us: LATENESS_EDGES_US.to_vec(),
            counts: vec![0; LATENESS_EDGES_US.len() + 1],
            max_us: 0,
            wakeups: 0,
        }
    }

    /// Counts a wake-up `late` after its deadline.
    pub fn record(&mut self, late: Duration) {
        let us = u64::try_from(late.as_micros()).unwrap_or(u64::MAX);
        let k = self
            .edges_us
            .iter()
            .position(|&e| us <= e)
            .unwrap_or(self.edges_us.len());
        self.counts[k] += 1;
        self.max_us = self.max_us.max(us);
        self.wakeups += 1;
    }
}

/// A periodic timer on absolute deadlines.
#[derive(Debug)]
pub struct Periodic {
    period: Duration,
    next: Duration,
}

/// Now on CLOCK_MONOTONIC.
#[cfg(unix)]
fn now() -> Duration {
    use nix::time::{ClockId, clock_gettime};
    clock_gettime(ClockId::CLOCK_MONOTONIC).map_or(Duration::ZERO, Duration::from)
}

impl Periodic {
    /// A timer whose first deadline is now.
    pub fn new(period: Duration) -> Self {
        Self {
            period,
            next: now(),
        }
    }

    /// Sleeps until the next deadline and returns how late it woke; the
    /// deadline after is one period later (absolute: lateness does not
    /// accumulate).
    pub fn wait(&mut self) -> Duration {
        sleep_until(self.next);
        let late = now().saturating_sub(self.next);
        self.next += self.period;
        late
    }

    /// Whether the next deadline has passed already (the period overran).
    pub fn overran(&self) -> bool {
        now() > self.next
    }
}

#[cfg(unix)]
fn sleep_until(deadline: Duration) {
    use nix::sys::time::TimeSpec;
    use nix::time::{ClockId, ClockNanosleepFlags, clock_nanosleep};
    let t = TimeSpec::from_duration(deadline);
    // EINTR: sleep again to the same absolute deadline.
    while let Err(nix::errno::Errno::EINTR) = clock_nanosleep(
        ClockId::CLOCK_MONOTONIC,
        ClockNanosleepFlags::TIMER_ABSTIME,
        &t,
    ) {}
}

/// Asks for SCHED_FIFO at `priority` (1..=99) for the calling thread;
/// `Err` with the reason when not permitted (no CAP_SYS_NICE, a container,
/// an RLIMIT_RTPRIO of 0).
///
/// # Errors
/// The operating system's refusal, as text for a warning.
#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
pub fn request_fifo(priority: i32) -> Result<(), String> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: `param` is a valid, initialised sched_param that outlives
    // the call; pid 0 is the calling thread; the call reads nothing else.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(format!(
            "SCHED_FIFO priority {priority} not permitted ({}): running at normal priority",
            std::io::Error::last_os_error()
        ))
    }
}

/// Real-time priority is only asked for on Linux.
///
/// # Errors
/// Always: not supported here.
#[cfg(not(target_os = "linux"))]
pub fn request_fifo(priority: i32) -> Result<(), String> {
    Err(format!(
        "SCHED_FIFO priority {priority} is only asked for on Linux: running at normal priority"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_buckets_by_upper_edge() {
        let mut h = Lateness::new();
        for us in [0, 10, 11, 20, 999, 1000, 1001, 20_000] {
            h.record(Duration::from_micros(us));
        }
        // ≤10: 0, 10; ≤20: 11, 20; ≤1000: 999, 1000; ≤10000: 1001; rest: 20000.
        assert_eq!(h.counts, vec![2, 2, 0, 0, 0, 0, 2, 1, 1]);
        assert_eq!(h.max_us, 20_000);
        assert_eq!(h.wakeups, 8);
    }

    #[test]
    fn absolute_deadlines_do_not_drift() {
        // 20 deadlines 2 ms apart, the first at creation: the 20th wake-up
        // is at least 19 × 2 ms after it, and each reports its lateness
        // from its own deadline (no upper bound asserted: a shared machine).
        let start = now();
        let mut timer = Periodic::new(Duration::from_millis(2));
        for k in 0..20u32 {
            let late = timer.wait();
            let deadline = start + Duration::from_millis(2) * k;
            assert!(now() >= deadline, "woke before deadline {k}");
            assert!(late <= now() - deadline + Duration::from_millis(1));
        }
        assert!(
            now() - start >= Duration::from_millis(38),
            "{:?}",
            now() - start
        );
    }
}

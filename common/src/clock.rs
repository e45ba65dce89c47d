//! The one clock of a host: CLOCK_MONOTONIC in nanoseconds, readable in every process.
//!
//! `std::time::Instant` cannot be compared across processes, so every timestamp that goes
//! into a sample comes from [`now_ns`]. Sleeping always targets an absolute instant
//! ([`sleep_until_ns`], `TIMER_ABSTIME`), never "the rest of the period", so that lateness
//! of one tick does not shift the next ones (`docs/timing.md`, "The clock").

/// Nanoseconds per second.
pub const NS_PER_S: u64 = 1_000_000_000;

fn read(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock ids used here exist on Linux.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime({clock}) failed");
    ts.tv_sec as u64 * NS_PER_S + ts.tv_nsec as u64
}

/// Current CLOCK_MONOTONIC time, ns since an arbitrary host-wide origin (boot).
pub fn now_ns() -> u64 {
    read(libc::CLOCK_MONOTONIC)
}

/// CPU time consumed by the calling thread, ns (CLOCK_THREAD_CPUTIME_ID).
///
/// Differences of two readings give the CPU cost of a piece of code without the time the
/// thread spent preempted.
pub fn thread_cpu_ns() -> u64 {
    read(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// Sleep until CLOCK_MONOTONIC reaches `t_ns` (absolute, ns); returns at once if it has.
///
/// Uses `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` and sleeps again after a signal
/// (EINTR), so a signal handler that only sets a flag does not cut the sleep short; the
/// caller checks its flag after the tick.
pub fn sleep_until_ns(t_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (t_ns / NS_PER_S) as libc::time_t,
        tv_nsec: (t_ns % NS_PER_S) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        match rc {
            0 => return,
            libc::EINTR => continue,
            other => panic!("clock_nanosleep failed with error {other}"),
        }
    }
}

/// Absolute tick deadlines t_k = t_0 + k·T on CLOCK_MONOTONIC.
///
/// Every deadline is computed from t_0 and k, never from the previous wake-up, so a late
/// tick does not delay the following ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ticker {
    t0_ns: u64,
    period_ns: u64,
}

impl Ticker {
    /// A ticker whose tick 0 is due at `t0_ns` (absolute, ns), with period `period_ns` (ns, > 0).
    pub fn new(t0_ns: u64, period_ns: u64) -> Self {
        assert!(period_ns > 0, "a ticker needs a positive period");
        Self { t0_ns, period_ns }
    }

    /// A ticker whose tick 0 is due `lead_ns` from now.
    pub fn starting_in(lead_ns: u64, period_ns: u64) -> Self {
        Self::new(now_ns() + lead_ns, period_ns)
    }

    /// Period T, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Due time of tick 0, ns.
    pub fn t0_ns(&self) -> u64 {
        self.t0_ns
    }

    /// Due time t_k = t_0 + k·T of tick `k`, ns.
    pub fn deadline_ns(&self, k: u64) -> u64 {
        self.t0_ns + k * self.period_ns
    }

    /// Sleep until tick `k` is due; returns the lateness of the wake-up, ns (now − t_k ≥ 0).
    pub fn wait_for(&self, k: u64) -> u64 {
        let due = self.deadline_ns(k);
        sleep_until_ns(due);
        now_ns().saturating_sub(due)
    }
}

/// The period of a scenario sampled at `ts_s` seconds, sped up `time_scale` times, in ns
/// (rounded to the nearest ns). `time_scale = 300` turns 0.3 s into 1 ms.
pub fn scaled_period_ns(ts_s: f64, time_scale: f64) -> u64 {
    (ts_s * NS_PER_S as f64 / time_scale).round() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_clock_advances() {
        let a = now_ns();
        let b = now_ns();
        assert!(b >= a);
        assert!(a > 0);
    }

    #[test]
    fn sleep_until_reaches_the_absolute_time() {
        let target = now_ns() + 2_000_000;
        sleep_until_ns(target);
        assert!(now_ns() >= target);
        // A past deadline returns at once.
        let t = now_ns();
        sleep_until_ns(t - 1_000_000);
        assert!(now_ns() - t < 1_000_000);
    }

    #[test]
    fn ticker_deadlines_do_not_drift() {
        let tk = Ticker::new(1_000, 300);
        assert_eq!(tk.deadline_ns(0), 1_000);
        assert_eq!(tk.deadline_ns(10_000), 1_000 + 3_000_000);
        let live = Ticker::starting_in(1_000_000, 1_000_000);
        for k in 0..5 {
            live.wait_for(k);
            assert!(now_ns() >= live.deadline_ns(k));
        }
    }

    #[test]
    fn scaled_period_of_the_paper_sampling() {
        assert_eq!(scaled_period_ns(0.3, 1.0), 300_000_000);
        assert_eq!(scaled_period_ns(0.3, 300.0), 1_000_000);
    }

    #[test]
    fn thread_cpu_time_counts_work_only() {
        let c0 = thread_cpu_ns();
        let mut x = 0u64;
        for i in 0..2_000_000u64 {
            x = x.wrapping_mul(31).wrapping_add(i);
        }
        std::hint::black_box(x);
        assert!(thread_cpu_ns() > c0);
    }
}

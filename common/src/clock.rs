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

/// Where a loop gets its time: the host's CLOCK_MONOTONIC ([`MonotonicClock`]) in the
/// processes, a [`ManualClock`] in tests. The plant and controller loops take one and never
/// read the time any other way, so that every tick can be replayed deterministically.
pub trait Clock {
    /// Current time, ns (CLOCK_MONOTONIC for the real clock).
    fn now_ns(&self) -> u64;
    /// Sleep until the clock reads `t_ns` (absolute, ns); returns at once if it has.
    fn sleep_until_ns(&self, t_ns: u64);
    /// Busy-wait until the clock reads `t_ns` (absolute, ns); no system call, one core busy.
    fn spin_until_ns(&self, t_ns: u64) {
        while self.now_ns() < t_ns {
            std::hint::spin_loop();
        }
    }
}

/// The host's CLOCK_MONOTONIC: [`now_ns`] and [`sleep_until_ns`].
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        now_ns()
    }
    fn sleep_until_ns(&self, t_ns: u64) {
        sleep_until_ns(t_ns);
    }
}

/// A clock that moves only when told to, for deterministic tests of the loops.
///
/// Clones share one time. A sleep jumps to its target (never back), plus the stall set
/// with [`ManualClock::stall_next_sleep`], which models a host that woke the process late.
#[derive(Debug, Clone, Default)]
pub struct ManualClock {
    now: std::rc::Rc<std::cell::Cell<u64>>,
    stall: std::rc::Rc<std::cell::Cell<u64>>,
}

impl ManualClock {
    /// A clock that reads `t_ns`.
    pub fn new(t_ns: u64) -> Self {
        let c = Self::default();
        c.now.set(t_ns);
        c
    }
    /// Set the time to `t_ns` if that is later than now (time never goes back).
    pub fn advance_to(&self, t_ns: u64) {
        self.now.set(self.now.get().max(t_ns));
    }
    /// Move the time forward by `dt_ns`.
    pub fn advance(&self, dt_ns: u64) {
        self.now.set(self.now.get() + dt_ns);
    }
    /// The next sleep returns `dt_ns` after its target (a host stall or SIGSTOP).
    pub fn stall_next_sleep(&self, dt_ns: u64) {
        self.stall.set(dt_ns);
    }
    /// Take the pending stall, if any (for fakes that wait on this clock), ns.
    pub fn take_stall(&self) -> u64 {
        self.stall.replace(0)
    }
}

impl Clock for ManualClock {
    fn now_ns(&self) -> u64 {
        self.now.get()
    }
    fn sleep_until_ns(&self, t_ns: u64) {
        let stall = self.take_stall();
        self.advance_to(t_ns);
        self.advance(stall);
    }
    fn spin_until_ns(&self, t_ns: u64) {
        self.advance_to(t_ns);
    }
}

/// At most one event per interval: the throttle of stats samples and repeated log lines.
#[derive(Debug, Clone, Copy)]
pub struct Throttle {
    every_ns: u64,
    last_ns: Option<u64>,
}

impl Throttle {
    /// A throttle that lets one event through every `every_ns` ns, the first at once.
    pub fn new(every_ns: u64) -> Self {
        Self {
            every_ns,
            last_ns: None,
        }
    }
    /// A throttle whose first event is due `every_ns` after `now_ns`.
    pub fn starting_at(now_ns: u64, every_ns: u64) -> Self {
        Self {
            every_ns,
            last_ns: Some(now_ns),
        }
    }
    /// Whether an event at `now_ns` may go through; if so, it is counted as the last one.
    pub fn ready(&mut self, now_ns: u64) -> bool {
        match self.last_ns {
            Some(last) if now_ns.saturating_sub(last) < self.every_ns => false,
            _ => {
                self.last_ns = Some(now_ns);
                true
            }
        }
    }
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
    fn manual_clock_sleeps_jump_and_stalls_overshoot() {
        let c = ManualClock::new(100);
        c.sleep_until_ns(50);
        assert_eq!(c.now_ns(), 100, "time never goes back");
        c.sleep_until_ns(1_000);
        assert_eq!(c.now_ns(), 1_000);
        c.stall_next_sleep(5_000);
        c.sleep_until_ns(2_000);
        assert_eq!(c.now_ns(), 7_000);
        c.sleep_until_ns(8_000);
        assert_eq!(c.now_ns(), 8_000, "a stall applies to one sleep only");
        let shared = c.clone();
        shared.advance(1);
        assert_eq!(c.now_ns(), 8_001);
    }

    #[test]
    fn throttle_lets_one_event_per_interval() {
        let mut t = Throttle::new(10);
        assert!(t.ready(0));
        assert!(!t.ready(9));
        assert!(t.ready(10));
        let mut s = Throttle::starting_at(100, 10);
        assert!(!s.ready(105));
        assert!(s.ready(110));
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

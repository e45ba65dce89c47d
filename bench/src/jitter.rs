//! The host's own timer floor: how late a periodic thread wakes up, measured like
//! cyclictest but by the project itself.
//!
//! [`measure`] runs on the calling thread: absolute ticks t_k = t_0 + k·T on
//! CLOCK_MONOTONIC (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` through
//! [`Ticker`]), and records the lateness of every wake-up, now − t_k in ns, in an HDR
//! histogram. No tick is skipped: after a wake-up later than one period the next deadline
//! is already past, the sleep returns at once and that tick's lateness is recorded too, so
//! the count is always duration / period and such ticks are also counted as overruns.
//!
//! Whatever the caller set on its thread before (scheduling policy, priority, CPU
//! affinity) is what is measured; this module sets nothing itself. The report records the
//! thread's timer slack: the kernel may defer each wake-up of a normal (SCHED_OTHER)
//! thread by up to that much (50 µs by default), and of a real-time one by none.

use std::time::Duration;

use hil_common::clock::{NS_PER_S, Ticker};
use hil_common::histogram::{DEFAULT_MAX_NS, LatencyHistogram, Unit};
use serde::Serialize;

/// What [`measure`] does: `ticks` wake-ups, one every `period_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JitterConfig {
    period_ns: u64,
    ticks: u64,
}

/// Why a [`JitterConfig`] was refused; durations in ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JitterConfigError {
    /// The period is 0.
    PeriodZero,
    /// The period is above [`JitterConfig::MAX_PERIOD_NS`].
    PeriodTooLong {
        /// The period asked for, ns (saturated at u64::MAX).
        period_ns: u64,
    },
    /// The duration is above [`JitterConfig::MAX_DURATION_NS`].
    DurationTooLong {
        /// The duration asked for, ns (saturated at u64::MAX).
        duration_ns: u64,
    },
    /// The duration is shorter than one period (no tick at all).
    DurationShorterThanPeriod {
        /// The duration asked for, ns.
        duration_ns: u64,
        /// The period, ns.
        period_ns: u64,
    },
}

fn saturating_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

impl JitterConfig {
    /// Longest period, ns (10 s).
    pub const MAX_PERIOD_NS: u64 = 10 * NS_PER_S;
    /// Longest duration, ns (i64::MAX, about 292 years): t_0 + duration then fits the
    /// u64 ns of CLOCK_MONOTONIC for any uptime below that.
    pub const MAX_DURATION_NS: u64 = i64::MAX as u64;

    /// `duration / period` ticks (rounded down) of `period`. Refused: a period of 0 or
    /// above 10 s, a duration above [`Self::MAX_DURATION_NS`] or shorter than one period.
    pub fn new(period: Duration, duration: Duration) -> Result<Self, JitterConfigError> {
        let period_ns = saturating_ns(period);
        let duration_ns = saturating_ns(duration);
        if period_ns == 0 {
            return Err(JitterConfigError::PeriodZero);
        }
        if period_ns > Self::MAX_PERIOD_NS {
            return Err(JitterConfigError::PeriodTooLong { period_ns });
        }
        if duration_ns > Self::MAX_DURATION_NS {
            return Err(JitterConfigError::DurationTooLong { duration_ns });
        }
        if duration_ns < period_ns {
            return Err(JitterConfigError::DurationShorterThanPeriod {
                duration_ns,
                period_ns,
            });
        }
        Ok(Self {
            period_ns,
            ticks: duration_ns / period_ns,
        })
    }

    /// Period T, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Number of ticks, hence of lateness values recorded.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Time covered by the ticks, ticks × T, ns (the duration asked for, rounded down to a
    /// whole number of periods).
    pub fn span_ns(&self) -> u64 {
        self.ticks * self.period_ns
    }
}

/// The wake-up lateness of one [`measure`] run; every time in µs. This is also the JSON
/// object of `hil bench jitter --json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JitterReport {
    /// Period T, µs.
    pub period_us: f64,
    /// Time covered by the ticks (count × T), s.
    pub duration_s: f64,
    /// Wake-ups recorded (= duration / period).
    pub count: u64,
    /// Median lateness, µs.
    pub p50_us: f64,
    /// 90th percentile of the lateness, µs.
    pub p90_us: f64,
    /// 99th percentile of the lateness, µs.
    pub p99_us: f64,
    /// 99.9th percentile of the lateness, µs.
    pub p999_us: f64,
    /// Largest lateness, µs (exact).
    pub max_us: f64,
    /// Smallest lateness, µs (exact).
    pub min_us: f64,
    /// Mean lateness, µs (exact).
    pub mean_us: f64,
    /// Wake-ups later than one period (the next tick was already due).
    pub overruns: u64,
    /// Wake-ups later than the histogram's range (60 s), recorded as 60 s in the
    /// percentiles (max and mean stay exact).
    pub saturated: u64,
    /// Timer slack of the measuring thread, ns (`prctl(PR_GET_TIMERSLACK)`; not applied to
    /// SCHED_FIFO / SCHED_RR threads).
    pub timer_slack_ns: u64,
    /// CPU time the measuring thread took per wake-up, µs (`CLOCK_THREAD_CPUTIME_ID` over
    /// the run / count): what one bare timer wake-up costs on this host (the kernel's
    /// share included), the floor of each wake-up a loop's tick takes.
    pub cpu_per_wake_us: f64,
}

/// The four figures of a host's timer floor, µs: what a run report records as
/// `host_floor_us`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HostFloor {
    /// Median wake-up lateness, µs.
    pub p50: f64,
    /// 99th percentile, µs.
    pub p99: f64,
    /// 99.9th percentile, µs.
    pub p999: f64,
    /// Largest, µs.
    pub max: f64,
}

impl JitterReport {
    /// The digest of `hist` (lateness in ns) for a run of `cfg` with `overruns` wake-ups
    /// later than one period, on a thread with a timer slack of `timer_slack_ns` that took
    /// `cpu_ns` of CPU time over the run.
    ///
    /// Percentiles are hdrhistogram's upper bucket bounds (within 0.1 %); they are capped
    /// at the exact maximum, so p50 ≤ p90 ≤ p99 ≤ p99.9 ≤ max always holds.
    pub fn from_histogram(
        cfg: &JitterConfig,
        hist: &LatencyHistogram,
        overruns: u64,
        timer_slack_ns: u64,
        cpu_ns: u64,
    ) -> Self {
        let s = hist.summary(Unit::Us);
        let cap = |p: f64| p.min(s.max);
        Self {
            period_us: Unit::Us.from_ns(cfg.period_ns as f64),
            duration_s: cfg.span_ns() as f64 / NS_PER_S as f64,
            count: s.count,
            p50_us: cap(s.p50),
            p90_us: cap(s.p90),
            p99_us: cap(s.p99),
            p999_us: cap(s.p999),
            max_us: s.max,
            min_us: hist.min_ns().map_or(0.0, |v| Unit::Us.from_ns(v as f64)),
            mean_us: s.mean,
            overruns,
            saturated: hist.saturated(),
            timer_slack_ns,
            cpu_per_wake_us: cpu_ns as f64 / 1e3 / s.count.max(1) as f64,
        }
    }

    /// `{p50, p99, p999, max}` in µs, for a report's `host_floor_us` field.
    pub fn host_floor_us(&self) -> HostFloor {
        HostFloor {
            p50: self.p50_us,
            p99: self.p99_us,
            p999: self.p999_us,
            max: self.max_us,
        }
    }
}

/// Tick `cfg.ticks()` times on the calling thread, the first tick one period from now, and
/// return the lateness of the wake-ups. Takes `cfg.span_ns()` plus one period.
pub fn measure(cfg: &JitterConfig) -> JitterReport {
    let mut hist = LatencyHistogram::new(DEFAULT_MAX_NS);
    let mut overruns = 0;
    let ticker = Ticker::starting_in(cfg.period_ns, cfg.period_ns);
    let cpu0 = thread_cpu_ns();
    for k in 0..cfg.ticks {
        let late_ns = ticker.wait_for(k);
        hist.record(late_ns);
        if late_ns > cfg.period_ns {
            overruns += 1;
        }
    }
    let cpu_ns = thread_cpu_ns().saturating_sub(cpu0);
    JitterReport::from_histogram(cfg, &hist, overruns, timer_slack_ns(), cpu_ns)
}

/// CPU time of the calling thread so far, ns (`CLOCK_THREAD_CPUTIME_ID`).
pub fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer for the call.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * NS_PER_S + ts.tv_nsec as u64
}

/// The calling thread's timer slack, ns (0 if the kernel does not say).
pub fn timer_slack_ns() -> u64 {
    // SAFETY: PR_GET_TIMERSLACK takes no pointer; it returns the slack or -1.
    let rc = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0) };
    u64::try_from(rc).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    #[test]
    fn ticks_are_duration_over_period_rounded_down() {
        let c = JitterConfig::new(MS, Duration::from_millis(300)).unwrap();
        assert_eq!(
            (c.period_ns(), c.ticks(), c.span_ns()),
            (1_000_000, 300, 300_000_000)
        );
        let c = JitterConfig::new(MS, Duration::from_micros(2_500)).unwrap();
        assert_eq!((c.ticks(), c.span_ns()), (2, 2_000_000));
        let c = JitterConfig::new(Duration::from_secs(10), Duration::from_secs(10)).unwrap();
        assert_eq!(c.ticks(), 1);
    }

    #[test]
    fn refusals() {
        use JitterConfigError::*;
        assert_eq!(JitterConfig::new(Duration::ZERO, MS), Err(PeriodZero));
        let long = Duration::from_secs(10) + Duration::from_nanos(1);
        assert_eq!(
            JitterConfig::new(long, Duration::from_secs(60)),
            Err(PeriodTooLong {
                period_ns: 10_000_000_001
            })
        );
        assert_eq!(
            JitterConfig::new(Duration::MAX, Duration::MAX),
            Err(PeriodTooLong {
                period_ns: u64::MAX
            })
        );
        assert_eq!(
            JitterConfig::new(MS, Duration::from_nanos(i64::MAX as u64 + 1)),
            Err(DurationTooLong {
                duration_ns: i64::MAX as u64 + 1
            })
        );
        assert_eq!(
            JitterConfig::new(MS, Duration::from_micros(999)),
            Err(DurationShorterThanPeriod {
                duration_ns: 999_000,
                period_ns: 1_000_000
            })
        );
    }

    #[test]
    fn report_of_a_known_histogram() {
        let cfg = JitterConfig::new(MS, Duration::from_millis(1_000)).unwrap();
        let mut h = LatencyHistogram::new(DEFAULT_MAX_NS);
        // 998 wake-ups 10..~20 µs late, one 500 µs, one 2.5 ms (an overrun).
        for i in 0..998u64 {
            h.record(10_000 + i * 10);
        }
        h.record(500_000);
        h.record(2_500_123);
        let r = JitterReport::from_histogram(&cfg, &h, 1, 50_000, 12_000_000);
        assert_eq!(r.count, 1_000);
        assert_eq!(r.cpu_per_wake_us, 12.0);
        assert_eq!(r.period_us, 1_000.0);
        assert_eq!(r.duration_s, 1.0);
        assert_eq!(r.max_us, 2_500.123);
        assert_eq!(r.min_us, 10.0);
        assert_eq!(r.overruns, 1);
        assert_eq!(r.saturated, 0);
        assert!((r.p50_us - 15.0).abs() < 0.1, "{r:?}");
        let ordered = [r.p50_us, r.p90_us, r.p99_us, r.p999_us, r.max_us];
        assert!(ordered.windows(2).all(|w| w[0] <= w[1]), "{r:?}");
        let f = r.host_floor_us();
        assert_eq!(
            (f.p50, f.p99, f.p999, f.max),
            (r.p50_us, r.p99_us, r.p999_us, r.max_us)
        );
        let v = serde_json::to_value(f).unwrap();
        assert_eq!(v.as_object().unwrap().len(), 4);
        assert_eq!(v["max"], 2_500.123);
    }

    #[test]
    fn percentiles_are_capped_at_the_exact_max() {
        let cfg = JitterConfig::new(MS, MS).unwrap();
        let mut h = LatencyHistogram::new(DEFAULT_MAX_NS);
        // Its bucket (1024 ns wide) ends at 2 500 607 ns.
        h.record(2_500_123);
        let r = JitterReport::from_histogram(&cfg, &h, 1, 50_000, 0);
        assert_eq!(r.max_us, 2_500.123);
        assert_eq!([r.p50_us, r.p90_us, r.p99_us, r.p999_us], [r.max_us; 4]);
    }

    #[test]
    fn measure_counts_every_tick() {
        let cfg = JitterConfig::new(Duration::from_micros(200), Duration::from_millis(4)).unwrap();
        let r = measure(&cfg);
        assert_eq!(r.count, 20);
        assert!(r.overruns <= r.count);
        assert!(r.cpu_per_wake_us > 0.0, "a wake-up costs CPU: {r:?}");
        assert!(r.min_us <= r.p50_us && r.p50_us <= r.max_us, "{r:?}");
    }
}

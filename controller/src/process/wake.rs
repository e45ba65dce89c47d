//! How the controller waits for the next sensor sample: on the event, polling, or
//! predictively (sleep to just before the sample is due, then poll).

/// The wake-up strategy (`--wake`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Wake {
    /// Sleep on the sensor event (no CPU while idle).
    Event,
    /// Poll the sensor service in a loop (one core busy).
    Busy,
    /// Sleep until a margin before the next sample is due (the plant's period and phase are
    /// learnt from the samples' scheduled times), then poll for it; fall back to the event
    /// when it is late, and in lockstep.
    Predictive,
}

/// What the predictive wake-up knows of the plant's schedule.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PlantSchedule {
    period_ns: Option<u64>,
    last: Option<(u64, u64)>,
    next_due_ns: Option<u64>,
}

/// What to do before the next drain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PredictiveStep {
    /// Sleep (absolute) until this instant, ns.
    SleepUntil(u64),
    /// Poll now: the sample is due within the margin.
    Poll,
    /// Sleep on the event: no schedule (start, lockstep), or the sample is late.
    Event,
}

impl PlantSchedule {
    /// Learn from an answered sample `k` scheduled at `t_sched_ns` (0 in lockstep).
    pub fn learn(&mut self, k: u64, t_sched_ns: u64) {
        if t_sched_ns == 0 {
            self.next_due_ns = None;
            return;
        }
        if let Some((k0, t0)) = self.last
            && k > k0
            && t_sched_ns > t0
        {
            self.period_ns = Some((t_sched_ns - t0) / (k - k0));
        }
        self.last = Some((k, t_sched_ns));
        self.next_due_ns = self.period_ns.map(|p| t_sched_ns + p);
    }

    /// The next step at `now_ns` with polling margin `margin_ns`; sleeps are cut at
    /// `max_sleep_ns` so that a stop request is seen.
    pub fn step(&self, now_ns: u64, margin_ns: u64, max_sleep_ns: u64) -> PredictiveStep {
        match self.next_due_ns {
            Some(due) if now_ns + margin_ns < due => {
                PredictiveStep::SleepUntil((due - margin_ns).min(now_ns + max_sleep_ns))
            }
            Some(due) if now_ns <= due + 2 * margin_ns => PredictiveStep::Poll,
            _ => PredictiveStep::Event,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learns_the_period_and_sleeps_to_the_margin() {
        let mut s = PlantSchedule::default();
        assert_eq!(s.step(0, 100, 1_000_000), PredictiveStep::Event);
        s.learn(3, 3_000);
        assert_eq!(
            s.step(3_100, 100, 1_000_000),
            PredictiveStep::Event,
            "no period yet"
        );
        s.learn(4, 4_000);
        assert_eq!(
            s.step(4_100, 100, 1_000_000),
            PredictiveStep::SleepUntil(4_900)
        );
        assert_eq!(s.step(4_950, 100, 1_000_000), PredictiveStep::Poll);
        assert_eq!(
            s.step(5_300, 100, 1_000_000),
            PredictiveStep::Event,
            "late: event"
        );
        s.learn(5, 0);
        assert_eq!(
            s.step(5_000, 100, 1_000_000),
            PredictiveStep::Event,
            "lockstep"
        );
    }
}

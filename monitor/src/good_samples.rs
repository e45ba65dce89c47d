//! How many of a run's ticks had a good sensor sample, and the check of that share against
//! the scenario's `[monitor] min_good_fraction`.
//!
//! A sensor sample is good when it was received with no quality bit set: a measurement.
//! A plant that cannot read its sensor (a Modbus device that does not answer) publishes the
//! last good value again with `BAD_READ`, the controller holds its output, and the trajectory
//! and the indices go on over held values; without this check such a run ends like a good
//! one. The ticks are those the plant ran as far as the samples tell (the highest tick k
//! received + 1), so that a lost or skipped tick counts as one without a good sample.

use crate::recorder::{QualityCounts, Recorder};
use serde::{Deserialize, Serialize};

/// `report.json` `good_samples`: the good sensor samples against the run's ticks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct GoodSamples {
    /// Sensor samples received with no quality bit set, samples.
    pub good: u64,
    /// Ticks the plant ran as far as the monitor saw (highest tick k received + 1), ticks.
    pub ticks: u64,
    /// `good / ticks`, in [0, 1] (null before the first sensor sample).
    pub fraction: Option<f64>,
    /// The share the scenario asks for (`[monitor] min_good_fraction`), in [0, 1].
    pub min_fraction: f64,
}

impl GoodSamples {
    /// The counts of `rec`, against the share `min_fraction` (in [0, 1]).
    pub fn of(rec: &Recorder, min_fraction: f64) -> Self {
        let ticks = rec.ticks_seen();
        let good = rec.quality().good.min(ticks);
        Self {
            good,
            ticks,
            fraction: (ticks > 0).then(|| good as f64 / ticks as f64),
            min_fraction,
        }
    }

    /// Why a run with these counts fails the check, in one line naming the key, its value
    /// and what the other ticks had (`quality`: the sensor samples by quality bit); `None`
    /// when it passes, when the check is off (`min_fraction` = 0) or before any sample.
    pub fn failure(&self, quality: &QualityCounts) -> Option<String> {
        let fraction = self.fraction?;
        if fraction >= self.min_fraction {
            return None;
        }
        let received = quality.good + quality.bad;
        let missing = self.ticks.saturating_sub(received);
        Some(format!(
            "only {} of {} ticks ({:.1} %) had a good sensor sample, fewer than `[monitor] min_good_fraction` = {} ({:.0} % of them): {} failed reads (BAD_READ), {} out of range, {} diverged, {} ticks without a sample in the record; the trajectory and the indices over those ticks describe held or missing values, not the loop",
            self.good,
            self.ticks,
            100.0 * fraction,
            self.min_fraction,
            100.0 * self.min_fraction,
            quality.bad_read,
            quality.out_of_range,
            quality.diverged,
            missing
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::RecorderConfig;
    use hil_common::samples::{SensorSample, quality};
    use hil_controller::indices::PhiParams;

    fn recorder(qualities: &[u32]) -> Recorder {
        let mut rec = Recorder::new(RecorderConfig::new(
            0.3,
            PhiParams {
                lambda: 10.0,
                ny: 2,
                d: 1,
            },
        ));
        for (k, q) in qualities.iter().enumerate() {
            rec.on_sensor(&SensorSample {
                k: k as u64,
                seq: k as u64,
                y: 1.0,
                quality: *q,
                ..Default::default()
            });
        }
        rec
    }

    #[test]
    fn a_run_of_failed_reads_fails_and_says_why() {
        let rec = recorder(&[quality::BAD_READ; 700]);
        let g = GoodSamples::of(&rec, 0.5);
        assert_eq!((g.good, g.ticks, g.fraction), (0, 700, Some(0.0)));
        let why = g.failure(&rec.quality()).expect("fails");
        assert!(
            why.starts_with("only 0 of 700 ticks (0.0 %) had a good sensor sample, fewer than `[monitor] min_good_fraction` = 0.5 (50 % of them): 700 failed reads (BAD_READ), 0 out of range, 0 diverged, 0 ticks without a sample"),
            "{why}"
        );
        assert!(!why.contains('\n'), "one line: {why}");
        // The check off: the same run passes.
        assert_eq!(GoodSamples::of(&rec, 0.0).failure(&rec.quality()), None);
    }

    #[test]
    fn an_outage_that_recovers_passes_and_lost_ticks_count_as_not_good() {
        // 50 failed reads in 1200 ticks (the Modbus outage test's 1.5 s).
        let mut q = vec![quality::GOOD; 1200];
        q[700..750].fill(quality::BAD_READ);
        let rec = recorder(&q);
        let g = GoodSamples::of(&rec, 0.5);
        assert_eq!((g.good, g.ticks), (1150, 1200));
        assert_eq!(g.failure(&rec.quality()), None);
        // Ticks 1..=8 never received: 2 good of 10 ticks.
        let mut rec = recorder(&[quality::GOOD]);
        rec.on_sensor(&SensorSample {
            k: 9,
            seq: 9,
            y: 1.0,
            ..Default::default()
        });
        let g = GoodSamples::of(&rec, 0.5);
        assert_eq!((g.good, g.ticks, g.fraction), (2, 10, Some(0.2)));
        let why = g.failure(&rec.quality()).expect("fails");
        assert!(why.contains("8 ticks without a sample"), "{why}");
        // Exactly at the share passes; every tick asked for fails with one bad sample.
        let mut q = vec![quality::GOOD; 10];
        q[..5].fill(quality::OUT_OF_RANGE);
        let rec = recorder(&q);
        assert_eq!(GoodSamples::of(&rec, 0.5).failure(&rec.quality()), None);
        let why = GoodSamples::of(&rec, 1.0)
            .failure(&rec.quality())
            .expect("fails");
        assert!(why.contains("5 out of range"), "{why}");
    }

    #[test]
    fn nothing_received_is_not_judged() {
        let rec = recorder(&[]);
        let g = GoodSamples::of(&rec, 0.5);
        assert_eq!((g.good, g.ticks, g.fraction), (0, 0, None));
        assert_eq!(g.failure(&rec.quality()), None);
    }
}

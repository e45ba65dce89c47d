//! Wake-up gaps of the plant and the controller, and which of them each watchdog trip
//! coincides with.
//!
//! Both loop processes leave a time stamp per tick in the record: the plant its publish time
//! `sensor.t_pub_ns`, the controller the time it received the sensor sample
//! `command.t_recv_ns`. On an unstalled host two consecutive stamps of one process are one
//! period apart; a **gap** is two consecutive stamps more than 1.5 periods apart: that process
//! did not run for at least half a period (a host stall, a SIGSTOP, a restart; under `skip`
//! the plant's skipped ticks too). This is the same threshold as the plant's own stall
//! detector, but measured from the outside, for both processes.
//!
//! A **watchdog trip** is a sensor sample flagged `SAFE_STATE` after one that was not. Its
//! miss run began with the command window of the last sample before it that was not flagged
//! `DEADLINE_MISSED`; the trip *coincides* with a gap of a process when that gap overlaps the
//! interval from that sample's publication to the trip's. Each trip gets one cause, in this
//! order: `plant_stall` (a plant gap overlaps), `controller_stall` (a controller gap
//! overlaps), `unexplained` (neither process was seen to stall: the law or the transport
//! was too slow).
//!
//! The classification runs when asked (gaps of the controller are seen after the trip);
//! both lists are bounded ([`MAX_EVENTS`]), and trips beyond the bound are counted as
//! `unclassified`.

use hil_common::samples::{ActuatorCommand, SensorSample, sensor_flags};
use serde::{Deserialize, Serialize};

/// Gaps kept per process and trips kept for the classification.
pub const MAX_EVENTS: usize = 100_000;

/// One process's wake-up gaps (`report.json` `wake_gaps.plant`, `wake_gaps.controller`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct GapSummary {
    /// Gaps (two consecutive stamps more than 1.5 periods apart).
    pub count: u64,
    /// Longest gap beyond one period, µs.
    pub longest_us: f64,
    /// Sum of the gaps beyond one period each, µs.
    pub total_us: f64,
}

/// Watchdog trips by the stall they coincide with (`report.json` `watchdog_trips_by_cause`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TripCauses {
    /// Trips seen in the sensor flags.
    pub trips: u64,
    /// A plant gap overlaps the trip's miss run.
    pub plant_stall: u64,
    /// No plant gap, a controller gap overlaps.
    pub controller_stall: u64,
    /// Neither process was seen to stall.
    pub unexplained: u64,
    /// The link between two hosts was down (set by `hil run` from the bridges' outage
    /// record, for a stack across hosts; the monitor alone cannot see it).
    #[serde(default)]
    pub link: u64,
    /// Trips beyond [`MAX_EVENTS`], not classified.
    pub unclassified: u64,
    /// The first [`MAX_TRIP_WINDOWS`] trips: their miss run and cause, for the
    /// classification across hosts.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub windows: Vec<TripWindow>,
}

/// Trips listed with their window in `report.json`.
pub const MAX_TRIP_WINDOWS: usize = 1_000;

/// One watchdog trip: the publication of the last sample before its miss run and of the
/// trip's own sample (the plant's clock), and its cause.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TripWindow {
    /// Start of the miss run, CLOCK_MONOTONIC ns of the plant's host.
    pub from_ns: u64,
    /// The trip, ns.
    pub to_ns: u64,
    /// `plant_stall`, `controller_stall`, `unexplained` or `link`.
    pub cause: String,
}

/// One stream of stamps of one process.
#[derive(Debug, Clone, Default)]
struct Stream {
    last_ns: Option<u64>,
    /// `[from, to]` of each gap, in order of `from`.
    gaps: Vec<(u64, u64)>,
    summary: GapSummary,
}

impl Stream {
    fn stamp(&mut self, t_ns: u64, period_ns: u64) {
        if t_ns == 0 {
            return;
        }
        if let Some(last) = self.last_ns
            && t_ns > last
        {
            let d = t_ns - last;
            if d.saturating_mul(2) > period_ns.saturating_mul(3) {
                let beyond_us = (d - period_ns) as f64 / 1e3;
                self.summary.count += 1;
                self.summary.total_us += beyond_us;
                self.summary.longest_us = self.summary.longest_us.max(beyond_us);
                if self.gaps.len() < MAX_EVENTS {
                    self.gaps.push((last, t_ns));
                }
            }
        }
        self.last_ns = Some(self.last_ns.map_or(t_ns, |l| l.max(t_ns)));
    }

    /// Some gap overlaps `[from, to]`.
    fn overlaps(&self, from: u64, to: u64) -> bool {
        // Gaps are in order of start, and do not overlap each other: the first one that
        // ends after `from` is the only candidate.
        let i = self.gaps.partition_point(|&(_, end)| end <= from);
        self.gaps.get(i).is_some_and(|&(start, _)| start < to)
    }
}

/// The gaps of both processes and the trips, for one run.
#[derive(Debug, Clone)]
pub struct Gaps {
    period_ns: Option<u64>,
    plant: Stream,
    controller: Stream,
    /// Publication of the last sensor sample not flagged `DEADLINE_MISSED`, ns.
    last_clean_pub_ns: Option<u64>,
    in_safe: bool,
    /// `[start of the miss run, trip]` of each trip, ns.
    trips: Vec<(u64, u64)>,
    trips_seen: u64,
}

impl Gaps {
    /// For a run whose wall-clock period is `period_ns` (None in lockstep: no gaps are
    /// measured, every trip is unexplained).
    pub fn new(period_ns: Option<u64>) -> Self {
        Self {
            period_ns: period_ns.filter(|&p| p > 0),
            plant: Stream::default(),
            controller: Stream::default(),
            last_clean_pub_ns: None,
            in_safe: false,
            trips: Vec::new(),
            trips_seen: 0,
        }
    }

    /// A sensor sample, in the order received.
    pub fn on_sensor(&mut self, s: &SensorSample) {
        if let Some(p) = self.period_ns {
            self.plant.stamp(s.t_pub_ns, p);
        }
        let safe = s.flags & sensor_flags::SAFE_STATE != 0;
        if safe && !self.in_safe {
            self.trips_seen += 1;
            if self.trips.len() < MAX_EVENTS {
                let from = self.last_clean_pub_ns.unwrap_or(0);
                self.trips.push((from, s.t_pub_ns));
            }
        }
        self.in_safe = safe;
        if s.flags & sensor_flags::DEADLINE_MISSED == 0 {
            self.last_clean_pub_ns = Some(s.t_pub_ns);
        }
    }

    /// A command, in the order received.
    pub fn on_command(&mut self, c: &ActuatorCommand) {
        if let Some(p) = self.period_ns {
            self.controller.stamp(c.t_recv_ns, p);
        }
    }

    /// The plant's gaps.
    pub fn plant(&self) -> GapSummary {
        self.plant.summary
    }

    /// The controller's gaps.
    pub fn controller(&self) -> GapSummary {
        self.controller.summary
    }

    /// Each trip's cause, from the gaps seen so far.
    pub fn trip_causes(&self) -> TripCauses {
        let mut c = TripCauses {
            trips: self.trips_seen,
            unclassified: self.trips_seen - self.trips.len() as u64,
            ..TripCauses::default()
        };
        for &(from, to) in &self.trips {
            let cause = if self.plant.overlaps(from, to) {
                c.plant_stall += 1;
                "plant_stall"
            } else if self.controller.overlaps(from, to) {
                c.controller_stall += 1;
                "controller_stall"
            } else {
                c.unexplained += 1;
                "unexplained"
            };
            if c.windows.len() < MAX_TRIP_WINDOWS {
                c.windows.push(TripWindow {
                    from_ns: from,
                    to_ns: to,
                    cause: cause.into(),
                });
            }
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 1_000_000;

    fn sensor(k: u64, t_pub_ns: u64, flags: u32) -> SensorSample {
        SensorSample {
            k,
            t_pub_ns,
            flags,
            ..Default::default()
        }
    }

    fn command(k: u64, t_recv_ns: u64) -> ActuatorCommand {
        ActuatorCommand {
            k,
            t_recv_ns,
            ..Default::default()
        }
    }

    const MISS: u32 = sensor_flags::DEADLINE_MISSED;
    const SAFE: u32 = sensor_flags::DEADLINE_MISSED | sensor_flags::SAFE_STATE;

    #[test]
    fn a_regular_loop_has_no_gaps_and_a_stall_is_measured_beyond_one_period() {
        let mut g = Gaps::new(Some(P));
        for k in 0..10 {
            g.on_sensor(&sensor(k, (k + 1) * P, 0));
            g.on_command(&command(k, (k + 1) * P + 10_000));
        }
        assert_eq!(g.plant(), GapSummary::default());
        // 1.4 periods: not a gap; 1.6 periods: a gap of 0.6 periods beyond the period.
        g.on_sensor(&sensor(10, 11 * P + 400_000, 0));
        g.on_sensor(&sensor(11, 13 * P, 0));
        assert_eq!(g.plant().count, 1);
        assert!((g.plant().longest_us - 600.0).abs() < 1e-9);
        assert_eq!(g.controller().count, 0);
    }

    #[test]
    fn trips_are_attributed_to_the_process_that_stalled_in_their_miss_run() {
        let mut g = Gaps::new(Some(P));
        let mut t = P;
        // Ticks 0..5 clean, then a 20-period plant stall, then misses and a trip.
        for k in 0..5 {
            g.on_sensor(&sensor(k, t, 0));
            g.on_command(&command(k, t + 1));
            t += P;
        }
        t += 20 * P;
        g.on_sensor(&sensor(5, t, MISS));
        t += P;
        g.on_sensor(&sensor(6, t, SAFE));
        t += P;
        g.on_sensor(&sensor(7, t, 0));
        g.on_command(&command(7, t + 1));
        t += P;
        // The plant regular again; the controller stalls for 3 periods: misses, a trip.
        for k in 8..11 {
            g.on_sensor(&sensor(k, t, 0));
            g.on_command(&command(k, t + 1));
            t += P;
        }
        let stall_from = t - P + 1;
        g.on_sensor(&sensor(11, t, MISS));
        t += P;
        g.on_sensor(&sensor(12, t, SAFE));
        t += P;
        g.on_sensor(&sensor(13, t, SAFE));
        g.on_command(&command(13, stall_from + 3 * P));
        t += P;
        // A trip with both processes regular: unexplained.
        g.on_sensor(&sensor(14, t, 0));
        g.on_command(&command(14, t + 1));
        t += P;
        g.on_sensor(&sensor(15, t, MISS));
        g.on_command(&command(15, t + 1));
        t += P;
        g.on_sensor(&sensor(16, t, SAFE));
        g.on_command(&command(16, t + 1));
        let c = g.trip_causes();
        assert_eq!(
            (
                c.trips,
                c.plant_stall,
                c.controller_stall,
                c.unexplained,
                c.link,
                c.unclassified
            ),
            (3, 1, 1, 1, 0, 0)
        );
        let causes: Vec<&str> = c.windows.iter().map(|w| w.cause.as_str()).collect();
        assert_eq!(causes, ["plant_stall", "controller_stall", "unexplained"]);
        assert!(c.windows.iter().all(|w| w.from_ns < w.to_ns));
        assert_eq!(g.plant().count, 1);
        assert_eq!(
            g.controller().count,
            2,
            "the plant's stall left the controller idle too"
        );
    }

    #[test]
    fn lockstep_measures_no_gaps() {
        let mut g = Gaps::new(None);
        g.on_sensor(&sensor(0, 1, 0));
        g.on_sensor(&sensor(1, 10 * NS, SAFE));
        assert_eq!(g.plant().count, 0);
        assert_eq!(g.trip_causes().unexplained, 1);
    }

    const NS: u64 = 1_000_000_000;
}

//! `hil replay`: a recorded run published again onto a stack's services, at the recorded
//! pace, so that a monitor, `hil top` or any subscriber sees it as if it were live.
//!
//! ```
//! use hil_common::clock::ManualClock;
//! use hil_monitor::record::{Record, Sample};
//! use hil_monitor::replay::{VecSink, replay};
//! let recs = vec![
//!     Record { t_recv_ns: 1_000, sample: Sample::Setpoint(Default::default()) },
//!     Record { t_recv_ns: 3_000, sample: Sample::Setpoint(Default::default()) },
//! ];
//! let clock = ManualClock::new(0);
//! let mut sink = VecSink::default();
//! let recs = recs.into_iter().map(Ok::<_, hil_monitor::record::RecordError>);
//! let n = replay(recs, &mut sink, &clock, 2.0).unwrap();
//! assert_eq!(n, 2);
//! // The second record went out (3000 − 1000) / 2 ns after the first.
//! assert_eq!(sink.sent_at, vec![0, 1_000]);
//! ```
//!
//! Record i is published at `start + (t_recv_i − t_recv_0) / speed` on the clock given
//! (the monitor's receive times are the pace the stack had), each sample with its own
//! sequence number (gaps of the original stay gaps), the stats of the plant and of the
//! controller on their own publishers. The samples are sent as recorded: their time stamps
//! are those of the original run, so latencies computed from them are the original
//! latencies.

use hil_common::clock::Clock;

use crate::record::{Record, RecordError, Sample};

/// Where replayed samples go (the stack's services, or a vector in tests).
pub trait ReplaySink {
    /// Error of a publication.
    type Error: std::error::Error + Send + Sync + 'static;
    /// Publish one sample as recorded; `now_ns` is the replay clock's time of it.
    fn publish(&mut self, sample: &Sample, now_ns: u64) -> Result<(), Self::Error>;
}

/// Errors of a replay: `E` the sink's, `R` the record's (`samples.bin` or an MCAP file).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError<E: std::error::Error + 'static, R: std::error::Error + 'static = RecordError> {
    /// The record breaks (the records before it were published).
    #[error("after {published} samples: {source}")]
    Record {
        /// Samples published before the break.
        published: u64,
        /// Where and how the record breaks.
        source: R,
    },
    /// A publication failed.
    #[error("publishing sample {index}: {source}")]
    Publish {
        /// Index of the sample in the record.
        index: u64,
        /// What the sink said.
        source: E,
    },
}

/// Publish every record at `speed` times its recorded pace (1 = as recorded); returns the
/// count.
pub fn replay<I, S, C, R>(
    records: I,
    sink: &mut S,
    clock: &C,
    speed: f64,
) -> Result<u64, ReplayError<S::Error, R>>
where
    I: IntoIterator<Item = Result<Record, R>>,
    R: std::error::Error + 'static,
    S: ReplaySink,
    C: Clock + ?Sized,
{
    let start = clock.now_ns();
    let mut first: Option<u64> = None;
    let mut n = 0;
    for rec in records {
        let rec = rec.map_err(|source| ReplayError::Record {
            published: n,
            source,
        })?;
        let t0 = *first.get_or_insert(rec.t_recv_ns);
        let offset = rec.t_recv_ns.saturating_sub(t0) as f64 / speed;
        clock.sleep_until_ns(start + offset as u64);
        sink.publish(&rec.sample, clock.now_ns())
            .map_err(|source| ReplayError::Publish { index: n, source })?;
        n += 1;
    }
    Ok(n)
}

/// A sink that keeps what it got and when (for tests and examples).
#[derive(Debug, Default)]
pub struct VecSink {
    /// The samples, in order.
    pub samples: Vec<Sample>,
    /// Replay clock at each publication, ns after the first one.
    pub sent_at: Vec<u64>,
    t0_ns: Option<u64>,
}

impl ReplaySink for VecSink {
    type Error = std::convert::Infallible;
    fn publish(&mut self, sample: &Sample, now_ns: u64) -> Result<(), Self::Error> {
        let t0 = *self.t0_ns.get_or_insert(now_ns);
        self.samples.push(*sample);
        self.sent_at.push(now_ns - t0);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_common::clock::ManualClock;
    use hil_common::samples::{SensorSample, Stats};

    #[test]
    fn records_go_out_in_order_at_their_scaled_offsets_and_a_break_stops_the_replay() {
        let recs = vec![
            Ok(Record {
                t_recv_ns: 10_000,
                sample: Sample::Sensor(SensorSample {
                    seq: 7,
                    ..Default::default()
                }),
            }),
            Ok(Record {
                t_recv_ns: 14_000,
                sample: Sample::Stats(Stats::default()),
            }),
            Ok(Record {
                t_recv_ns: 30_000,
                sample: Sample::Sensor(SensorSample {
                    seq: 9,
                    ..Default::default()
                }),
            }),
            Err(RecordError::Truncated { offset: 99 }),
            Ok(Record {
                t_recv_ns: 40_000,
                sample: Sample::Stats(Stats::default()),
            }),
        ];
        let clock = ManualClock::new(5);
        let mut sink = VecSink::default();
        let e = replay(recs, &mut sink, &clock, 4.0).unwrap_err();
        assert!(matches!(e, ReplayError::Record { published: 3, .. }), "{e}");
        assert_eq!(sink.sent_at, vec![0, 1_000, 5_000]);
        assert_eq!(
            sink.samples[2],
            Sample::Sensor(SensorSample {
                seq: 9,
                ..Default::default()
            })
        );
    }
}

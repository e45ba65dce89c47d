//! A controller regression-tested against recorded plant data, open loop (`hil replay
//! RECORD --controller-under-test SCENARIO --out DIR`): the record's sensor samples go to
//! a controller one at a time, as recorded (y, u_applied, quality, flags, sequence number),
//! each answer u(k) is put next to the command the record holds for the same k, and the
//! difference is reported ([`compare`]).
//!
//! Open loop: the controller under test does not drive the plant. Its u(k) goes nowhere;
//! the next sample carries the u_applied of the original run, which the law takes into its
//! memory as it would from a plant (`Controller::note_applied`). So the same controller
//! answers every sample with the recorded command exactly, bit for bit, whatever the pace;
//! a changed one differs from the first tick its change shows in, and the difference stays
//! a one-step difference (it never feeds back into y).
//!
//! - this file: the loop, [`open_loop`], over the [`ControllerUnderTest`] trait and a
//!   [`Clock`];
//! - [`setpoints`]: the live setpoints of the record, each at the tick the original
//!   controller took it into use (the `SETPOINT` flag of its command);
//! - [`compare`]: recorded against new commands, per sample (`commands.csv`) and in
//!   summary (max |Δu|, RMS, the first k beyond the tolerance);
//! - [`stack`]: the trait over a stack's iceoryx2 services, for a real `hil-controller`;
//! - [`in_process`]: the trait over the controller's own loop (`ControlLoop`) in this
//!   process, without iceoryx2 (the unit tests; wherever no stack can run).
//!
//! Pace: `None` is lockstep, each sample sent once the answer to the one before came, as
//! fast as the controller answers; `Some(n)` sends sample i no earlier than
//! `(t_recv_i − t_recv_0) / n` after the start (the record's receive times), and never
//! before the answer to the one before.

pub mod compare;
pub mod in_process;
pub mod setpoints;
pub mod stack;

use hil_common::clock::Clock;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint};
use hil_common::seq::SeqTracker;
use hil_monitor::record::{Record, Sample};

pub use compare::{Comparison, Summary};
pub use setpoints::SetpointSchedule;

/// The controller being tested: takes setpoints and sensor samples, answers each sample.
pub trait ControllerUnderTest {
    /// What can go wrong talking to it.
    type Error: std::error::Error + Send + Sync + 'static;
    /// Hand it a live setpoint (it takes it into use with its next sample).
    fn setpoint(&mut self, sp: Setpoint) -> Result<(), Self::Error>;
    /// Hand it sensor sample `s` and return its answer, the command for `s.k`.
    fn answer(&mut self, s: SensorSample) -> Result<ActuatorCommand, Self::Error>;
}

/// Errors of an open-loop replay (`E` the controller's, `R` the record's).
#[derive(Debug, thiserror::Error)]
pub enum OpenLoopError<E: std::error::Error + 'static, R: std::error::Error + 'static> {
    /// The record breaks (the samples before it were replayed and compared).
    #[error("the record breaks after {replayed} sensor samples: {source}")]
    Record {
        /// Sensor samples replayed before the break.
        replayed: u64,
        /// Where and how it breaks.
        source: R,
    },
    /// The controller under test failed on a sample.
    #[error("sensor sample k = {k} (seq {seq}): {source}")]
    Controller {
        /// The sample's tick.
        k: u64,
        /// Its sequence number.
        seq: u64,
        /// What went wrong.
        source: E,
    },
    /// `commands.csv` could not be written.
    #[error("writing the comparison: {0}")]
    Output(#[from] std::io::Error),
}

/// What an open-loop replay did, besides the comparison.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Replayed {
    /// Sensor samples sent to the controller under test.
    pub sensor_samples: u64,
    /// Live setpoints sent (at the ticks the original controller took them).
    pub setpoints: u64,
    /// Sensor samples missing from the record (sequence gaps, or a record that starts after
    /// seq 0): the monitor lost them, so the controller under test never sees them, and its
    /// memory differs from the original's after each gap.
    pub sensor_gaps: u64,
}

/// Replay `records` into `cut` at `speed` (`None`: lockstep): each sensor sample is sent,
/// preceded by the setpoint `schedule` has for its tick, and its answer goes to `cmp`
/// with the record's own commands. Stats and the record's setpoint samples are not sent
/// (the schedule places the setpoints).
pub fn open_loop<I, R, T, C, W>(
    records: I,
    schedule: &SetpointSchedule,
    cut: &mut T,
    clock: &C,
    speed: Option<f64>,
    cmp: &mut Comparison<W>,
) -> Result<Replayed, OpenLoopError<T::Error, R>>
where
    I: IntoIterator<Item = Result<Record, R>>,
    R: std::error::Error + 'static,
    T: ControllerUnderTest,
    C: Clock + ?Sized,
    W: std::io::Write,
{
    let start = clock.now_ns();
    let mut first: Option<u64> = None;
    let mut done = Replayed::default();
    let mut seqs = SeqTracker::new();
    for rec in records {
        let rec = rec.map_err(|source| OpenLoopError::Record {
            replayed: done.sensor_samples,
            source,
        })?;
        match rec.sample {
            Sample::Command(c) => cmp.recorded(&c)?,
            Sample::Sensor(s) => {
                if let Some(n) = speed {
                    let t0 = *first.get_or_insert(rec.t_recv_ns);
                    let offset = rec.t_recv_ns.saturating_sub(t0) as f64 / n;
                    clock.sleep_until_ns(start + offset as u64);
                }
                let failed = |source| OpenLoopError::Controller {
                    k: s.k,
                    seq: s.seq,
                    source,
                };
                if let Some(sp) = schedule.at(s.k) {
                    cut.setpoint(sp).map_err(failed)?;
                    done.setpoints += 1;
                }
                seqs.observe(s.seq);
                let answer = cut.answer(s).map_err(failed)?;
                cmp.answered(&s, &answer)?;
                done.sensor_samples += 1;
            }
            Sample::Setpoint(_) | Sample::Stats(_) => {}
        }
    }
    let c = seqs.counts();
    done.sensor_gaps = c.lost + c.missed_at_start;
    Ok(done)
}

#[cfg(test)]
mod tests;

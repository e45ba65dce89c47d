//! The live setpoints of a record, each placed at the tick the original controller took it
//! into use.
//!
//! A setpoint applies from the controller's next iteration, and the monitor records the
//! setpoint and the commands in its own order of reception, so a setpoint sample's place in
//! the record does not say which tick it changed. The commands do: the first command
//! computed with a live setpoint carries the `SETPOINT` flag, and its `y_r` is the
//! setpoint's value. Each flagged command k is paired with a setpoint sample of that value
//! (the last one recorded before the command, else the first one after; its `hold` is
//! taken from it), and the replay sends that setpoint just before sensor sample k. A flagged
//! command without a matching sample (the monitor lost it) gets a setpoint rebuilt from the
//! command, held until the next step ([`SetpointSchedule::rebuilt`]); a setpoint sample no
//! command shows in use (refused by the controller, or overtaken by a later one within the
//! same iteration) is not sent ([`SetpointSchedule::unapplied`]).

use std::collections::BTreeMap;

use hil_common::samples::{Setpoint, command_flags, setpoint_hold};
use hil_monitor::record::{Record, Sample};

/// The setpoints to send, by tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SetpointSchedule {
    at: BTreeMap<u64, Setpoint>,
    /// Setpoint samples of the record that no command shows in use: not sent.
    pub unapplied: u64,
    /// Setpoints rebuilt from a flagged command whose setpoint sample is not in the record.
    pub rebuilt: u64,
}

impl SetpointSchedule {
    /// From a whole record (a first pass over it: only setpoints and flagged commands are
    /// kept).
    pub fn from_records<I, R>(records: I) -> Result<Self, R>
    where
        I: IntoIterator<Item = Result<Record, R>>,
    {
        // (index in the record, sample) of every setpoint; (index, k, value) of every
        // flagged command.
        let mut samples: Vec<(usize, Setpoint, bool)> = Vec::new();
        let mut applied: Vec<(usize, u64, f64)> = Vec::new();
        for (i, r) in records.into_iter().enumerate() {
            match r?.sample {
                Sample::Setpoint(s) => samples.push((i, s, false)),
                Sample::Command(c) if c.flags & command_flags::SETPOINT != 0 => {
                    applied.push((i, c.k, c.y_r));
                }
                _ => {}
            }
        }
        let mut out = Self::default();
        for (at, k, value) in applied {
            let same = |s: &Setpoint| s.value.to_bits() == value.to_bits();
            let before = samples
                .iter()
                .rposition(|(i, s, used)| !used && *i < at && same(s));
            let after = || {
                samples
                    .iter()
                    .position(|(i, s, used)| !used && *i > at && same(s))
            };
            let sp = match before.or_else(after) {
                Some(j) => {
                    samples[j].2 = true;
                    samples[j].1
                }
                None => {
                    out.rebuilt += 1;
                    Setpoint {
                        value,
                        hold: setpoint_hold::UNTIL_NEXT_STEP,
                        ..Default::default()
                    }
                }
            };
            out.at.insert(k, sp);
        }
        out.unapplied = samples.iter().filter(|(_, _, used)| !used).count() as u64;
        Ok(out)
    }

    /// The setpoint to send just before sensor sample `k`, if any.
    pub fn at(&self, k: u64) -> Option<Setpoint> {
        self.at.get(&k).copied()
    }

    /// Setpoints to send.
    pub fn len(&self) -> usize {
        self.at.len()
    }

    /// No setpoint to send.
    pub fn is_empty(&self) -> bool {
        self.at.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_common::samples::ActuatorCommand;

    fn rec(sample: Sample) -> Result<Record, std::convert::Infallible> {
        Ok(Record {
            t_recv_ns: 0,
            sample,
        })
    }

    fn cmd(k: u64, y_r: f64, flagged: bool) -> Sample {
        Sample::Command(ActuatorCommand {
            k,
            y_r,
            flags: if flagged { command_flags::SETPOINT } else { 0 },
            ..Default::default()
        })
    }

    fn sp(seq: u64, value: f64, hold: u64) -> Sample {
        Sample::Setpoint(Setpoint {
            seq,
            value,
            hold,
            ..Default::default()
        })
    }

    #[test]
    fn each_setpoint_goes_to_the_tick_its_command_shows_and_the_rest_is_counted() {
        let records = vec![
            rec(cmd(0, 1.0, false)),
            rec(sp(0, 2.0, setpoint_hold::FOR_GOOD)),
            rec(cmd(1, 2.0, true)),
            // Recorded after the command that used it.
            rec(cmd(5, 3.0, true)),
            rec(sp(1, 3.0, setpoint_hold::UNTIL_NEXT_STEP)),
            // Refused by the controller: no command shows it.
            rec(sp(2, 99.0, 0)),
            // Its sample was lost.
            rec(cmd(9, 4.0, true)),
        ];
        let s = SetpointSchedule::from_records(records).unwrap();
        assert_eq!(s.len(), 3);
        let at1 = s.at(1).unwrap();
        assert_eq!(
            (at1.seq, at1.value, at1.hold),
            (0, 2.0, setpoint_hold::FOR_GOOD)
        );
        assert_eq!(s.at(5).unwrap().seq, 1);
        assert_eq!(s.at(9).unwrap().value, 4.0);
        assert_eq!(s.at(0), None);
        assert_eq!((s.unapplied, s.rebuilt), (1, 1));
    }
}

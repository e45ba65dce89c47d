//! From the plant binary's timing flags and the scenario to the loop's [`Timing`], checked.

use hil_common::clock::NS_PER_S;
use hil_common::scenario::{OverrunPolicy, PlantSpec};
use hil_common::time_mode::{TimeMode, TimeScaleError, check_time_scale};

use super::schedule::{Clocked, Timing, start_lead_ns};

/// The timing flags of `hil-plant`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingFlags {
    /// `--time-scale N` or `--lockstep` (neither: real time).
    pub time: TimeMode,
    /// `--lockstep-timeout-s`, seconds.
    pub lockstep_timeout_s: f64,
    /// `--guard-us` (none: a tenth of the period), µs.
    pub guard_us: Option<u64>,
    /// `--spin-us`, µs.
    pub spin_us: u64,
}

/// A timing flag that cannot work, naming the flag, the value and the limit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimingError {
    /// A flag's value is out of its range.
    #[error("--{flag} {value}: {limit}")]
    Flag {
        /// The flag, without its dashes.
        flag: &'static str,
        /// The value given.
        value: String,
        /// What it must be.
        limit: String,
    },
    /// The time scale is not finite and > 0.
    #[error(transparent)]
    TimeScale(#[from] TimeScaleError),
    /// A device in the field keeps its own time.
    #[error(
        "{protocol} plant runs on the device's own clock: run it in real time or with \
         --time-scale (matching the device's period), not --lockstep"
    )]
    FieldLockstep {
        /// `a Modbus`, `an OPC UA`.
        protocol: &'static str,
    },
    /// The device's exchanges do not fit the period.
    #[error(
        "field `{table}.timeout_ms` = {timeout_ms}: two exchanges of up to the timeout plus \
         the guard ({guard_us} µs) must fit in the period ({period_us} µs)"
    )]
    FieldTimeout {
        /// `plant.modbus`, `plant.opcua`.
        table: &'static str,
        /// The timeout, ms.
        timeout_ms: f64,
        /// The guard, µs.
        guard_us: u64,
        /// The period, µs.
        period_us: u64,
    },
}

fn flag(flag: &'static str, value: impl ToString, limit: impl ToString) -> TimingError {
    TimingError::Flag {
        flag,
        value: value.to_string(),
        limit: limit.to_string(),
    }
}

impl TimingFlags {
    /// The loop's timing for a plant sampled every `period_s` seconds with `overrun`.
    pub fn resolve(&self, period_s: f64, overrun: OverrunPolicy) -> Result<Timing, TimingError> {
        let Some(scale) = self.time.time_scale() else {
            return self.lockstep();
        };
        check_time_scale("--time-scale", scale)?;
        let period_ns = self.time.period_ns(period_s).unwrap_or_default();
        if period_ns < 10_000 {
            return Err(flag(
                "time-scale",
                scale,
                format!("the period would be {period_ns} ns; at least 10 µs are needed"),
            ));
        }
        let us = |name: &'static str, v: u64| {
            v.checked_mul(1_000)
                .ok_or_else(|| flag(name, v, "too large"))
        };
        let guard_ns = match self.guard_us {
            Some(g) => us("guard-us", g)?,
            None => period_ns / 10,
        };
        if guard_ns >= period_ns {
            return Err(flag(
                "guard-us",
                guard_ns / 1_000,
                format!(
                    "the guard must be shorter than the period ({} µs)",
                    period_ns / 1_000
                ),
            ));
        }
        let spin_ns = us("spin-us", self.spin_us)?;
        if spin_ns >= period_ns {
            return Err(flag(
                "spin-us",
                self.spin_us,
                format!("must be shorter than the period ({} µs)", period_ns / 1_000),
            ));
        }
        Ok(Timing::Clocked(Clocked {
            period_ns,
            guard_ns,
            spin_ns,
            lead_ns: start_lead_ns(period_ns),
            overrun,
        }))
    }

    /// Lockstep: only the timeout to check.
    fn lockstep(&self) -> Result<Timing, TimingError> {
        let t = self.lockstep_timeout_s;
        if !(t.is_finite() && t > 0.0 && t <= 86_400.0) {
            return Err(flag(
                "lockstep-timeout-s",
                t,
                "must be a positive number of seconds, at most 86400",
            ));
        }
        Ok(Timing::Lockstep {
            timeout_ns: (t * NS_PER_S as f64) as u64,
        })
    }
}

/// A device's exchange budget, as its table gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldTiming {
    /// The protocol's name in messages (`Modbus`, `OPC UA`).
    pub protocol: &'static str,
    /// The table (`plant.modbus`, `plant.opcua`).
    pub table: &'static str,
    /// One exchange's timeout, ms.
    pub timeout_ms: f64,
}

impl FieldTiming {
    /// The budget of a field plant (`None` for a software plant).
    pub fn of(plant: &PlantSpec) -> Option<Self> {
        if let Some(m) = &plant.modbus {
            return Some(Self {
                protocol: "Modbus",
                table: "plant.modbus",
                timeout_ms: m.timeout_ms,
            });
        }
        plant.opcua.as_ref().map(|o| Self {
            protocol: "OPC UA",
            table: "plant.opcua",
            timeout_ms: o.timeout_ms,
        })
    }

    fn article_protocol(&self) -> &'static str {
        match self.protocol {
            "OPC UA" => "an OPC UA",
            _ => "a Modbus",
        }
    }

    /// A device keeps its own time: no lockstep, and the two exchanges of a tick (the
    /// command write on arrival, the tick's write-read-heartbeat), each bounded by the
    /// timeout, plus the guard must fit in one period. Connects are bounded by their own
    /// timeout and happen in ticks whose exchange they replace.
    pub fn check(&self, timing: &Timing) -> Result<(), TimingError> {
        match *timing {
            Timing::Lockstep { .. } => Err(TimingError::FieldLockstep {
                protocol: self.article_protocol(),
            }),
            Timing::Clocked(c) => {
                let need_ns = 2.0 * self.timeout_ms * 1e6 + c.guard_ns as f64;
                if need_ns >= c.period_ns as f64 {
                    return Err(TimingError::FieldTimeout {
                        table: self.table,
                        timeout_ms: self.timeout_ms,
                        guard_us: c.guard_ns / 1_000,
                        period_us: c.period_ns / 1_000,
                    });
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flags() -> TimingFlags {
        TimingFlags {
            time: TimeMode::Scaled(300.0),
            lockstep_timeout_s: 10.0,
            guard_us: None,
            spin_us: 0,
        }
    }

    #[test]
    fn scaled_timing_with_the_default_guard() {
        let Timing::Clocked(c) = flags().resolve(0.3, OverrunPolicy::Slip).unwrap() else {
            panic!("clocked")
        };
        assert_eq!(
            (c.period_ns, c.guard_ns, c.spin_ns),
            (1_000_000, 100_000, 0)
        );
        assert_eq!(c.lead_ns, 50_000_000);
        assert_eq!(c.overrun, OverrunPolicy::Slip);
    }

    #[test]
    fn bad_flags_name_the_flag_and_the_limit() {
        let bad = [
            TimingFlags {
                time: TimeMode::Scaled(0.0),
                ..flags()
            },
            TimingFlags {
                time: TimeMode::Scaled(1e9),
                ..flags()
            },
            TimingFlags {
                guard_us: Some(1_000),
                ..flags()
            },
            TimingFlags {
                guard_us: Some(u64::MAX),
                ..flags()
            },
            TimingFlags {
                spin_us: 5_000,
                ..flags()
            },
            TimingFlags {
                time: TimeMode::Lockstep,
                lockstep_timeout_s: -1.0,
                ..flags()
            },
        ];
        let want = [
            "--time-scale 0",
            "--time-scale 1000000000",
            "--guard-us 1000",
            "--guard-us",
            "--spin-us 5000",
            "--lockstep-timeout-s -1",
        ];
        for (f, w) in bad.iter().zip(want) {
            let e = f.resolve(0.3, OverrunPolicy::Slip).unwrap_err().to_string();
            assert!(e.starts_with(w), "{e}");
        }
    }
}

//! The plant process as a library: its tick loop ([`PlantLoop`]), the loop's two edges as
//! traits ([`CommandSource`], [`SensorSink`]) with their iceoryx2 implementations
//! ([`stack`]), the schedule and its overrun policies ([`schedule`]), the counters, the
//! command line ([`cli`]) and the checked timing flags, each plant kind's backend opened and
//! said ([`open`]), the loop's configuration and start-up line ([`wiring`]), and the end of
//! the run ([`exit`]). The `hil-plant` binary only parses its arguments and wires these
//! together. Every reading of the time goes through a [`hil_common::clock::Clock`], so the
//! unit tests drive the loop with a manual clock, without iceoryx2.
//!
//! ```
//! use hil_common::clock::ManualClock;
//! use hil_common::samples::{ActuatorCommand, SensorSample, Stats};
//! use hil_common::scenario::{OverrunPolicy, WatchdogSpec};
//! use hil_common::transport::TransportError;
//! use hil_plant::process::{
//!     Clocked, CommandSource, Outcome, PlantLoop, PlantLoopConfig, SensorSink, Timing,
//! };
//! use hil_common::Scenario;
//! use hil_plant::Emulator;
//!
//! /// A controller that never answers: each wait lasts its whole timeout.
//! struct Silent(ManualClock);
//! impl CommandSource for Silent {
//!     fn drain(&mut self, _: &mut Vec<ActuatorCommand>) -> Result<(), TransportError> { Ok(()) }
//!     fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError> {
//!         self.0.advance(timeout_ns);
//!         Ok(())
//!     }
//! }
//! #[derive(Default)]
//! struct Tape(Vec<SensorSample>);
//! impl SensorSink for Tape {
//!     fn publish(&mut self, s: SensorSample) -> Result<(), TransportError> { self.0.push(s); Ok(()) }
//!     fn publish_stats(&mut self, _: Stats) -> Result<(), TransportError> { Ok(()) }
//!     fn log(&mut self, _: &str) {}
//! }
//!
//! let toml = "[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n";
//! let sc = Scenario::from_toml_str(toml, "example").unwrap();
//! let clock = ManualClock::new(0);
//! let cfg = PlantLoopConfig {
//!     samples: 10,
//!     u0: sc.plant.u0,
//!     timing: Timing::Clocked(Clocked {
//!         period_ns: 1_000_000, guard_ns: 100_000, spin_ns: 0, lead_ns: 0,
//!         overrun: OverrunPolicy::Slip,
//!     }),
//!     watchdog: WatchdogSpec::default(),
//!     u_range: [f64::NEG_INFINITY, f64::INFINITY],
//! };
//! let source = Silent(clock.clone());
//! let mut lp = PlantLoop::new(Emulator::from_scenario(&sc), source, Tape::default(), clock, Box::new(|| false), cfg);
//! assert_eq!(lp.run().unwrap(), Outcome::Done);
//! // Nine windows without a command: nine misses, all the controller's.
//! assert_eq!(lp.counters().misses_command_late, 9);
//! ```

pub mod backend;
pub mod cli;
pub mod config;
pub mod counters;
pub mod exit;
pub mod io;
pub mod open;
pub mod plant_loop;
pub mod schedule;
pub mod stack;
#[cfg(test)]
mod tests;
pub mod wiring;

pub use backend::{FinishError, ProcessBackend};
pub use cli::PlantArgs;
pub use config::{FieldTiming, TimingError, TimingFlags};
pub use counters::{Counters, MissCause};
pub use io::{CommandSource, SensorSink};
pub use plant_loop::{LoopError, Outcome, PlantLoop, PlantLoopConfig, TickEnd};
pub use schedule::{Clocked, Schedule, Stalls, Timing};

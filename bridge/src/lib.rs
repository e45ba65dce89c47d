//! `hil-bridge`: links the parts of one stack that run on different hosts, over Zenoh.
//!
//! Inside each host the stack stays on iceoryx2 shared memory, in a domain of its own
//! (`<stack>@<host>`, see `hil_common::services::StackNames`). One bridge per host takes
//! the samples its processes publish for the other hosts out of shared memory and puts them
//! on Zenoh key expressions named after the stack's services (`hil/<stack>/sensor`, ...),
//! and publishes what the other hosts' processes sent on the local services, sequence
//! numbers and time stamps unchanged. Which service goes which way follows from where the
//! processes run ([`plan`]). The bridge is its own crate so that the processes that do not
//! bridge never link Zenoh.
//!
//! ```
//! use hil_bridge::bridge_to_bridge::{Body, Envelope, Kind, decode, encode};
//! use hil_bridge::plan::Placement;
//! use hil_common::launchfile::Role;
//! use hil_common::samples::SensorSample;
//!
//! // The plant's host sends the sensor samples and receives the commands.
//! let plan = Placement::new(&[Role::Plant]).plan();
//! assert!(plan.sends(Kind::Sensor) && plan.receives(Kind::Command));
//!
//! // A sample crosses as it was published, in an envelope that says who sent it and when.
//! let y = SensorSample { seq: 41, k: 41, t_pub_ns: 1_000, y: 0.93, ..Default::default() };
//! let bytes = encode(&Envelope::new("sim-pc", 1_400, Body::Sensor(y)));
//! let back = decode(&bytes, Kind::Sensor).unwrap();
//! assert_eq!((back.body, back.shm_hop_ns), (Body::Sensor(y), 400));
//! // Anything else is refused, with its cause, and counted by the receiving bridge.
//! assert!(decode(&bytes[..10], Kind::Sensor).is_err());
//! assert!(decode(&bytes, Kind::Command).is_err());
//! ```
//!
//! # Files
//!
//! - `bridge_to_bridge.rs`: the message between two bridges and its checks;
//! - `plan.rs`: which services go out and come in, from where the processes run;
//! - `keys.rs`: the Zenoh key expressions of a stack;
//! - `clock.rs`: the clock offset arithmetic (four time stamps, minimum-delay filter);
//! - `clock_exchange.rs`: the exchange over Zenoh;
//! - `export.rs`, `import.rs`: the two directions;
//! - `presence.rs`: liveliness of the bridges and readiness across hosts;
//! - `ledger.rs`: counts, hop histograms and `bridge.json`;
//! - `link.rs`: the Zenoh session's configuration; `options.rs`: the checked options;
//! - `run.rs`: one bridge, wired; `cli.rs`: its command line.

pub mod bridge_to_bridge;
pub mod cli;
pub mod clock;
pub mod clock_exchange;
pub mod export;
pub mod import;
pub mod keys;
pub mod ledger;
pub mod link;
pub mod options;
pub mod plan;
pub mod presence;
pub mod repeats;
pub mod run;

//! The bodies of the fuzz targets of `fuzz/` (cargo-fuzz, nightly): one function per parser
//! and validator a user can feed, so that each target is a three-line wrapper and the test
//! suite runs the kept inputs (`fuzz/regressions/<target>/`, `fuzz/seeds/<target>/`) through
//! the same code on stable.
//!
//! Every body takes arbitrary bytes and returns normally when the code under test returned
//! `Ok` or a typed error; it panics (a crash for libFuzzer, a failed test for the suite) when
//! the code under test panicked or broke one of the properties the body checks (a value
//! outside its limits, a round trip that changed the data, NaN in a designed law).
//!
//! | target | code under test |
//! |---|---|
//! | `scenario` | [`hil_common::Scenario::from_toml_str`], then what the processes build from it |
//! | `launch` | [`hil_common::launchfile::LaunchFile::from_toml_str`] |
//! | `model` | [`hil_common::scenario::ModelSpec::from_model_file_str`], [`hil_controller::Carma::from_spec`] |
//! | `modbus_map` | [`hil_common::modbus_map::ModbusSpec::from_toml_str`], the actuator guard |
//! | `trajectory` | [`hil_common::trajectory::read_csv`] and its round trip |
//! | `samples_bin` | [`hil_monitor::RecordReader`] and its round trip |
//! | `mcap` | [`hil_monitor::mcap_import::records`] and its round trip through `McapSink` |
//! | `codec` | [`hil_plant::modbus::codec`]: decode of any registers, encode within limits |
//! | `received` | the controller loop and the plant's watchdog fed any sensor, setpoint and command samples |
//! | `design` | [`hil_controller::design::design`] and the analysis on any model and tuning |

pub mod bytes;
pub mod codec;
pub mod design;
pub mod files;
pub mod received;
pub mod records;

/// One fuzz target: its name (the directory names under `fuzz/`) and its body.
pub struct Target {
    /// Name of the cargo-fuzz target and of its `fuzz/regressions/` and `fuzz/seeds/`
    /// directories.
    pub name: &'static str,
    /// The body: returns on `Ok` or a typed error, panics on a bug.
    pub body: fn(&[u8]),
}

/// Every target, in the order of the table above.
pub const TARGETS: &[Target] = &[
    Target {
        name: "scenario",
        body: files::scenario,
    },
    Target {
        name: "launch",
        body: files::launch,
    },
    Target {
        name: "model",
        body: files::model,
    },
    Target {
        name: "modbus_map",
        body: files::modbus_map,
    },
    Target {
        name: "trajectory",
        body: records::trajectory,
    },
    Target {
        name: "samples_bin",
        body: records::samples_bin,
    },
    Target {
        name: "mcap",
        body: records::mcap,
    },
    Target {
        name: "codec",
        body: codec::codec,
    },
    Target {
        name: "received",
        body: received::received,
    },
    Target {
        name: "design",
        body: design::design,
    },
];

//! The end-to-end tests of the workspace, one test binary (one link instead of one per
//! file): each module is one former `tests/tests/<name>.rs`, run one with
//! `cargo test --release -p hil-tests --test it <name>::`.

// Helpers the modules share (`crate::support::…`).
mod support {
    pub mod reentry;
}

mod bad_input;
mod bench_smoke;
mod carma;
mod chaos_modbus;
mod chaos_soak;
mod figures;
mod fmu;
mod fmu_fixtures_smoke;
mod fmu_workflow;
mod fuzz;
mod help;
mod identify_live;
mod limits_cli;
mod limits_table;
mod live_stack;
mod modbus;
mod monitor_stall;
mod multihost;
mod nothing_left;
mod opcua;
mod output_loss;
mod overrun;
mod paper;
mod plant_conformance;
mod protocol;
mod python_controller;
mod readme;
mod realtime;
mod records;
mod reliability;
mod setpoints;
mod stopped_soak;
mod watch;

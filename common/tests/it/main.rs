//! The parsers' property tests (scenario, launch file, Modbus map, trajectory), one
//! test binary.

// Helpers the modules share (`crate::support::…`).
mod support {
    pub mod template;
}

mod launchfile_props;
mod modbus_map_props;
mod scenario_props;
mod trajectory_props;

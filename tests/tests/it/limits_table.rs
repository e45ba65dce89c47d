//! The README's "Limits" table against the code: every row's limit equals the constant it
//! names, and every limit constant of the list below has its row, so that changing a
//! constant without the README (or dropping a row) fails here.

use std::collections::BTreeMap;

use hil_tests::workspace;

/// The limit constants a user runs into, by their path as the table's Constant column
/// gives it, with their values. Those of the `hil` binary's own modules (not in a library)
/// are read from their source instead: [`BIN_CONSTANTS`].
fn constants() -> BTreeMap<String, f64> {
    use hil_common::scenario::fmu;
    use hil_common::{config::read, histogram, modbus_map, opcua_map, scenario, seq, services};
    use hil_controller::{ident::els, limits};
    use hil_plant::fmu::archive;
    BTreeMap::from([
        ("hil_controller::limits::MAX_NY", limits::MAX_NY as f64),
        (
            "hil_controller::limits::MAX_GPC_NY",
            limits::MAX_GPC_NY as f64,
        ),
        (
            "hil_controller::limits::MAX_GPC_NY_NU",
            limits::MAX_GPC_NY_NU as f64,
        ),
        (
            "hil_controller::limits::MAX_MODEL_ORDER",
            limits::MAX_MODEL_ORDER as f64,
        ),
        (
            "hil_controller::limits::MAX_DELAY",
            limits::MAX_DELAY as f64,
        ),
        (
            "hil_controller::limits::MAX_IDENT_ORDER",
            limits::MAX_IDENT_ORDER as f64,
        ),
        (
            "hil_controller::ident::els::MAX_ELS_PASSES",
            els::MAX_ELS_PASSES as f64,
        ),
        (
            "hil_launch::offline_sim::MAX_SIM_SAMPLES",
            hil_launch::offline_sim::MAX_SIM_SAMPLES as f64,
        ),
        (
            "hil_common::scenario::MAX_SUBSTEPS",
            f64::from(scenario::MAX_SUBSTEPS),
        ),
        (
            "hil_common::scenario::MAX_STALL_TOLERANCE_S",
            scenario::MAX_STALL_TOLERANCE_S,
        ),
        (
            "hil_common::services::MAX_MONITOR_QUEUE",
            services::MAX_MONITOR_QUEUE as f64,
        ),
        (
            "hil_common::services::MAX_STACK_NAME_LEN",
            services::MAX_STACK_NAME_LEN as f64,
        ),
        (
            "hil_common::services::Qos::SETPOINT.max_publishers",
            services::Qos::SETPOINT.max_publishers as f64,
        ),
        (
            "hil_common::modbus_map::MAX_LINK_MS",
            modbus_map::MAX_LINK_MS,
        ),
        ("hil_common::opcua_map::MAX_LINK_MS", opcua_map::MAX_LINK_MS),
        (
            "hil_common::opcua_map::MAX_NODE_ID_CHARS",
            opcua_map::MAX_NODE_ID_CHARS as f64,
        ),
        (
            "hil_plant::fmu::archive::MAX_FMU_FILE_BYTES",
            archive::MAX_FMU_FILE_BYTES as f64,
        ),
        (
            "hil_plant::fmu::archive::MAX_FMU_ENTRIES",
            archive::MAX_FMU_ENTRIES as f64,
        ),
        (
            "hil_plant::fmu::archive::MAX_FMU_UNPACKED_BYTES",
            archive::MAX_FMU_UNPACKED_BYTES as f64,
        ),
        (
            "hil_plant::fmu::archive::MAX_MODEL_DESCRIPTION_BYTES",
            archive::MAX_MODEL_DESCRIPTION_BYTES as f64,
        ),
        (
            "hil_common::scenario::fmu::MAX_FMU_STEPS_PER_PERIOD",
            f64::from(fmu::MAX_FMU_STEPS_PER_PERIOD),
        ),
        (
            "hil_common::scenario::fmu::MAX_FMU_RECORD",
            fmu::MAX_FMU_RECORD as f64,
        ),
        (
            "hil_common::scenario::fmu::MAX_FMU_SETTINGS",
            fmu::MAX_FMU_SETTINGS as f64,
        ),
        (
            "hil_common::config::read::MAX_CONFIG_FILE_BYTES",
            read::MAX_CONFIG_FILE_BYTES as f64,
        ),
        (
            "hil_common::config::read::MAX_TRAJECTORY_FILE_BYTES",
            read::MAX_TRAJECTORY_FILE_BYTES as f64,
        ),
        (
            "hil_monitor::record::MAX_RECORD_LEN",
            f64::from(hil_monitor::record::MAX_RECORD_LEN),
        ),
        (
            "hil_monitor::mcap_import::MAX_MCAP_RECORD_LEN",
            hil_monitor::mcap_import::MAX_MCAP_RECORD_LEN as f64,
        ),
        (
            "hil_common::seq::MAX_LOST_RANGES",
            seq::MAX_LOST_RANGES as f64,
        ),
        (
            "hil_common::histogram::DEFAULT_MAX_NS",
            histogram::DEFAULT_MAX_NS as f64,
        ),
        (
            "hil_common::launchfile::MAX_LAUNCH_WAIT_S",
            hil_common::launchfile::MAX_LAUNCH_WAIT_S,
        ),
        (
            "hil_controller::design::MAX_R0_RATIO",
            hil_controller::design::MAX_R0_RATIO,
        ),
    ])
    .into_iter()
    .map(|(k, v): (&str, f64)| (k.to_string(), v))
    .collect()
}

/// Constants of the `hil` binary's modules: (name, source file); the value is the literal
/// of `pub const NAME: T = LITERAL;` there.
const BIN_CONSTANTS: [(&str, &str); 5] = [
    ("MAX_SEEDS", "launch/src/cmd/paper.rs"),
    ("MAX_SPEED", "launch/src/cmd/replay/mod.rs"),
    ("MAX_WAIT_S", "launch/src/cmd/replay/mod.rs"),
    ("MAX_EVERY_S", "launch/src/cmd/soak.rs"),
    ("MAX_TIMEOUT_S", "launch/src/cmd/setpoint.rs"),
];

/// The Constant column's name of a [`BIN_CONSTANTS`] entry: `file: NAME`.
fn bin_key(name: &str, file: &str) -> String {
    format!("{file}: {name}")
}

fn literal_of(name: &str, file: &str) -> f64 {
    let text = std::fs::read_to_string(workspace().join(file)).expect(file);
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("pub const {name}:")))
        .unwrap_or_else(|| panic!("{file} has no `pub const {name}`"));
    let lit = line
        .split_once('=')
        .and_then(|(_, v)| v.trim().strip_suffix(';'))
        .unwrap_or_else(|| panic!("{file}: `{line}` is not `pub const {name}: T = LITERAL;`"));
    number(lit).unwrap_or_else(|| panic!("{file}: `{lit}` is not a literal"))
}

/// A number as written in Rust or in the README: `1_000`, `10,000.0`, `1 MiB` is not one.
fn number(s: &str) -> Option<f64> {
    s.trim().replace(['_', ','], "").parse().ok()
}

/// The rows of the table under `### Limits`: (limit column, constant column), the constant
/// without its backticks.
fn table() -> Vec<(String, String)> {
    let readme = std::fs::read_to_string(workspace().join("README.md")).expect("README.md");
    let section = readme
        .split_once("\n### Limits\n")
        .expect("README has a `### Limits` section")
        .1;
    let header = section
        .lines()
        .find(|l| l.starts_with('|'))
        .expect("the section has a table");
    let cols: Vec<&str> = header.split('|').map(str::trim).collect();
    let col = |name: &str| {
        cols.iter()
            .position(|c| *c == name)
            .unwrap_or_else(|| panic!("the table has no `{name}` column: {header}"))
    };
    let (limit, constant) = (col("Limit"), col("Constant"));
    section
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let name = cells[constant].trim_matches('`');
            (cells[limit].to_string(), name.to_string())
        })
        .collect()
}

#[test]
fn every_limit_in_the_readme_is_the_constant_in_the_code() {
    let mut code = constants();
    for (name, file) in BIN_CONSTANTS {
        code.insert(bin_key(name, file), literal_of(name, file));
    }
    let rows = table();
    assert!(rows.len() >= code.len(), "{rows:?}");
    for (limit, name) in &rows {
        let want = code.get(name.as_str()).unwrap_or_else(|| {
            panic!("the README's Limits table names `{name}`: add it to this test")
        });
        // The limit column starts with the number; a unit or a gloss may follow.
        let first = limit.split_whitespace().next().unwrap_or("");
        let got = number(first).unwrap_or_else(|| {
            panic!("row `{name}`: the limit `{limit}` does not start with a number")
        });
        assert_eq!(
            got, *want,
            "README Limits: `{name}` is {limit}, the code says {want}"
        );
    }
    for name in code.keys() {
        assert!(
            rows.iter().any(|(_, n)| n == name),
            "`{name}` has no row in the README's Limits table"
        );
    }
}

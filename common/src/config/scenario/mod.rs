//! Scenario files: what one run computes (model, law, tuning, plant, reference, events).
//!
//! A scenario is TOML. Every field has a paper default except the controller law, so that
//! `fig4.toml` is a dozen lines. [`Scenario::from_toml_str`] parses and validates; every
//! error names the file, the field and the bad value.
//!
//! Timing convention (the one of `docs/timing.md`): an event time `t` (seconds) takes
//! effect at the first sample `k` with `k·Ts >= t` (see [`tick_of`]).
//!
//! One file per table of the scenario: [`ModelSpec`] (`[model]`), [`ControllerSpec`]
//! (`[controller]`), [`PlantSpec`] (`[plant]`), [`ReferenceSpec`] and its schedule in ticks
//! (`[reference]`), [`Event`] and [`ExcitationSpec`] (`[[events]]`, `[excitation]`),
//! [`MonitorSpec`] (`[monitor]`); the
//! checks of all of them are in one place, `validate.rs`.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::config::error::ConfigError;

pub mod carma;
mod controller;
mod events;
pub mod fmu;
pub mod limits;
mod model;
mod monitor;
mod plant;
mod reference;
mod validate;

pub use carma::CarmaSpec;
pub use controller::{ControllerSpec, LawKind, Limits};
pub use events::{Event, ExcitationSpec};
pub use fmu::{FmuSpec, FmuValue, rebase_text};
pub use model::{ModelFile, ModelSpec};
pub use monitor::{
    DEFAULT_MIN_GOOD_FRACTION, DEFAULT_STALL_TOLERANCE_S, MAX_STALL_TOLERANCE_S, MonitorSpec,
    RecordFormat, metrics_addr_problem,
};
pub use plant::{
    CSTR_SETPOINT_RANGE, CstrParams, MAX_SUBSTEPS, OverrunPolicy, PlantKind, PlantSpec,
    SETPOINT_EDGE_FRACTION, WatchdogSpec,
};
pub use reference::{ReferenceSchedule, ReferenceSpec, Step, sample_time, tick_of};
pub use validate::near_edge;

/// Sampling period of the paper's CSTR design model, seconds (section 5).
pub const PAPER_TS: f64 = 0.3;

/// One run of the stack or of the offline simulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free-form name, used in reports.
    #[serde(default = "default_name")]
    pub name: String,
    /// Sampling period, seconds.
    #[serde(default = "default_ts")]
    pub ts: f64,
    /// Number of samples N to run (k = 0..N-1).
    #[serde(default = "default_samples")]
    pub samples: u64,
    /// Seed of the output-noise generator.
    #[serde(default)]
    pub seed: u64,
    /// Design model the controller is computed from (defaults to the paper's CSTR model).
    #[serde(default)]
    pub model: ModelSpec,
    /// Control law and tuning.
    pub controller: ControllerSpec,
    /// The plant (emulator parameters and initial state).
    #[serde(default)]
    pub plant: PlantSpec,
    /// Reference schedule.
    #[serde(default)]
    pub reference: ReferenceSpec,
    /// Disturbances, noise and parameter changes.
    #[serde(default)]
    pub events: Vec<Event>,
    /// Excitation for identification experiments (none by default).
    #[serde(default)]
    pub excitation: Option<ExcitationSpec>,
    /// The monitor's stall tolerance and what it serves live (`[monitor]`, e.g. the
    /// metrics endpoint).
    #[serde(default)]
    pub monitor: MonitorSpec,
}

fn default_name() -> String {
    "unnamed".into()
}
fn default_ts() -> f64 {
    PAPER_TS
}
fn default_samples() -> u64 {
    2000
}

impl Scenario {
    /// Parse and validate a TOML scenario; `origin` names the file in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let sc: Scenario = crate::config::error::from_toml(text, origin)?;
        sc.validate(origin)?;
        Ok(sc)
    }

    /// Read, parse and validate a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = crate::config::read::read_config(path, &origin)?;
        let mut sc = Self::from_toml_str(&text, &origin)?;
        sc.resolve_paths(path.parent().unwrap_or_else(|| Path::new("")));
        Ok(sc)
    }

    /// Make the files the scenario names (`plant.fmu.file`, `plant.carma.file`, the OPC UA plant's certificates and password file) relative
    /// to `base`, the directory of the scenario file, instead of the working directory.
    pub fn resolve_paths(&mut self, base: &Path) {
        if let Some(f) = &mut self.plant.fmu {
            f.resolve(base);
        }
        if let Some(c) = &mut self.plant.carma {
            c.resolve(base);
        }
        if let Some(o) = &mut self.plant.opcua {
            o.resolve(base);
        }
    }

    /// Time of sample k, seconds: k·Ts rounded to the nanosecond (so that 814 · 0.3 prints
    /// as 244.2). The simulator and the monitor both use it for the `t` column.
    pub fn time_of(&self, k: u64) -> f64 {
        sample_time(k, self.ts)
    }

    /// The reference schedule in ticks.
    pub fn reference_schedule(&self) -> ReferenceSchedule {
        ReferenceSchedule::new(&self.reference, self.ts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_outside_the_plants_setpoint_range_are_refused_and_near_its_edges_warned() {
        let sc = |extra: &str| {
            Scenario::from_toml_str(
                &format!("[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n{extra}"),
                "s.toml",
            )
        };
        // The built-in CSTR: [0, 6] by default; the standard reference 1 / 3 / 5 is inside.
        let ok = sc("").unwrap();
        assert_eq!(ok.plant.setpoint_range(), CSTR_SETPOINT_RANGE);
        assert!(ok.setpoint_warnings().is_empty());
        // A typo for 5.0 is refused naming the step, its value and the range.
        let e = sc("[reference]\nsteps = [{ t = 0.0, value = 1.0 }, { t = 9.0, value = 50.0 }]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("reference.steps[1].value") && e.contains("50") && e.contains("[0, 6]"),
            "{e}"
        );
        // Near the edge: warned, not refused.
        let near = sc("[reference]\nsteps = [{ t = 0.0, value = 5.9 }]\n").unwrap();
        let w = near.setpoint_warnings();
        assert!(w.len() == 1 && w[0].contains("upper edge"), "{w:?}");
        // A scenario may declare its own, inside x2_range.
        let wide = sc("[plant]\nsetpoint_range = [-1.0, 8.0]\n[reference]\nsteps = [{ t = 0.0, value = 7.0 }]\n")
            .unwrap();
        assert_eq!(wide.plant.setpoint_range(), [-1.0, 8.0]);
        let e = sc("[plant]\nsetpoint_range = [0.0, 80.0]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("plant.setpoint_range") && e.contains("x2_range"),
            "{e}"
        );
        let e = sc("[plant]\nsetpoint_range = [3.0, 1.0]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("plant.setpoint_range") && e.contains("low < high"),
            "{e}"
        );
        // Another plant kind defaults to its x2_range.
        let p = PlantSpec {
            kind: PlantKind::Modbus,
            x2_range: [-1.0, 9.0],
            ..PlantSpec::default()
        };
        assert_eq!(p.setpoint_range(), [-1.0, 9.0]);
    }

    #[test]
    fn sizes_past_their_limits_are_refused_when_the_scenario_is_read() {
        let sc = |extra: &str| {
            Scenario::from_toml_str(
                &format!("[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n{extra}"),
                "s.toml",
            )
        };
        let msg = |extra: &str| sc(extra).unwrap_err().to_string();
        // The monitor sized its index window from Ny: i64::MAX was a capacity overflow.
        assert!(sc("").is_ok());
        let big = |ny: &str| {
            Scenario::from_toml_str(
                &format!("[controller]\nlaw = \"uhpc\"\nny = {ny}\nlambda = 10\n"),
                "s.toml",
            )
            .unwrap_err()
            .to_string()
        };
        let e = big("9223372036854775807");
        assert!(
            e.contains("field `controller.ny` = 9223372036854775807: at most 1000000 (MAX_NY"),
            "{e}"
        );
        assert!(
            Scenario::from_toml_str(
                "[controller]\nlaw = \"uhpc\"\nny = 1000000\nlambda = 10\n",
                "s.toml"
            )
            .is_ok()
        );
        let e = Scenario::from_toml_str(
            "[controller]\nlaw = \"gpc\"\nny = 2000\nlambda = 1\n",
            "s.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("field `controller.nu` = 2000: at most 500")
                && e.contains("Nu defaults to Ny"),
            "{e}"
        );
        let e = msg("[model]\na = [1.0]\nb = [1.0]\nd = 101\n");
        assert!(
            e.contains("field `model.d` = 101: at most 100 (MAX_DELAY"),
            "{e}"
        );
        let a = vec!["0.0"; 21].join(", ");
        let e = msg(&format!("[model]\na = [1.0, {a}]\nb = [1.0]\n"));
        assert!(
            e.contains("field `model.a` = order 21 (22 coefficients): at most order 20"),
            "{e}"
        );
        let e = msg("[plant]\nkind = \"cstr-rk4\"\nsubsteps = 1001\n");
        assert!(
            e.contains("field `plant.substeps` = 1001: at most 1000 (MAX_SUBSTEPS"),
            "{e}"
        );
        assert!(sc("[plant]\nkind = \"cstr-rk4\"\nsubsteps = 1000\n").is_ok());
    }

    #[test]
    fn the_metrics_address_is_loopback_unless_allowed() {
        let head = "[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n";
        let sc = |m: &str| Scenario::from_toml_str(&format!("{head}[monitor]\n{m}\n"), "m.toml");
        let ok = sc("metrics = \"127.0.0.1:9464\"").unwrap();
        assert_eq!(
            ok.monitor.metrics_addr(),
            Some("127.0.0.1:9464".parse().unwrap())
        );
        let e = sc("metrics = \"0.0.0.0:9464\"").unwrap_err().to_string();
        assert!(
            e.contains("monitor.metrics") && e.contains("0.0.0.0:9464") && e.contains("loopback"),
            "{e}"
        );
        assert!(sc("metrics = \"0.0.0.0:9464\"\nmetrics_remote = true").is_ok());
        let e = sc("metrics = \"localhost\"").unwrap_err().to_string();
        assert!(
            e.contains("localhost") && e.contains("IP address and port"),
            "{e}"
        );
        assert!(
            sc("metric = \"127.0.0.1:1\"").is_err(),
            "unknown keys are refused"
        );
        let none = Scenario::from_toml_str(head, "m.toml").unwrap();
        assert_eq!(none.monitor.metrics_addr(), None);
    }

    #[test]
    fn the_good_fraction_defaults_to_a_half_and_is_a_fraction() {
        let head = "[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n";
        let sc = |m: &str| Scenario::from_toml_str(&format!("{head}[monitor]\n{m}\n"), "g.toml");
        let none = Scenario::from_toml_str(head, "g.toml").unwrap();
        assert_eq!(none.monitor.min_good_fraction(), DEFAULT_MIN_GOOD_FRACTION);
        assert_eq!(DEFAULT_MIN_GOOD_FRACTION, 0.5);
        for ok in ["0", "0.0", "0.9", "1.0"] {
            let s = sc(&format!("min_good_fraction = {ok}")).unwrap();
            assert_eq!(s.monitor.min_good_fraction(), ok.parse::<f64>().unwrap());
        }
        for bad in ["1.5", "-0.1", "nan", "inf"] {
            let e = sc(&format!("min_good_fraction = {bad}"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("g.toml")
                    && e.contains("field `monitor.min_good_fraction`")
                    && e.contains("at most 1"),
                "{bad}: {e}"
            );
        }
        let e = sc("min_good_fraction = \"half\"").unwrap_err().to_string();
        assert!(e.contains("monitor.min_good_fraction"), "{e}");
    }

    #[test]
    fn the_record_files_keep_samples_bin_and_take_mcap_on_request() {
        let head = "[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n";
        let sc = |m: &str| Scenario::from_toml_str(&format!("{head}[monitor]\n{m}\n"), "m.toml");
        assert!(
            !Scenario::from_toml_str(head, "m.toml")
                .unwrap()
                .monitor
                .records_mcap()
        );
        assert!(!sc("record = [\"bin\"]").unwrap().monitor.records_mcap());
        assert!(
            sc("record = [\"bin\", \"mcap\"]")
                .unwrap()
                .monitor
                .records_mcap()
        );
        for bad in ["[\"mcap\"]", "[]", "[\"bin\", \"bin\"]"] {
            let e = sc(&format!("record = {bad}")).unwrap_err().to_string();
            assert!(e.contains("monitor.record") && e.contains("\"bin\""), "{e}");
        }
        assert!(sc("record = [\"bin\", \"csv\"]").is_err(), "unknown format");
    }

    #[test]
    fn minimal_scenario_takes_paper_defaults() {
        let sc = Scenario::from_toml_str(
            "[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n",
            "x.toml",
        )
        .unwrap();
        assert_eq!(sc.model, ModelSpec::default());
        assert_eq!(sc.samples, 2000);
        assert_eq!(sc.ts, 0.3);
    }

    #[test]
    fn a_modbus_plant_needs_its_table_and_only_it_takes_one() {
        let head = "[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n";
        let e = Scenario::from_toml_str(&format!("{head}[plant]\nkind = \"modbus\"\n"), "m.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.toml: field `plant.modbus` = (missing)"),
            "{e}"
        );
        let map = "[plant.modbus]\nhost = \"127.0.0.1\"\nport = 5020\ntimeout_ms = 20\n\
                   backoff_initial_ms = 50\nbackoff_max_ms = 1000\nu_min = -2.0\nu_max = 8.0\n\
                   y = { kind = \"input\", address = 0, type = \"f32\" }\n\
                   u = { kind = \"holding\", address = 0, type = \"f32\" }\n\
                   heartbeat = { kind = \"holding\", address = 10 }\n";
        let sc = Scenario::from_toml_str(
            &format!("{head}[plant]\nkind = \"modbus\"\n{map}"),
            "m.toml",
        )
        .unwrap();
        assert_eq!(sc.plant.kind, PlantKind::Modbus);
        assert!(!sc.plant.kind.is_emulated());
        assert_eq!(sc.plant.modbus.as_ref().unwrap().port, 5020);
        let e = Scenario::from_toml_str(&format!("{head}{map}"), "m.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`plant.modbus`") && e.contains("\"cstr\""),
            "{e}"
        );
        let e = Scenario::from_toml_str(
            &format!(
                "{head}[plant]\nkind = \"modbus\"\n{}",
                map.replace(
                    "type = \"f32\" }\nheartbeat",
                    "type = \"f32\", scale = 0.0 }\nheartbeat"
                )
            ),
            "m.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("field `plant.modbus.u.scale` = 0"), "{e}");
    }

    #[test]
    fn errors_name_file_field_and_value() {
        let e = Scenario::from_toml_str("[controller]\nlaw = \"uhpc\"\nny = 0\n", "bad.toml")
            .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("bad.toml") && msg.contains("controller.ny") && msg.contains('0'),
            "{msg}"
        );
        let e = Scenario::from_toml_str("[controller]\nlaw = \"uhpc\"\nlambda = -1\n", "bad.toml")
            .unwrap_err();
        assert!(e.to_string().contains("controller.lambda") && e.to_string().contains("-1"));
        let e = Scenario::from_toml_str("[controller]\nlaw = \"fuzzy\"\n", "bad.toml").unwrap_err();
        assert!(e.to_string().contains("fuzzy"), "{e}");
        let e = Scenario::from_toml_str(
            "[controller]\nlaw = \"gpc\"\n[model]\na = [2.0, 1.0]\nb = [1.0]\n",
            "m.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("model.a[0]"), "{e}");
        let e = Scenario::from_toml_str(
            "samples = 10\ntypo = 1\n[controller]\nlaw = \"gpc\"\n",
            "t.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("typo"), "{e}");
    }
}

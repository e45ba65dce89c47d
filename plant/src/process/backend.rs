//! What the plant process needs of a backend beyond [`PlantBackend`]: its log lines and its
//! exit report.

use std::path::Path;

use crate::carma::CarmaPlant;
use crate::fmu::{FmuPlant, REPORT_FILE};
use crate::modbus::ModbusPlant;
use crate::opcua::OpcuaPlant;
use crate::{Emulator, PlantBackend};

/// Why a backend's exit report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum FinishError {
    /// A file or directory of the report could not be written.
    #[error("{path}: {source}")]
    Write {
        /// The path that failed.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// A backend the plant process can run.
pub trait ProcessBackend: PlantBackend {
    /// Lines for the process log (connection events) since the last call.
    fn log(&mut self) -> Vec<String> {
        Vec::new()
    }
    /// Print the exit summary to stdout and write its files into `out`.
    fn finish(&self, out: Option<&Path>) -> Result<(), FinishError> {
        let _ = out;
        Ok(())
    }
}

impl ProcessBackend for Emulator {}

impl ProcessBackend for CarmaPlant {}

/// Print a report's lines and write it as JSON to `out/file`.
fn write_report<T: serde::Serialize>(
    text: &str,
    report: &T,
    out: Option<&Path>,
    file: &str,
) -> Result<(), FinishError> {
    for line in text.lines() {
        println!("hil-plant: {line}");
    }
    if let Some(dir) = out {
        let write_err = |path: &Path, source| FinishError::Write {
            path: path.display().to_string(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(|e| write_err(dir, e))?;
        let path = dir.join(file);
        let text = serde_json::to_string_pretty(report).expect("the report serializes") + "\n";
        std::fs::write(&path, text).map_err(|e| write_err(&path, e))?;
    }
    Ok(())
}

impl ProcessBackend for ModbusPlant {
    fn log(&mut self) -> Vec<String> {
        self.take_log()
    }

    fn finish(&self, out: Option<&Path>) -> Result<(), FinishError> {
        let report = self.report();
        write_report(&report.to_text(), &report, out, "modbus.json")
    }
}

impl ProcessBackend for OpcuaPlant {
    fn log(&mut self) -> Vec<String> {
        self.take_log()
    }

    fn finish(&self, out: Option<&Path>) -> Result<(), FinishError> {
        let report = self.report();
        write_report(&report.to_text(), &report, out, crate::opcua::REPORT_FILE)
    }
}

impl ProcessBackend for FmuPlant {
    fn finish(&self, out: Option<&Path>) -> Result<(), FinishError> {
        let report = self.report();
        let s = &report.plant_step_us;
        println!(
            "hil-plant: fmu {} (FMI {}, {}): plant step p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs over {} ticks; {} slower than the period",
            report.info.model_name,
            report.info.fmi_version,
            report.info.sha256.get(..12).unwrap_or(""),
            s.p50,
            s.p99,
            s.max,
            s.count,
            report.steps_slower_than_period
        );
        write_report("", &report, out, REPORT_FILE)
    }
}

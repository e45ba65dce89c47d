//! The run directory: `runs/<id>/` (id = UTC date-time + pid) or `--out DIR`.
//!
//! A `--out` directory that holds a previous run's files is cleared of them first
//! ([`create`]): two runs' files never mix (a previous run's `samples.mcap`, say, beside the
//! new `samples.bin`). Only the files a run writes are removed ([`RUN_FILES`], and the copy
//! of a launch file the previous run was started from); whatever else is there stays, such
//! as the soak's `soak-scenario.toml` and `device.log`, written before its run starts, or a
//! file of the user's. The inputs of the new run are never removed (`hil run DIR/run.toml
//! --out DIR` runs the previous run again in its own directory).

use std::path::{Path, PathBuf};

use anyhow::Context;
use hil_common::utc::UtcDateTime;

/// The files of a run directory written by `hil run`, its processes and what it merges
/// after them; a run directory that holds any of them holds a previous run.
pub const RUN_FILES: &[&str] = &[
    "scenario.toml",
    "run.toml",
    "monitor.log",
    "controller.log",
    "plant.log",
    "bridge.log",
    "report.json",
    "report.md",
    "trajectory.csv",
    "trajectory.svg",
    "latency.svg",
    "samples.bin",
    "samples.json",
    "samples.mcap",
    "modbus.json",
    "opcua.json",
    "fmu.json",
    "fmu_outputs.csv",
    "bridge.json",
    hil_monitor::output::RESERVE_FILE,
];

/// A run directory, made or cleared for a new run.
#[derive(Debug)]
pub struct RunDir {
    /// Its absolute path.
    pub path: PathBuf,
    /// The previous run's files removed from it, by name (empty: it held none).
    pub cleared: Vec<String>,
}

/// `YYYYmmdd-HHMMSS-<pid>`, UTC.
pub fn run_id() -> String {
    format!("{}-{}", UtcDateTime::now().compact(), std::process::id())
}

/// Create the run directory (`out`, or `runs/<id>/` under the current directory), remove
/// the files of a previous run from it except `inputs` (the new run's launch file and
/// scenario), and return its absolute path with what was removed.
pub fn create(out: Option<&Path>, inputs: &[&Path]) -> anyhow::Result<RunDir> {
    let dir = match out {
        Some(d) => d.to_path_buf(),
        None => PathBuf::from("runs").join(run_id()),
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create the run directory {}", dir.display()))?;
    let path = dir
        .canonicalize()
        .with_context(|| format!("cannot resolve {}", dir.display()))?;
    let cleared = clear_previous_run(&path, inputs)?;
    Ok(RunDir { path, cleared })
}

/// The files of a previous run in `dir`: those of [`RUN_FILES`] that exist, and, when there
/// is any, the top-level `*.toml` launch files besides them (the copy of the launch file the
/// previous run was started from), sorted by name.
pub fn previous_run_files(dir: &Path) -> Vec<String> {
    let mut found: Vec<String> = RUN_FILES
        .iter()
        .filter(|f| dir.join(f).symlink_metadata().is_ok())
        .map(|f| f.to_string())
        .collect();
    if found.is_empty() {
        return found;
    }
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let is_file = e.file_type().is_ok_and(|t| t.is_file());
            if is_file
                && name.ends_with(".toml")
                && !found.contains(&name)
                && std::fs::read_to_string(e.path())
                    .is_ok_and(|t| hil_common::launchfile::looks_like_launch_file(&t))
            {
                found.push(name);
            }
        }
    }
    found.sort();
    found
}

/// Remove the files of a previous run from `dir` (see [`previous_run_files`]), never one
/// of `inputs`; returns the names removed. A file that cannot be removed is an error naming
/// it: the new run would mix with it.
pub fn clear_previous_run(dir: &Path, inputs: &[&Path]) -> anyhow::Result<Vec<String>> {
    let inputs: Vec<PathBuf> = inputs
        .iter()
        .filter_map(|p| p.canonicalize().ok())
        .collect();
    let mut removed = Vec::new();
    for name in previous_run_files(dir) {
        let p = dir.join(&name);
        if p.canonicalize().is_ok_and(|c| inputs.contains(&c)) {
            continue;
        }
        std::fs::remove_file(&p).with_context(|| {
            format!(
                "cannot remove {}, a file of the previous run in the run directory (the new run's files would mix with it): remove it or choose another --out",
                p.display()
            )
        })?;
        removed.push(name);
    }
    Ok(removed)
}

/// Make the copy `copy` of the scenario `original` name its FMU (a relative
/// `plant.fmu.file`) by an absolute path, since the copy lives in the run directory.
pub fn rebase_scenario_copy(copy: &Path, original: &Path) -> anyhow::Result<()> {
    let text =
        std::fs::read_to_string(copy).with_context(|| format!("cannot read {}", copy.display()))?;
    let base = original.parent().unwrap_or_else(|| Path::new(""));
    if let Some(rebased) = hil_common::scenario::rebase_text(&text, base) {
        std::fs::write(copy, rebased)
            .with_context(|| format!("cannot write {}", copy.display()))?;
    }
    Ok(())
}

/// Copy `src` into `dir` as `name`; returns the copy's path. A `src` that is that very file
/// (a run started from the run directory's own files) is left as it is.
pub fn copy_in(dir: &Path, src: &Path, name: &str) -> anyhow::Result<PathBuf> {
    let dst = dir.join(name);
    if let (Ok(a), Ok(b)) = (src.canonicalize(), dst.canonicalize())
        && a == b
    {
        return Ok(dst);
    }
    std::fs::copy(src, &dst)
        .with_context(|| format!("cannot copy {} to {}", src.display(), dst.display()))?;
    Ok(dst)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hil-run-dir-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_previous_run_is_cleared_but_other_files_and_the_inputs_stay() {
        let d = scratch("clear");
        let launch = "stack = \"rig\"\nscenario = \"scenario.toml\"\n";
        for (f, text) in [
            ("report.json", "{}"),
            ("samples.bin", ""),
            ("samples.mcap", ""),
            (".report-reserve", ""),
            ("run.toml", launch),
            ("scenario.toml", "[controller]\nlaw = \"mv\"\n"),
            ("rig1.toml", launch),
            ("soak-scenario.toml", "[controller]\nlaw = \"mv\"\n"),
            ("device.log", "x"),
            ("notes.txt", "mine"),
        ] {
            std::fs::write(d.join(f), text).unwrap();
        }
        std::fs::create_dir_all(d.join("plots")).unwrap();
        // `hil run d/run.toml --out d`: its launch file and scenario are the new run's.
        let (run, sc) = (d.join("run.toml"), d.join("scenario.toml"));
        let cleared = clear_previous_run(&d, &[&run, &sc]).unwrap();
        assert_eq!(
            cleared,
            [
                ".report-reserve",
                "report.json",
                "rig1.toml",
                "samples.bin",
                "samples.mcap"
            ]
        );
        for kept in [
            "run.toml",
            "scenario.toml",
            "soak-scenario.toml",
            "device.log",
            "notes.txt",
            "plots",
        ] {
            assert!(d.join(kept).exists(), "{kept} was removed");
        }
        // Without the inputs protected, the previous run's launch and scenario go too.
        assert_eq!(
            clear_previous_run(&d, &[]).unwrap(),
            ["run.toml", "scenario.toml"]
        );
        // A directory without a run's file is no previous run: its launch files stay.
        std::fs::write(d.join("rig2.toml"), launch).unwrap();
        assert!(previous_run_files(&d).is_empty());
        assert!(clear_previous_run(&d, &[]).unwrap().is_empty());
        assert!(d.join("rig2.toml").is_file());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_new_directory_is_made_and_a_file_copied_onto_itself_is_kept() {
        let d = scratch("make");
        let out = d.join("a/b");
        let r = create(Some(&out), &[]).unwrap();
        assert!(r.path.is_absolute() && r.path.is_dir() && r.cleared.is_empty());
        let sc = r.path.join("scenario.toml");
        std::fs::write(&sc, "name = \"x\"\n").unwrap();
        copy_in(&r.path, &sc, "scenario.toml").unwrap();
        assert_eq!(std::fs::read_to_string(&sc).unwrap(), "name = \"x\"\n");
        let again = create(Some(&out), &[&sc]).unwrap();
        assert!(again.cleared.is_empty(), "{:?}", again.cleared);
        std::fs::remove_dir_all(&d).unwrap();
    }
}

//! The argument list `hil run` gives a process of the stack, built once for the launcher
//! (`stack::StackRun::args_of`) and for the checks before the start (`preflight`).
//!
//! A process of hil's gets `--scenario FILE --stack NAME`, then `--out DIR` and the time
//! flags (monitor and plant), its real-time settings as flags (`--rt ...`, see
//! `LaunchFile::rt_settings`) and the launch file's `args`. A `command` process gets its own
//! leading arguments, then `--scenario`, `--stack`, `--out` (plant and monitor) and the time
//! flags for every role, and no real-time flags: they are applied to it before exec.

use std::path::Path;

use hil_common::launchfile::{LaunchFile, ProcessSpec, Role};
use hil_common::rt::RtTable;

/// The arguments of `spec` (without the program) for scenario file `scenario`, stack
/// argument `stack` (`rig` or `rig@host`) and run directory `out`.
pub fn process_args(
    launch: &LaunchFile,
    spec: &ProcessSpec,
    scenario: &Path,
    stack: &str,
    out: &Path,
) -> anyhow::Result<Vec<String>> {
    let hil = spec.binary.is_hil();
    let mut a: Vec<String> = spec.binary.leading_args().to_vec();
    a.extend([
        "--scenario".to_string(),
        scenario.display().to_string(),
        "--stack".into(),
        stack.into(),
    ]);
    if spec.role != Role::Controller {
        a.push("--out".into());
        a.push(out.display().to_string());
    }
    if spec.role != Role::Controller || !hil {
        a.extend(launch.time.flags());
    }
    if hil {
        let rt = launch
            .rt_settings(spec.role, &RtTable::default())
            .map_err(|e| anyhow::anyhow!("{}: real-time settings: {e}", spec.role.as_str()))?;
        a.extend(rt.to_args());
        a.extend(spec.args.iter().cloned());
    }
    Ok(a)
}

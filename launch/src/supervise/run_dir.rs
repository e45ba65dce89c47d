//! The run directory: `runs/<id>/` (id = UTC date-time + pid) or `--out DIR`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use hil_common::utc::UtcDateTime;

/// `YYYYmmdd-HHMMSS-<pid>`, UTC.
pub fn run_id() -> String {
    format!("{}-{}", UtcDateTime::now().compact(), std::process::id())
}

/// Create the run directory (`out`, or `runs/<id>/` under the current directory) and return
/// its absolute path.
pub fn create(out: Option<&Path>) -> anyhow::Result<PathBuf> {
    let dir = match out {
        Some(d) => d.to_path_buf(),
        None => PathBuf::from("runs").join(run_id()),
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create the run directory {}", dir.display()))?;
    dir.canonicalize()
        .with_context(|| format!("cannot resolve {}", dir.display()))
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

/// Copy `src` into `dir` as `name`; returns the copy's path.
pub fn copy_in(dir: &Path, src: &Path, name: &str) -> anyhow::Result<PathBuf> {
    let dst = dir.join(name);
    std::fs::copy(src, &dst)
        .with_context(|| format!("cannot copy {} to {}", src.display(), dst.display()))?;
    Ok(dst)
}

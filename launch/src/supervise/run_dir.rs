//! The run directory: `runs/<id>/` (id = UTC date-time + pid) or `--out DIR`.

use std::path::{Path, PathBuf};

use anyhow::Context;

/// `YYYYmmdd-HHMMSS-<pid>`, UTC.
pub fn run_id() -> String {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as libc::time_t)
        .unwrap_or(0);
    // SAFETY: gmtime_r writes into the zeroed tm we own.
    let tm = unsafe {
        let mut tm: libc::tm = std::mem::zeroed();
        libc::gmtime_r(&now, &mut tm);
        tm
    };
    format!(
        "{:04}{:02}{:02}-{:02}{:02}{:02}-{}",
        tm.tm_year + 1900,
        tm.tm_mon + 1,
        tm.tm_mday,
        tm.tm_hour,
        tm.tm_min,
        tm.tm_sec,
        std::process::id()
    )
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

/// Copy `src` into `dir` as `name`; returns the copy's path.
pub fn copy_in(dir: &Path, src: &Path, name: &str) -> anyhow::Result<PathBuf> {
    let dst = dir.join(name);
    std::fs::copy(src, &dst)
        .with_context(|| format!("cannot copy {} to {}", src.display(), dst.display()))?;
    Ok(dst)
}

//! Reading the files a user names, within a size limit: a file past its limit is refused
//! with its size and the limit before its text is held in memory.

use std::io::Read;
use std::path::Path;

use crate::config::error::ConfigError;

/// Largest configuration file: scenario, launch file, model file, Modbus map, bytes
/// (1 MiB; the shipped ones are under 4 KiB).
pub const MAX_CONFIG_FILE_BYTES: u64 = 1 << 20;

/// Largest `trajectory.csv` that `hil identify` reads, bytes (64 MiB: about 1.3 million
/// rows of shortest-round-trip floats; the rows are held in memory for the fit).
pub const MAX_TRAJECTORY_FILE_BYTES: u64 = 64 << 20;

/// The text of `path` (named `origin` in errors) if it has at most `limit` bytes; `what`
/// names the limit's constant in the refusal.
pub fn read_text(
    path: &Path,
    origin: &str,
    limit: u64,
    what: &'static str,
) -> Result<String, ConfigError> {
    let f = std::fs::File::open(path).map_err(|e| ConfigError::io(origin, &e))?;
    let too_large = |size: u64| ConfigError::TooLarge {
        file: origin.into(),
        size,
        limit,
        what,
    };
    if let Ok(m) = f.metadata()
        && m.is_file()
        && m.len() > limit
    {
        return Err(too_large(m.len()));
    }
    // Not a regular file (a pipe), or one that grows while read: read one byte past the
    // limit at most.
    let mut text = String::new();
    f.take(limit + 1)
        .read_to_string(&mut text)
        .map_err(|e| ConfigError::io(origin, &e))?;
    if text.len() as u64 > limit {
        return Err(too_large(text.len() as u64));
    }
    Ok(text)
}

/// [`read_text`] with [`MAX_CONFIG_FILE_BYTES`].
pub fn read_config(path: &Path, origin: &str) -> Result<String, ConfigError> {
    read_text(path, origin, MAX_CONFIG_FILE_BYTES, "MAX_CONFIG_FILE_BYTES")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_past_the_limit_is_refused_with_its_size_and_the_limit() {
        let dir = std::env::temp_dir().join(format!("hil-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("big.toml");
        std::fs::write(&p, vec![b'#'; 101]).unwrap();
        let e = read_text(&p, "big.toml", 100, "LIMIT")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "big.toml: 101 bytes: at most 100 bytes (LIMIT)");
        assert_eq!(read_text(&p, "big.toml", 101, "LIMIT").unwrap().len(), 101);
        let e = read_config(&dir.join("none.toml"), "none.toml").unwrap_err();
        assert!(matches!(e, ConfigError::Io { .. }), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! The `.fmu` archive: a zip with `modelDescription.xml` (embedded in this crate) and the
//! shared library under `binaries/<platform>/hil_cstr.so`, and the look-up of the shared
//! library cargo built.

use std::fmt;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::MODEL_IDENTIFIER;

/// The file name cargo gives this crate's cdylib on Linux.
pub const SHARED_LIBRARY_NAME: &str = "libhil_fmu_cstr.so";

/// Which FMI standard an archive is packed for. Both use the same shared library.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FmiVersion {
    /// FMI 2.0 co-simulation (`binaries/linux64/`).
    Fmi2,
    /// FMI 3.0 co-simulation (`binaries/x86_64-linux/`).
    Fmi3,
}

impl FmiVersion {
    /// The `modelDescription.xml` of this version (`fmu-cstr/fmi2/` or `fmu-cstr/fmi3/`).
    pub fn model_description(self) -> &'static str {
        match self {
            FmiVersion::Fmi2 => include_str!("../fmi2/modelDescription.xml"),
            FmiVersion::Fmi3 => include_str!("../fmi3/modelDescription.xml"),
        }
    }

    /// The platform folder under `binaries/`: FMI 2.0's `linux64`, FMI 3.0's platform tuple
    /// `x86_64-linux`.
    pub fn platform(self) -> &'static str {
        match self {
            FmiVersion::Fmi2 => "linux64",
            FmiVersion::Fmi3 => "x86_64-linux",
        }
    }

    /// The shared library's path inside the archive.
    pub fn binary_entry(self) -> String {
        format!("binaries/{}/{MODEL_IDENTIFIER}.so", self.platform())
    }
}

impl fmt::Display for FmiVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FmiVersion::Fmi2 => "2.0",
            FmiVersion::Fmi3 => "3.0",
        })
    }
}

impl FromStr for FmiVersion {
    type Err = String;

    /// `2`, `2.0`, `fmi2` (any case) and the same for 3.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "2" | "2.0" | "fmi2" => Ok(FmiVersion::Fmi2),
            "3" | "3.0" | "fmi3" => Ok(FmiVersion::Fmi3),
            _ => Err(format!("unknown FMI version {s:?} (expected 2 or 3)")),
        }
    }
}

/// Why [`pack`] failed.
#[derive(Debug, thiserror::Error)]
pub enum PackError {
    /// The shared library could not be read.
    #[error("cannot read the shared library {path}: {source}")]
    ReadLibrary {
        /// The library's path.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// The file is not an x86-64 ELF shared object (the platforms the archive declares).
    #[error("{path} is not an x86-64 Linux shared library (ELF ET_DYN, EM_X86_64): {why}")]
    NotX86_64So {
        /// The library's path.
        path: PathBuf,
        /// What is wrong with it.
        why: &'static str,
    },
    /// The library does not export this FMU's functions (another crate's library?).
    #[error("{path} does not export {symbol}: not the hil-fmu-cstr library")]
    NotTheFmu {
        /// The library's path.
        path: PathBuf,
        /// A symbol it lacks.
        symbol: &'static str,
    },
    /// Writing or renaming the archive failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The path written.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// The zip writer failed.
    #[error("cannot write the zip archive {path}: {source}")]
    Zip {
        /// The path written.
        path: PathBuf,
        /// The zip error.
        source: zip::result::ZipError,
    },
}

/// Check the ELF header of `bytes`: 64-bit, little-endian, shared object, x86-64.
fn check_elf(bytes: &[u8]) -> Result<(), &'static str> {
    let header = bytes.get(..20).ok_or("shorter than an ELF header")?;
    if header[..4] != *b"\x7fELF" {
        return Err("no ELF magic");
    }
    if header[4] != 2 || header[5] != 1 {
        return Err("not 64-bit little-endian");
    }
    if u16::from_le_bytes([header[16], header[17]]) != 3 {
        return Err("not a shared object (e_type != ET_DYN)");
    }
    if u16::from_le_bytes([header[18], header[19]]) != 62 {
        return Err("not x86-64 (e_machine != EM_X86_64)");
    }
    Ok(())
}

/// Write the `.fmu` archive of `version` to `out`: `modelDescription.xml` (embedded in this
/// crate) and `shared_library` as `binaries/linux64/hil_cstr.so` (FMI 2.0) or
/// `binaries/x86_64-linux/hil_cstr.so` (FMI 3.0), deflated.
///
/// `shared_library` is this crate's cdylib ([`shared_library_next_to`] finds it); it is
/// checked to be an x86-64 ELF shared object exporting `fmi2DoStep` and `fmi3DoStep`. The
/// archive is written beside `out` under a temporary name and renamed over it, so `out` is
/// either the complete new archive or untouched. Entries carry the zip epoch (1980-01-01) as
/// their time, so the same library packs to the same bytes.
pub fn pack(version: FmiVersion, shared_library: &Path, out: &Path) -> Result<(), PackError> {
    let library = fs::read(shared_library).map_err(|source| PackError::ReadLibrary {
        path: shared_library.to_path_buf(),
        source,
    })?;
    check_elf(&library).map_err(|why| PackError::NotX86_64So {
        path: shared_library.to_path_buf(),
        why,
    })?;
    for symbol in ["fmi2DoStep", "fmi3DoStep"] {
        let mut needle = symbol.as_bytes().to_vec();
        needle.push(0);
        if !library.windows(needle.len()).any(|w| w == needle) {
            return Err(PackError::NotTheFmu {
                path: shared_library.to_path_buf(),
                symbol,
            });
        }
    }
    let file_name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "fmu".into());
    let tmp = out.with_file_name(format!(".{file_name}.{}.tmp", std::process::id()));
    let written = write_archive(version, &library, &tmp).and_then(|()| {
        fs::rename(&tmp, out).map_err(|source| PackError::Write {
            path: out.to_path_buf(),
            source,
        })
    });
    if written.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    written
}

fn write_archive(version: FmiVersion, library: &[u8], path: &Path) -> Result<(), PackError> {
    let io_err = |source| PackError::Write {
        path: path.to_path_buf(),
        source,
    };
    let zip_err = |source| PackError::Zip {
        path: path.to_path_buf(),
        source,
    };
    let file = File::create(path).map_err(io_err)?;
    let mut zip = ZipWriter::new(BufWriter::new(file));
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default());
    zip.start_file("modelDescription.xml", options.unix_permissions(0o644))
        .map_err(zip_err)?;
    zip.write_all(version.model_description().as_bytes())
        .map_err(io_err)?;
    zip.start_file(version.binary_entry(), options.unix_permissions(0o755))
        .map_err(zip_err)?;
    zip.write_all(library).map_err(io_err)?;
    let mut writer = zip.finish().map_err(zip_err)?;
    writer.flush().map_err(io_err)?;
    writer
        .into_inner()
        .map_err(|e| io_err(e.into_error()))?
        .sync_all()
        .map_err(io_err)
}

/// This crate's shared library (`libhil_fmu_cstr.so`) in `exe_dir` or in `exe_dir/deps/`,
/// the newer of the two when both exist.
///
/// Cargo writes the cdylib to `target/<profile>/deps/libhil_fmu_cstr.so` whenever it builds
/// this crate (also as a dependency of another workspace crate, such as the `hil` CLI, and
/// for this crate's integration tests), and copies it up to
/// `target/<profile>/libhil_fmu_cstr.so` only when the crate itself is built
/// (`cargo build -p hil-fmu-cstr`, `cargo build --workspace`). So `hil` passes the directory
/// it runs from (`target/<profile>/`), an integration test its own (`target/<profile>/deps/`);
/// the copy that was uplifted once and not since is older than the one in `deps/`, and the
/// newer wins. `cargo install` installs binaries only, never this library.
pub fn shared_library_next_to(exe_dir: &Path) -> Option<PathBuf> {
    [
        exe_dir.join(SHARED_LIBRARY_NAME),
        exe_dir.join("deps").join(SHARED_LIBRARY_NAME),
    ]
    .into_iter()
    .filter(|p| p.is_file())
    .max_by_key(|p| fs::metadata(p).and_then(|m| m.modified()).ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_parse_and_name_their_platforms() {
        assert_eq!("3".parse(), Ok(FmiVersion::Fmi3));
        assert_eq!("FMI2".parse(), Ok(FmiVersion::Fmi2));
        assert_eq!("2.0".parse(), Ok(FmiVersion::Fmi2));
        assert!("4".parse::<FmiVersion>().is_err());
        assert_eq!(
            FmiVersion::Fmi2.binary_entry(),
            "binaries/linux64/hil_cstr.so"
        );
        assert_eq!(
            FmiVersion::Fmi3.binary_entry(),
            "binaries/x86_64-linux/hil_cstr.so"
        );
    }

    #[test]
    fn a_file_that_is_not_the_fmu_library_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let fake = dir.path().join("libfake.so");
        fs::write(&fake, b"not an elf file at all, just text").unwrap();
        let out = dir.path().join("x.fmu");
        let err = pack(FmiVersion::Fmi2, &fake, &out).unwrap_err();
        assert!(matches!(err, PackError::NotX86_64So { .. }), "{err}");
        assert!(!out.exists());
        let mut elf = b"\x7fELF\x02\x01\x01\0\0\0\0\0\0\0\0\0\x03\0\x3e\0".to_vec();
        elf.extend_from_slice(b"fmi2DoStep\0");
        fs::write(&fake, &elf).unwrap();
        let err = pack(FmiVersion::Fmi2, &fake, &out).unwrap_err();
        assert!(
            matches!(
                err,
                PackError::NotTheFmu {
                    symbol: "fmi3DoStep",
                    ..
                }
            ),
            "{err}"
        );
        let missing = pack(FmiVersion::Fmi3, &dir.path().join("nope.so"), &out).unwrap_err();
        assert!(
            matches!(missing, PackError::ReadLibrary { .. }),
            "{missing}"
        );
        assert_eq!(
            fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temporary left"
        );
    }

    #[test]
    fn the_library_is_found_in_the_directory_or_its_deps() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(shared_library_next_to(dir.path()), None);
        fs::create_dir(dir.path().join("deps")).unwrap();
        let in_deps = dir.path().join("deps").join(SHARED_LIBRARY_NAME);
        fs::write(&in_deps, b"x").unwrap();
        assert_eq!(shared_library_next_to(dir.path()), Some(in_deps.clone()));
        let beside = dir.path().join(SHARED_LIBRARY_NAME);
        fs::write(&beside, b"x").unwrap();
        let old = std::time::SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1);
        File::options()
            .write(true)
            .open(&beside)
            .unwrap()
            .set_modified(old)
            .unwrap();
        assert_eq!(shared_library_next_to(dir.path()), Some(in_deps));
        fs::remove_file(dir.path().join("deps").join(SHARED_LIBRARY_NAME)).unwrap();
        assert_eq!(shared_library_next_to(dir.path()), Some(beside));
    }
}

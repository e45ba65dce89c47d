//! The `.fmu` archive: checked, then unpacked into a private directory that is removed
//! when the [`Unpacked`] is dropped.
//!
//! Every entry is checked before a byte is written: its name (no `..` component, no
//! absolute path, no drive letter, no NUL), its kind (no symbolic links), the number of
//! entries ([`MAX_FMU_ENTRIES`]) and the bytes it unpacks to, declared and actually
//! inflated ([`MAX_FMU_UNPACKED_BYTES`] in all, so that a zip bomb stops at the limit). The
//! directory is created with mode 0700 under the system's temporary directory.

use std::io::Read;
use std::path::{Component, Path, PathBuf};

use sha2::{Digest, Sha256};

use super::description::{DescriptionError, ModelDescription};

/// Largest `.fmu` file, bytes (512 MiB).
pub const MAX_FMU_FILE_BYTES: u64 = 512 << 20;
/// Most entries in an `.fmu` archive.
pub const MAX_FMU_ENTRIES: usize = 10_000;
/// Most bytes an `.fmu` archive unpacks to, all entries together (1 GiB).
pub const MAX_FMU_UNPACKED_BYTES: u64 = 1 << 30;
/// Largest `modelDescription.xml`, bytes (16 MiB).
pub const MAX_MODEL_DESCRIPTION_BYTES: u64 = 16 << 20;

/// Start of an unpack directory's name under the temporary directory, followed by the pid of
/// the process that unpacked it: `hil-fmu-<pid>-XXXXXX`.
pub const UNPACK_PREFIX: &str = "hil-fmu-";

/// Remove the unpack directories whose process is gone: a plant that died by a signal (a
/// crash inside the FMU, the hang guard's abort, SIGKILL) ran no destructor. Returns what
/// was removed. `hil run` calls it when a run ends.
pub fn remove_stale_unpack_dirs() -> Vec<PathBuf> {
    let mut removed = Vec::new();
    let Ok(rd) = std::fs::read_dir(std::env::temp_dir()) else {
        return removed;
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name
            .strip_prefix(UNPACK_PREFIX)
            .and_then(|r| r.split_once('-'))
            .and_then(|(pid, _)| pid.parse::<i32>().ok())
        else {
            continue;
        };
        // SAFETY: kill with signal 0 only checks whether the process exists.
        let gone = unsafe { libc::kill(pid, 0) } != 0
            && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH);
        if gone && std::fs::remove_dir_all(e.path()).is_ok() {
            removed.push(e.path());
        }
    }
    removed
}

/// Why an `.fmu` archive was refused.
#[derive(Debug, thiserror::Error)]
pub enum ArchiveError {
    /// The file cannot be opened or read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The archive.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is larger than [`MAX_FMU_FILE_BYTES`].
    #[error("{path}: {size} bytes: at most {MAX_FMU_FILE_BYTES} bytes (MAX_FMU_FILE_BYTES)")]
    TooLarge {
        /// The archive.
        path: String,
        /// Its size, bytes.
        size: u64,
    },
    /// Not a zip archive.
    #[error("{path}: not an FMU: not a zip archive ({reason})")]
    NotZip {
        /// The archive.
        path: String,
        /// The zip reader's message.
        reason: String,
    },
    /// More entries than [`MAX_FMU_ENTRIES`].
    #[error("{path}: {entries} entries: at most {MAX_FMU_ENTRIES} (MAX_FMU_ENTRIES)")]
    TooManyEntries {
        /// The archive.
        path: String,
        /// Its number of entries.
        entries: usize,
    },
    /// An entry whose name would escape the unpack directory, or is not a plain name.
    #[error("{path}: entry {entry:?} {why}: refused, nothing was unpacked")]
    UnsafeEntry {
        /// The archive.
        path: String,
        /// The entry's name as stored.
        entry: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// The entries unpack to more than [`MAX_FMU_UNPACKED_BYTES`].
    #[error(
        "{path}: unpacks to more than {MAX_FMU_UNPACKED_BYTES} bytes (MAX_FMU_UNPACKED_BYTES) at entry {entry:?}"
    )]
    TooLargeUnpacked {
        /// The archive.
        path: String,
        /// The entry at which the limit was passed.
        entry: String,
    },
    /// No `modelDescription.xml` at the archive's root.
    #[error("{path}: not an FMU: no modelDescription.xml at the archive's root")]
    NoDescription {
        /// The archive.
        path: String,
    },
    /// `modelDescription.xml` cannot be read.
    #[error("{path}: {source}")]
    Description {
        /// The archive.
        path: String,
        /// What is wrong with it.
        source: DescriptionError,
    },
    /// An entry cannot be read or written.
    #[error("{path}: entry {entry:?}: {reason}")]
    Entry {
        /// The archive.
        path: String,
        /// The entry.
        entry: String,
        /// The zip reader's or the OS's message.
        reason: String,
    },
}

/// An FMU unpacked into its own directory (removed on drop).
#[derive(Debug)]
pub struct Unpacked {
    dir: tempfile::TempDir,
    /// The archive it came from.
    pub source: PathBuf,
    /// SHA-256 of the archive file, lower-case hex.
    pub sha256: String,
    /// Its model description.
    pub description: ModelDescription,
    /// The platform directories under `binaries/` (e.g. `linux64`, `win64`).
    pub platforms: Vec<String>,
}

impl Unpacked {
    /// The unpack directory (mode 0700).
    pub fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// The `resources/` directory (it may not exist).
    pub fn resources(&self) -> PathBuf {
        self.dir().join("resources")
    }

    /// The shared library of `model_identifier` for this host, if the archive has it.
    pub fn binary(&self, model_identifier: &str) -> Option<PathBuf> {
        let p = self
            .dir()
            .join("binaries")
            .join(self.description.fmi_version.platform_dir())
            .join(format!("{model_identifier}.so"));
        p.is_file().then_some(p)
    }
}

/// Why `name` may not be unpacked, if it may not.
fn unsafe_name(name: &str) -> Option<&'static str> {
    if name.contains('\0') {
        return Some("holds a NUL byte");
    }
    if name.starts_with('/') || name.starts_with('\\') {
        return Some("is an absolute path");
    }
    if name.len() >= 2 && name.as_bytes()[1] == b':' {
        return Some("names a drive");
    }
    for c in Path::new(name).components() {
        match c {
            Component::Normal(_) | Component::CurDir => {}
            Component::ParentDir => return Some("has a `..` component"),
            Component::RootDir | Component::Prefix(_) => return Some("is an absolute path"),
        }
    }
    if name.split('\\').any(|p| p == "..") {
        return Some("has a `..` component");
    }
    None
}

/// SHA-256 of a file, lower-case hex.
fn sha256_of(path: &Path) -> std::io::Result<String> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// Check `path` and unpack it into a new private directory.
pub fn unpack(path: &Path) -> Result<Unpacked, ArchiveError> {
    let shown = path.display().to_string();
    let io = |source| ArchiveError::Io {
        path: shown.clone(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.len() > MAX_FMU_FILE_BYTES {
        return Err(ArchiveError::TooLarge {
            path: shown,
            size: meta.len(),
        });
    }
    let file = std::fs::File::open(path).map_err(io)?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| ArchiveError::NotZip {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    if zip.len() > MAX_FMU_ENTRIES {
        return Err(ArchiveError::TooManyEntries {
            path: shown,
            entries: zip.len(),
        });
    }
    let entry_err = |entry: &str, reason: String| ArchiveError::Entry {
        path: shown.clone(),
        entry: entry.to_string(),
        reason,
    };
    // First pass: names, kinds and declared sizes, before anything is written.
    let mut declared = 0u64;
    let mut has_description = false;
    for i in 0..zip.len() {
        let e = zip
            .by_index_raw(i)
            .map_err(|e| entry_err(&format!("#{i}"), e.to_string()))?;
        let name = String::from_utf8_lossy(e.name_raw()).into_owned();
        if let Some(why) = unsafe_name(&name) {
            return Err(ArchiveError::UnsafeEntry {
                path: shown,
                entry: name,
                why,
            });
        }
        if e.is_symlink() {
            return Err(ArchiveError::UnsafeEntry {
                path: shown,
                entry: name,
                why: "is a symbolic link",
            });
        }
        declared = declared.saturating_add(e.size());
        if declared > MAX_FMU_UNPACKED_BYTES {
            return Err(ArchiveError::TooLargeUnpacked {
                path: shown,
                entry: name,
            });
        }
        has_description |= name == "modelDescription.xml";
    }
    if !has_description {
        return Err(ArchiveError::NoDescription { path: shown });
    }
    // Mode 0700 explicitly: tempfile creates directories with the umask's default (0755).
    let dir = {
        use std::os::unix::fs::PermissionsExt;
        tempfile::Builder::new()
            .prefix(&format!("{UNPACK_PREFIX}{}-", std::process::id()))
            .permissions(std::fs::Permissions::from_mode(0o700))
            .tempdir()
            .map_err(io)?
    };
    // Second pass: unpack, counting what is actually inflated.
    let mut written = 0u64;
    for i in 0..zip.len() {
        let mut e = zip
            .by_index(i)
            .map_err(|e| entry_err(&format!("#{i}"), e.to_string()))?;
        let name = String::from_utf8_lossy(e.name_raw()).into_owned();
        let target = dir.path().join(&name);
        if e.is_dir() {
            std::fs::create_dir_all(&target).map_err(|x| entry_err(&name, x.to_string()))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|x| entry_err(&name, x.to_string()))?;
        }
        let mut out =
            std::fs::File::create(&target).map_err(|x| entry_err(&name, x.to_string()))?;
        let budget = MAX_FMU_UNPACKED_BYTES - written;
        let n = std::io::copy(&mut (&mut e).take(budget + 1), &mut out)
            .map_err(|x| entry_err(&name, x.to_string()))?;
        if n > budget {
            return Err(ArchiveError::TooLargeUnpacked {
                path: shown,
                entry: name,
            });
        }
        written += n;
        #[cfg(unix)]
        if let Some(mode) = e.unix_mode() {
            use std::os::unix::fs::PermissionsExt;
            let perm = std::fs::Permissions::from_mode(mode & 0o755 | 0o600);
            std::fs::set_permissions(&target, perm).map_err(|x| entry_err(&name, x.to_string()))?;
        }
    }
    let md_path = dir.path().join("modelDescription.xml");
    let text = hil_common::config::read::read_text(
        &md_path,
        "modelDescription.xml",
        MAX_MODEL_DESCRIPTION_BYTES,
        "MAX_MODEL_DESCRIPTION_BYTES",
    )
    .map_err(|e| ArchiveError::Entry {
        path: shown.clone(),
        entry: "modelDescription.xml".into(),
        reason: e.to_string(),
    })?;
    let description =
        ModelDescription::parse(&text).map_err(|source| ArchiveError::Description {
            path: shown.clone(),
            source,
        })?;
    let mut platforms: Vec<String> = std::fs::read_dir(dir.path().join("binaries"))
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.path().is_dir())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    platforms.sort();
    let sha256 = sha256_of(path).map_err(io)?;
    Ok(Unpacked {
        dir,
        source: path.to_path_buf(),
        sha256,
        description,
        platforms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MD: &str = r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g">
  <CoSimulation modelIdentifier="m"/>
</fmiModelDescription>"#;

    fn archive(dir: &Path, entries: &[(&str, &[u8])]) -> PathBuf {
        let p = dir.join("t.fmu");
        let mut z = zip::ZipWriter::new(std::fs::File::create(&p).unwrap());
        for (name, bytes) in entries {
            z.start_file(*name, zip::write::SimpleFileOptions::default())
                .unwrap();
            std::io::Write::write_all(&mut z, bytes).unwrap();
        }
        z.finish().unwrap();
        p
    }

    #[test]
    fn the_unpack_directory_is_private_and_removed_on_drop() {
        use std::os::unix::fs::PermissionsExt;
        let scratch = tempfile::tempdir().unwrap();
        let p = archive(
            scratch.path(),
            &[
                ("modelDescription.xml", MD.as_bytes()),
                ("binaries/linux64/m.so", b"not really"),
                ("resources/data.txt", b"x"),
            ],
        );
        let u = unpack(&p).unwrap();
        let dir = u.dir().to_path_buf();
        let mode = std::fs::metadata(&dir).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o700, "{}", dir.display());
        assert_eq!(u.platforms, vec!["linux64".to_string()]);
        assert!(u.binary("m").is_some() && u.binary("other").is_none());
        assert_eq!(u.sha256.len(), 64);
        assert!(u.resources().join("data.txt").is_file());
        drop(u);
        assert!(!dir.exists(), "{} left behind", dir.display());
    }

    #[test]
    fn an_entry_that_escapes_is_refused_before_anything_is_written() {
        let scratch = tempfile::tempdir().unwrap();
        let p = archive(
            scratch.path(),
            &[
                ("modelDescription.xml", MD.as_bytes()),
                ("../escaped.txt", b"x"),
            ],
        );
        let e = unpack(&p).unwrap_err().to_string();
        assert!(e.contains("\"../escaped.txt\" has a `..` component"), "{e}");
        assert!(
            !scratch
                .path()
                .parent()
                .unwrap()
                .join("escaped.txt")
                .exists()
        );
    }

    #[test]
    fn names_that_escape_are_refused() {
        assert_eq!(unsafe_name("modelDescription.xml"), None);
        assert_eq!(unsafe_name("binaries/linux64/m.so"), None);
        assert_eq!(unsafe_name("./resources/a"), None);
        assert_eq!(unsafe_name("../evil"), Some("has a `..` component"));
        assert_eq!(unsafe_name("a/../../evil"), Some("has a `..` component"));
        assert_eq!(unsafe_name("a\\..\\evil"), Some("has a `..` component"));
        assert_eq!(unsafe_name("/tmp/evil"), Some("is an absolute path"));
        assert_eq!(unsafe_name("C:evil"), Some("names a drive"));
    }
}

//! The tests' own Python: a virtual environment at `target/py-venv` with
//! `tests/python/requirements.txt` installed (fmpy, pythonfmu, ...), and the environment a
//! non-Python process needs to run a pythonfmu FMU.
//!
//! The environment is created once per machine and kept across test runs: every test
//! process (and thread) that asks for it takes an exclusive `flock` on
//! `target/py-venv.lock`, so exactly one of them creates it while the others wait, and
//! it is created again whenever `requirements.txt` changes (its hash is stored in the
//! environment). A failed `pip install` panics with pip's own stderr: a test that needs
//! Python fails instead of skipping silently.

use std::fs::File;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use crate::workspace;

/// The requirements file the environment is built from, relative to the workspace root.
pub const REQUIREMENTS: &str = "tests/python/requirements.txt";

/// The project's own Python package (import `hil`: controllers in Python), relative to
/// the workspace root; installed into the environment as a user would (`pip install`).
pub const PACKAGE: &str = "python";

/// Where the environment lives: `<workspace root>/target/py-venv`.
pub fn venv_dir() -> PathBuf {
    workspace().join("target/py-venv")
}

/// The file whose `flock` serializes creating the environment: `target/py-venv.lock`.
pub fn lock_path() -> PathBuf {
    workspace().join("target/py-venv.lock")
}

/// The file inside the environment holding the hash of the requirements it was built
/// from (written last, so an environment whose creation was interrupted has none).
fn stamp_path(venv: &Path) -> PathBuf {
    venv.join("hil-requirements.hash")
}

/// The stable 64-bit FNV-1a hash of `bytes`, as 16 hex digits. (Not `DefaultHasher`: its
/// output may change between Rust releases, and the stamp outlives the build.)
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// An exclusive `flock` on a file, released when dropped (also by a panic's unwinding,
/// and by the kernel when the process dies).
pub struct FileLock {
    file: File,
}

impl FileLock {
    /// Block until this open file description holds the exclusive lock on `path`
    /// (created if missing). Separate calls conflict even within one process: `flock`
    /// locks belong to the open file description, not to the process.
    pub fn exclusive(path: &Path) -> std::io::Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(path)?;
        loop {
            // SAFETY: flock takes a file descriptor, which `file` keeps open for the
            // duration of the call, and an operation flag; it touches no memory of ours.
            let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) };
            if r == 0 {
                return Ok(Self { file });
            }
            let e = std::io::Error::last_os_error();
            if e.kind() != std::io::ErrorKind::Interrupted {
                return Err(e);
            }
        }
    }
}

impl Drop for FileLock {
    fn drop(&mut self) {
        // SAFETY: as in `exclusive`; closing the file would release the lock anyway.
        unsafe { libc::flock(self.file.as_raw_fd(), libc::LOCK_UN) };
    }
}

/// Run `cmd`; panic naming `what` with the command's stderr (and stdout) if it cannot
/// start or fails.
fn run(what: &str, cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: {cmd:?} cannot run: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}): {cmd:?}\n--- stderr ---\n{}\n--- stdout ---\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
}

/// Make sure the environment at `venv` is built from the requirements file `req`: under
/// the lock at `lock`, (re)create it with `python` (`-m venv`, then
/// `pip install -r req`) unless its stamp matches the hash of `req`. Panics with the
/// failing command's output.
pub fn ensure_venv(python: &Path, venv: &Path, req: &Path, lock: &Path) {
    let want = fnv1a_hex(
        &std::fs::read(req).unwrap_or_else(|e| panic!("cannot read {}: {e}", req.display())),
    );
    if let Some(parent) = lock.parent() {
        std::fs::create_dir_all(parent)
            .unwrap_or_else(|e| panic!("cannot create {}: {e}", parent.display()));
    }
    let _lock =
        FileLock::exclusive(lock).unwrap_or_else(|e| panic!("cannot lock {}: {e}", lock.display()));
    let stamp = stamp_path(venv);
    let py = venv.join("bin/python3");
    if py.is_file() && std::fs::read_to_string(&stamp).is_ok_and(|s| s.trim() == want) {
        return;
    }
    if venv.exists() {
        std::fs::remove_dir_all(venv)
            .unwrap_or_else(|e| panic!("cannot remove the stale {}: {e}", venv.display()));
    }
    eprintln!(
        "creating the Python environment {} from {} (once per machine)",
        venv.display(),
        req.display()
    );
    run(
        "creating the Python virtual environment",
        Command::new(python).arg("-m").arg("venv").arg(venv),
    );
    run(
        &format!("pip install -r {}", req.display()),
        Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--disable-pip-version-check",
                "--no-input",
                "--quiet",
                "-r",
            ])
            .arg(req),
    );
    let tmp = venv.join("hil-requirements.hash.tmp");
    std::fs::write(&tmp, format!("{want}\n"))
        .and_then(|()| std::fs::rename(&tmp, &stamp))
        .unwrap_or_else(|e| panic!("cannot write {}: {e}", stamp.display()));
}

/// The files of the package at `dir` that make what pip installs: `pyproject.toml`, its
/// `README.md` and every `.py` under `hil/`, sorted.
fn package_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = vec![dir.join("pyproject.toml"), dir.join("README.md")];
    let mut stack = vec![dir.join("hil")];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "py") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// Install the package at `dir` into the environment at `venv` (under the lock at
/// `lock`) unless the installed copy was built from the same files (a hash of their paths
/// and contents, stamped in the environment). It is built from a copy under `target/`,
/// so that setuptools' `build/` and `*.egg-info` never land in the source tree (pip
/// fetches the build backend its `pyproject.toml` names from the package index).
pub fn ensure_package(venv: &Path, dir: &Path, lock: &Path) {
    let files = package_files(dir);
    let mut bytes = Vec::new();
    for f in &files {
        bytes.extend(
            f.strip_prefix(dir)
                .unwrap_or(f)
                .to_string_lossy()
                .as_bytes(),
        );
        bytes.extend(
            std::fs::read(f).unwrap_or_else(|e| panic!("cannot read {}: {e}", f.display())),
        );
    }
    let want = fnv1a_hex(&bytes);
    let _lock =
        FileLock::exclusive(lock).unwrap_or_else(|e| panic!("cannot lock {}: {e}", lock.display()));
    let stamp = venv.join("hil-package.hash");
    if std::fs::read_to_string(&stamp).is_ok_and(|s| s.trim() == want) {
        return;
    }
    let copy = venv.with_file_name("py-package-src");
    let _ = std::fs::remove_dir_all(&copy);
    for f in &files {
        let to = copy.join(f.strip_prefix(dir).unwrap_or(f));
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent)
                .unwrap_or_else(|e| panic!("cannot create {}: {e}", parent.display()));
        }
        std::fs::copy(f, &to).unwrap_or_else(|e| panic!("cannot copy {}: {e}", f.display()));
    }
    run(
        &format!("pip install {}", dir.display()),
        Command::new(venv.join("bin/python3"))
            .args([
                "-m",
                "pip",
                "install",
                "--disable-pip-version-check",
                "--no-input",
                "--quiet",
                "--no-deps",
                "--force-reinstall",
            ])
            .arg(&copy),
    );
    std::fs::write(&stamp, format!("{want}\n"))
        .unwrap_or_else(|e| panic!("cannot write {}: {e}", stamp.display()));
}

/// The `python3` of the tests' virtual environment (`target/py-venv/bin/python3`, with
/// `tests/python/requirements.txt` installed), created on first use; see the module
/// documentation. The base interpreter is the `python3` on `PATH`, run from the
/// workspace root (so a pyenv `.python-version` there applies). Panics with pip's stderr
/// when the installation fails.
pub fn venv_python() -> PathBuf {
    static DONE: OnceLock<PathBuf> = OnceLock::new();
    DONE.get_or_init(|| {
        let root = workspace();
        let base = base_python(&root);
        ensure_venv(&base, &venv_dir(), &root.join(REQUIREMENTS), &lock_path());
        ensure_package(&venv_dir(), &root.join(PACKAGE), &lock_path());
        venv_dir().join("bin/python3")
    })
    .clone()
}

/// The interpreter `python3` on `PATH` names when run from `cwd` (`sys.executable`: a
/// pyenv shim resolves to the version selected there). Panics if it cannot run.
fn base_python(cwd: &Path) -> PathBuf {
    let out = Command::new("python3")
        .args(["-c", "import sys; print(sys.executable)"])
        .current_dir(cwd)
        .output()
        .unwrap_or_else(|e| panic!("python3 cannot run (needed for {REQUIREMENTS}): {e}"));
    assert!(
        out.status.success(),
        "python3 failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    PathBuf::from(String::from_utf8_lossy(&out.stdout).trim())
}

/// What the venv's interpreter reports about itself, for `python_env`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PythonInfo {
    /// `sys.base_prefix`: the installation the venv was made from (its stdlib).
    pub base_prefix: PathBuf,
    /// `sysconfig` `LIBDIR`: where the shared libpython is.
    pub libdir: PathBuf,
    /// `sysconfig` `INSTSONAME`: the shared libpython's file name
    /// (`libpython3.11.so.1.0`).
    pub soname: String,
    /// `sysconfig` `Py_ENABLE_SHARED`: whether the interpreter was built with a shared
    /// libpython at all.
    pub shared: bool,
    /// The venv's site-packages (`purelib`, then `platlib` when it differs).
    pub site_packages: Vec<PathBuf>,
}

/// The Python program printing `PythonInfo`, one `key=value` a line.
const INFO_SCRIPT: &str = "import sys, sysconfig as s\n\
print('base_prefix=' + sys.base_prefix)\n\
print('libdir=' + str(s.get_config_var('LIBDIR')))\n\
print('soname=' + str(s.get_config_var('INSTSONAME')))\n\
print('shared=' + str(s.get_config_var('Py_ENABLE_SHARED')))\n\
print('purelib=' + s.get_paths()['purelib'])\n\
print('platlib=' + s.get_paths()['platlib'])\n";

impl PythonInfo {
    /// Parse the output of `INFO_SCRIPT`; `None` when a key is missing.
    pub fn parse(out: &str) -> Option<Self> {
        let get = |k: &str| {
            out.lines()
                .find_map(|l| l.strip_prefix(k)?.strip_prefix('='))
                .map(str::to_string)
        };
        let purelib = PathBuf::from(get("purelib")?);
        let platlib = PathBuf::from(get("platlib")?);
        let mut site_packages = vec![purelib];
        if !site_packages.contains(&platlib) {
            site_packages.push(platlib);
        }
        Some(Self {
            base_prefix: get("base_prefix")?.into(),
            libdir: get("libdir")?.into(),
            soname: get("soname")?,
            shared: get("shared")? == "1",
            site_packages,
        })
    }

    /// The shared libpython's path (`LIBDIR/INSTSONAME`).
    pub fn libpython(&self) -> PathBuf {
        self.libdir.join(&self.soname)
    }

    /// The environment of `python_env` for this interpreter.
    pub fn env(&self) -> Vec<(String, String)> {
        let path = self
            .site_packages
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(":");
        vec![
            ("LD_PRELOAD".into(), self.libpython().display().to_string()),
            ("PYTHONHOME".into(), self.base_prefix.display().to_string()),
            ("PYTHONPATH".into(), path),
        ]
    }
}

/// What `python` (the venv's interpreter) reports about itself. Panics if it cannot run.
pub fn python_info(python: &Path) -> PythonInfo {
    let out = Command::new(python)
        .args(["-c", INFO_SCRIPT])
        .output()
        .unwrap_or_else(|e| panic!("{} cannot run: {e}", python.display()));
    assert!(
        out.status.success(),
        "{} failed: {}",
        python.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    PythonInfo::parse(&text).unwrap_or_else(|| panic!("unexpected interpreter report:\n{text}"))
}

/// The environment variables a process that is not Python itself needs in order to
/// `dlopen` a pythonfmu FMU (`binaries/linux64/<id>.so`) and run it, for the venv of
/// `venv_python()`. Set them on the host process (e.g. `Command::envs`); a host that has
/// its own `LD_PRELOAD` or `PYTHONPATH` joins the values with `:`.
///
/// - `LD_PRELOAD=<LIBDIR>/libpython3.X.so.1.0`: required. The FMU's library (pythonfmu's
///   `libpythonfmu-export.so`, renamed) uses `Py_Initialize`, `PyImport_ImportModule`,
///   ... but does not list libpython as a needed library (it expects to be loaded into
///   a Python process, as under fmpy), so `dlopen` fails with `undefined symbol:
///   _Py_NoneStruct`. `LD_LIBRARY_PATH` does not help: nothing asks for libpython by
///   name. Preloading puts libpython's symbols in the global scope, for the FMU's
///   library and for the extension modules the embedded interpreter imports later
///   (`math`, numpy). (A host can instead `dlopen` libpython with `RTLD_GLOBAL` before
///   loading the FMU.)
/// - `PYTHONHOME=<sys.base_prefix>`: the standard library of that interpreter. The
///   embedded interpreter has no executable to start its search from; without
///   `PYTHONHOME` it falls back to the prefix compiled into libpython, which is right
///   for a pyenv or distribution Python but not for a relocated one (e.g. a
///   python-build-standalone interpreter). Setting it makes the lookup independent of
///   that.
/// - `PYTHONPATH=<venv site-packages>`: the embedded interpreter is the base
///   installation, not the venv, so it sees the venv's packages only through this.
///   pythonfmu itself is not needed from there (the FMU carries a copy in its
///   `resources/`, which the FMU puts first on `sys.path`), but a model importing
///   numpy or any other installed package is.
///
/// Panics if the interpreter has no shared libpython (built without `--enable-shared`):
/// such an FMU then cannot be loaded by a non-Python process at all.
pub fn python_env() -> Vec<(String, String)> {
    static ENV: OnceLock<Vec<(String, String)>> = OnceLock::new();
    ENV.get_or_init(|| {
        let info = python_info(&venv_python());
        assert!(
            info.shared && info.libpython().is_file(),
            "the Python of {} has no shared libpython ({} is missing; Py_ENABLE_SHARED = \
             {}): a non-Python process cannot load a pythonfmu FMU with it. Use a Python \
             built with --enable-shared (pyenv: PYTHON_CONFIGURE_OPTS=--enable-shared \
             pyenv install ...)",
            venv_dir().display(),
            info.libpython().display(),
            info.shared
        );
        info.env()
    })
    .clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_file(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }

    #[test]
    fn fnv1a_is_the_standard_one() {
        // Test vectors of the 64-bit FNV-1a hash.
        assert_eq!(fnv1a_hex(b""), "cbf29ce484222325");
        assert_eq!(fnv1a_hex(b"a"), "af63dc4c8601ec8c");
        assert_eq!(fnv1a_hex(b"foobar"), "85944171f73967e8");
    }

    #[test]
    fn info_parses_and_gives_the_environment() {
        let out = "base_prefix=/py\nlibdir=/py/lib\nsoname=libpython3.11.so.1.0\nshared=1\n\
                   purelib=/v/lib/python3.11/site-packages\n\
                   platlib=/v/lib64/python3.11/site-packages\n";
        let info = PythonInfo::parse(out).expect("complete");
        assert!(info.shared);
        assert_eq!(info.libpython(), Path::new("/py/lib/libpython3.11.so.1.0"));
        let env = info.env();
        let get = |k: &str| env.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str());
        assert_eq!(get("LD_PRELOAD"), Some("/py/lib/libpython3.11.so.1.0"));
        assert_eq!(get("PYTHONHOME"), Some("/py"));
        assert_eq!(
            get("PYTHONPATH"),
            Some("/v/lib/python3.11/site-packages:/v/lib64/python3.11/site-packages")
        );
        // One site-packages when purelib and platlib agree; a missing key fails.
        let same = out.replace("lib64", "lib");
        assert_eq!(PythonInfo::parse(&same).unwrap().site_packages.len(), 1);
        assert!(PythonInfo::parse("base_prefix=/py\n").is_none());
        let static_build = out.replace("shared=1", "shared=0");
        assert!(!PythonInfo::parse(&static_build).unwrap().shared);
    }

    #[test]
    fn flock_excludes_other_holders_in_the_same_process() {
        let dir = std::env::temp_dir().join(format!("hil-flock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("lock");
        let held = FileLock::exclusive(&path).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let p = path.clone();
        let t = std::thread::spawn(move || {
            let _l = FileLock::exclusive(&p).unwrap();
            tx.send(()).unwrap();
        });
        assert!(
            rx.recv_timeout(std::time::Duration::from_millis(200))
                .is_err(),
            "a second holder got the lock while the first held it"
        );
        drop(held);
        rx.recv_timeout(std::time::Duration::from_secs(10))
            .expect("the second holder gets the lock once released");
        t.join().unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_current_stamp_skips_the_installation() {
        // A fake venv whose stamp matches: ensure_venv must return without running the
        // (nonexistent) interpreter.
        let dir = std::env::temp_dir().join(format!("hil-venv-stamp-{}", std::process::id()));
        let venv = dir.join("venv");
        write_file(&venv.join("bin/python3"), "");
        let req = dir.join("requirements.txt");
        write_file(&req, "fmpy==0.3.32\n");
        write_file(
            &stamp_path(&venv),
            &format!("{}\n", fnv1a_hex(b"fmpy==0.3.32\n")),
        );
        ensure_venv(
            Path::new("/nonexistent/python3"),
            &venv,
            &req,
            &dir.join("lock"),
        );
        // A changed requirements file needs a new environment: with a base interpreter
        // that cannot run, that panics naming it instead of skipping.
        write_file(&req, "fmpy==0.3.31\n");
        let r = std::panic::catch_unwind(|| {
            ensure_venv(
                Path::new("/nonexistent/python3"),
                &venv,
                &req,
                &dir.join("lock"),
            )
        });
        let msg = r.expect_err("a stale environment is rebuilt");
        let msg = msg.downcast_ref::<String>().cloned().unwrap_or_default();
        assert!(msg.contains("/nonexistent/python3"), "{msg}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

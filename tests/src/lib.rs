//! Helpers shared by the end-to-end tests: where the workspace's binaries and files are.
//!
//! Binaries: `env!("CARGO_BIN_EXE_..")` only names binaries of the test's own package, so
//! the tests take them from the target directory of the test executable itself
//! (`target/<profile>/deps/<test>-*` → `target/<profile>/`). `cargo test --workspace`
//! (what CI runs) builds every binary of the workspace there first; with
//! `cargo test -p hil-tests` alone, run `cargo build --bins` (same profile) before.

use std::path::{Path, PathBuf};

pub mod device;
pub mod fmu_fixtures;
pub mod opcua_device;
pub mod python;
pub mod svg;

/// `target/<profile>/`, where the workspace's binaries are.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent()
        .and_then(Path::parent)
        .expect("target/<profile>/deps/<test>")
        .to_path_buf()
}

/// The workspace binary `name`; panics with the build command if it is missing.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    assert!(
        p.is_file(),
        "{} is missing: build the workspace binaries first (`cargo build --bins`, same profile)",
        p.display()
    );
    p
}

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is a workspace member")
        .to_path_buf()
}

/// A test's own stack: a unique stack name (`<tag><pid>_<test>`, so its own service names
/// and iceoryx2 domain) and a scratch directory. Dropping it removes the directory (kept
/// when the test panicked, for inspection) and every iceoryx2 file of the stack's domain,
/// so parallel tests and leftovers of killed runs never collide.
pub struct StackDir {
    /// The stack's names.
    pub names: hil_common::services::StackNames,
    /// Scratch directory of the test.
    pub dir: PathBuf,
}

impl StackDir {
    /// Write `scenarios/fig4.toml` with `samples` ticks and `extra` TOML appended into the
    /// scratch directory as `scenario.toml`; returns its path.
    pub fn fig4_scenario(&self, samples: u64, extra: &str) -> PathBuf {
        let base = std::fs::read_to_string(workspace().join("scenarios/fig4.toml"))
            .expect("scenarios/fig4.toml");
        let body: String = base
            .lines()
            .filter(|l| !l.starts_with("samples"))
            .map(|l| format!("{l}\n"))
            .collect();
        let p = self.dir.join("scenario.toml");
        std::fs::write(&p, format!("samples = {samples}\n{body}{extra}")).expect("write");
        p
    }

    /// A fresh stack `<tag><pid>_<test>` with an empty directory.
    pub fn new(tag: &str, test: &str) -> Self {
        let names =
            hil_common::services::StackNames::new(&format!("{tag}{}_{test}", std::process::id()))
                .expect("a valid stack name");
        let dir = std::env::temp_dir().join(format!("hil-test-{}", names.stack()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch directory");
        Self { names, dir }
    }

    /// The stack name.
    pub fn stack(&self) -> &str {
        self.names.stack()
    }

    /// Wait until the stack's loop runs: `hil run` starts the plant last, once the monitor
    /// and the controller are ready, and the plant marks itself ready once its ports are
    /// open, just before its clock starts. A fault timed from a process merely existing can land while the stack still
    /// starts up (opening a service took 2.5 s once on a loaded host). Panics after 30 s.
    pub fn wait_loop_running(&self) {
        let ready = [hil_common::services::ServiceId::Ready("plant".into())];
        let t0 = std::time::Instant::now();
        while !hil_common::transport::missing_services(&self.names, &ready)
            .is_ok_and(|m| m.is_empty())
        {
            assert!(
                t0.elapsed() < std::time::Duration::from_secs(30),
                "the plant of stack `{}` was not ready within 30 s",
                self.stack()
            );
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }
}

impl Drop for StackDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept {} for inspection", self.dir.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
        hil_common::transport::remove_domain(&self.names);
    }
}

/// Make `python3 -c "import <module>"` work with `spec` (a pip requirement such as
/// `mcap==1.6.0`), installing it with pip once per test process if needed. Panics with
/// pip's own message when that fails.
pub fn ensure_python_package(module: &str, spec: &str) {
    use std::collections::BTreeMap;
    use std::process::{Command, Stdio};
    use std::sync::Mutex;
    static DONE: Mutex<BTreeMap<String, Result<(), String>>> = Mutex::new(BTreeMap::new());
    let mut done = DONE.lock().unwrap_or_else(|e| e.into_inner());
    let r = done.entry(spec.to_string()).or_insert_with(|| {
        let version = spec.split_once("==").map(|(_, v)| v);
        let check = match version {
            Some(v) => format!(
                "import importlib.metadata as m, sys; sys.exit(m.version('{}') != '{v}')",
                spec.split_once("==").map_or(spec, |(n, _)| n)
            ),
            None => format!("import {module}"),
        };
        let has = Command::new("python3")
            .args(["-c", &check])
            .stderr(Stdio::null())
            .status()
            .map_err(|e| format!("python3 cannot run: {e}"))?;
        if has.success() {
            return Ok(());
        }
        let out = Command::new("python3")
            .args(["-m", "pip", "install", "--quiet", spec])
            .output()
            .map_err(|e| format!("pip cannot run: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "pip install {spec} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ))
        }
    });
    if let Err(e) = r {
        panic!("the test needs the Python package {spec}: {e}");
    }
}

/// `hil ARGS...` run to its end, its output captured.
pub fn hil_output(args: &[&str]) -> std::process::Output {
    std::process::Command::new(bin("hil"))
        .args(args)
        .output()
        .expect("hil runs")
}

/// A finished process's stdout and stderr, one after the other, for assertion messages.
pub fn output_text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A live (not zombie) process whose executable name ends with `name` and whose arguments
/// hold `--stack STACK`: the process of that role in a test's stack.
pub fn find_pid(name: &str, stack: &str) -> Option<i32> {
    find_pid_with(name, &[("--stack", stack)])
}

/// A live (not zombie) process whose executable name ends with `name` and whose arguments
/// hold every `(flag, value)` of `args` (e.g. the bridge of one host of a stack).
pub fn find_pid_with(name: &str, args: &[(&str, &str)]) -> Option<i32> {
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let parts: Vec<&[u8]> = cmd.split(|&b| b == 0).collect();
        let exe_ok = parts.first().is_some_and(|p| p.ends_with(name.as_bytes()));
        let zombie = std::fs::read_to_string(e.path().join("stat"))
            .map(|s| {
                s.rsplit(')')
                    .next()
                    .is_some_and(|r| r.trim_start().starts_with('Z'))
            })
            .unwrap_or(true);
        let has = |flag: &str, value: &str| {
            parts
                .windows(2)
                .any(|w| w[0] == flag.as_bytes() && w[1] == value.as_bytes())
        };
        if exe_ok && !zombie && args.iter().all(|(f, v)| has(f, v)) {
            return Some(pid);
        }
    }
    None
}

//! Helpers shared by the end-to-end tests: where the workspace's binaries and files are.
//!
//! Binaries: `env!("CARGO_BIN_EXE_..")` only names binaries of the test's own package, so
//! the tests take them from the target directory of the test executable itself
//! (`target/<profile>/deps/<test>-*` → `target/<profile>/`). `cargo test --workspace`
//! (what CI runs) builds every binary of the workspace there first; with
//! `cargo test -p hil-tests` alone, run `cargo build --bins` (same profile) before.

use std::path::{Path, PathBuf};

pub mod device;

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

//! Helpers shared by the end-to-end tests: where the workspace's binaries and files are.
//!
//! Binaries: `env!("CARGO_BIN_EXE_..")` only names binaries of the test's own package, so
//! the tests take them from the target directory of the test executable itself
//! (`target/<profile>/deps/<test>-*` → `target/<profile>/`). `cargo test --workspace`
//! (what CI runs) builds every binary of the workspace there first; with
//! `cargo test -p hil-tests` alone, run `cargo build --bins` (same profile) before.

use std::path::{Path, PathBuf};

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

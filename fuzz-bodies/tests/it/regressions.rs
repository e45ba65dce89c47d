//! Every kept fuzz input through its target's body, on stable: the crashes found by the
//! campaigns (`fuzz/regressions/<target>/`, one file each, kept after the fix) and the seed
//! corpus (`fuzz/seeds/<target>/`). A body panics on the bug it was kept for.

use std::path::{Path, PathBuf};

use hil_fuzz_bodies::TARGETS;

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("fuzz-bodies/ is in the workspace root")
        .join("fuzz")
}

/// The files of `dir`, sorted (none if it does not exist).
fn inputs(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = rd
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

fn run_all(kind: &str) -> usize {
    let mut n = 0;
    for t in TARGETS {
        for p in inputs(&fuzz_dir().join(kind).join(t.name)) {
            let data = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let r = std::panic::catch_unwind(|| (t.body)(&data));
            assert!(r.is_ok(), "{} fails target {}", p.display(), t.name);
            n += 1;
        }
    }
    n
}

#[test]
fn every_regression_input_passes() {
    // Directories only for the targets that exist (a misnamed one would never run).
    for e in std::fs::read_dir(fuzz_dir().join("regressions"))
        .expect("fuzz/regressions/")
        .flatten()
    {
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(
            name == "README.md" || TARGETS.iter().any(|t| t.name == name),
            "fuzz/regressions/{name} is not a target"
        );
    }
    run_all("regressions");
}

#[test]
fn every_seed_passes_and_every_target_has_seeds() {
    for t in TARGETS {
        assert!(
            !inputs(&fuzz_dir().join("seeds").join(t.name)).is_empty(),
            "fuzz/seeds/{} is empty",
            t.name
        );
    }
    assert!(run_all("seeds") >= TARGETS.len());
}

#[test]
fn every_target_has_its_fuzz_target_file() {
    for t in TARGETS {
        let p = fuzz_dir()
            .join("fuzz_targets")
            .join(format!("{}.rs", t.name));
        let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(
            text.contains(&format!("::{}(data)", t.name)),
            "{} does not call the body of {}",
            p.display(),
            t.name
        );
    }
}

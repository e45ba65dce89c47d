//! The simulator's output for every shipped scenario, pinned: `golden.txt` holds, per
//! scenario that simulates (the built-in CSTR, the CARMA models; not the FMU scenarios,
//! whose `scenarios/fmu/cstr.fmu` is built by `hil fmu pack-cstr`, not shipped: the FMU
//! tests compare lockstep with the simulation on a freshly packed one), the
//! SHA-256 of the `trajectory.csv` and `indices.json` that `hil simulate` writes, the number
//! of rows and how the run ended. The references were taken from the simulator of commit
//! b1c2e60, before it became the live loops over in-memory edges; a change of the number
//! format updates them in a commit of its own:
//!
//! ```text
//! HIL_BLESS_SIM=1 cargo test --release -p hil-launch --lib offline_sim::golden
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hil_common::scenario::PlantKind;
use hil_common::{Scenario, trajectory};
use sha2::{Digest, Sha256};

use super::simulate;

/// The reference file, next to this module.
const GOLDEN: &str = include_str!("golden.txt");

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every `.toml` under `dir`, sorted, relative to the workspace.
fn tomls(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            tomls(&p, out);
        } else if p.extension().is_some_and(|e| e == "toml") {
            out.push(p);
        }
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// One line of `golden.txt` for the scenario at `path`, or None when it does not simulate
/// (a launch file, a hardware plant).
fn line_for(root: &Path, path: &Path) -> Option<String> {
    let sc = Scenario::from_file(path).ok()?;
    if !sc.plant.kind.is_emulated() || sc.plant.kind == PlantKind::Fmu {
        return None;
    }
    let res = simulate(&sc).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut csv = Vec::new();
    trajectory::write_csv(&mut csv, &res.rows).unwrap();
    let indices = serde_json::to_string_pretty(&res.indices_file()).unwrap() + "\n";
    let end = match res.diverged_at_s {
        Some(t) => format!("diverged@{t}"),
        None => "completed".into(),
    };
    let rel = path.strip_prefix(root).unwrap().display().to_string();
    Some(format!(
        "{rel} rows={} {end} csv={} indices={}",
        res.rows.len(),
        hex(&Sha256::digest(&csv)),
        hex(&Sha256::digest(indices.as_bytes()))
    ))
}

#[test]
fn every_shipped_scenario_simulates_as_before() {
    let root = workspace().canonicalize().unwrap();
    let mut files = Vec::new();
    tomls(&root.join("scenarios"), &mut files);
    tomls(&root.join("examples"), &mut files);
    let lines: Vec<String> = files.iter().filter_map(|p| line_for(&root, p)).collect();
    assert!(
        lines.len() >= 15,
        "only {} scenarios simulated: the scan is broken",
        lines.len()
    );
    let text = lines.join("\n") + "\n";
    if std::env::var_os("HIL_BLESS_SIM").is_some() {
        let path = root.join("launch/src/offline_sim/golden.txt");
        std::fs::write(&path, &text).unwrap();
        return;
    }
    let want: Vec<&str> = GOLDEN.lines().collect();
    for (got, want) in lines.iter().zip(&want) {
        assert_eq!(
            got, want,
            "the simulator's output changed (HIL_BLESS_SIM=1 rewrites golden.txt, in a commit \
             that says why)"
        );
    }
    assert_eq!(
        lines.len(),
        want.len(),
        "scenarios added or removed: got\n{text}"
    );
}

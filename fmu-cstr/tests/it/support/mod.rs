//! Shared by the integration tests: the cdylib cargo built for them, packed into `.fmu`
//! archives, and the input sequence and reference iteration every comparison uses.

use std::path::{Path, PathBuf};

use hil_common::scenario::CstrParams;
use hil_fmu_cstr::{FmiVersion, pack, shared_library_next_to};
use hil_plant::cstr::{CstrState, step_discrete, step_rk4};

/// The paper's sampling period.
pub const TS: f64 = 0.3;

/// Steps of every comparison run.
pub const STEPS: usize = 200;

/// The shared library cargo built with this test: integration test binaries live in
/// `target/<profile>/deps/`, where cargo also writes the cdylib of the crate under test.
pub fn shared_library() -> PathBuf {
    let exe = std::env::current_exe().expect("current_exe");
    let dir = exe.parent().expect("test binary directory");
    shared_library_next_to(dir)
        .or_else(|| dir.parent().and_then(shared_library_next_to))
        .unwrap_or_else(|| {
            panic!(
                "{} not found in {} or next to it: cargo builds the cdylib with the \
                 integration tests",
                hil_fmu_cstr::SHARED_LIBRARY_NAME,
                dir.display()
            )
        })
}

/// Pack `version` into `dir`, returning the archive's path.
pub fn packed(dir: &Path, version: FmiVersion) -> PathBuf {
    let out = dir.join(match version {
        FmiVersion::Fmi2 => "hil_cstr_fmi2.fmu",
        FmiVersion::Fmi3 => "hil_cstr_fmi3.fmu",
    });
    pack(version, &shared_library(), &out).unwrap_or_else(|e| panic!("pack {version}: {e}"));
    out
}

/// The fixed input sequence u(0), u(1), …: a slow sine around the operating range plus a
/// square wave, so both the nonlinearity and steps are exercised.
pub fn input(k: usize) -> f64 {
    let kf = k as f64;
    0.5 * (0.05 * kf).sin() + if (k / 40).is_multiple_of(2) { 0.0 } else { 0.8 }
}

/// The emulator's iteration: x(0) = x0, x(k+1) = f(x(k), u(k)) over step sizes `h(k)`, by
/// eq (37) (`substeps = 0`) or RK4 (`substeps ≥ 1`), calling the plant crate directly.
/// Returns x(0..=steps).
pub fn reference(
    p: &CstrParams,
    x0: CstrState,
    substeps: u32,
    steps: usize,
    h: impl Fn(usize) -> f64,
) -> Vec<CstrState> {
    let mut x = x0;
    let mut out = vec![x];
    for k in 0..steps {
        x = match substeps {
            0 => step_discrete(x, input(k), p, h(k)),
            n => step_rk4(x, input(k), p, h(k), n),
        };
        out.push(x);
    }
    out
}

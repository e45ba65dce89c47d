//! The paper's CSTR as an FMI co-simulation FMU, for FMI 2.0 and FMI 3.0 from one shared
//! library (`libhil_fmu_cstr.so`, packed as `hil_cstr.so`), and the packer that writes the
//! `.fmu` archives.
//!
//! - [`model`]: the variables, their value references, the life-cycle rules and the
//!   communication step. The step is exactly one call of
//!   [`hil_plant::cstr::step_discrete`] (`substeps = 0`, eq 37) or
//!   [`hil_plant::cstr::step_rk4`] (`substeps = N ≥ 1`) with `ts` = the communication step
//!   size h, so an importer that calls `DoStep` once per period with h = Ts = 0.3 gets the
//!   built-in emulator's x(k) bit for bit.
//! - [`fmi2`]: the FMI 2.0 co-simulation C API (`fmi2…` symbols), per `fmi2FunctionTypes.h`.
//! - [`fmi3`]: the FMI 3.0 C API (`fmi3…` symbols), co-simulation implemented, every other
//!   function of `fmi3FunctionTypes.h` exported and answering `fmi3Error`.
//! - [`pack`]/[`shared_library_next_to`]: the `.fmu` zip (`modelDescription.xml` embedded in
//!   this crate plus the shared library), pure Rust.
//!
//! The README of this crate (`fmu-cstr/README.md`) has the variables table and the build
//! and pack steps.

pub mod fmi2;
pub mod fmi3;
pub mod model;
mod pack;

pub use pack::{FmiVersion, PackError, SHARED_LIBRARY_NAME, pack, shared_library_next_to};

/// The FMU's model identifier: the shared library's name inside the archive
/// (`binaries/<platform>/hil_cstr.so`) and the `modelIdentifier` of both model descriptions.
pub const MODEL_IDENTIFIER: &str = "hil_cstr";

/// The FMI 2.0 GUID: `guid` of `fmi2/modelDescription.xml`, checked by `fmi2Instantiate`.
pub const GUID_FMI2: &str = "{a1dcbd65-b2ee-46b6-b8d4-c1a1aa639341}";

/// The FMI 3.0 instantiation token: `instantiationToken` of `fmi3/modelDescription.xml`,
/// checked by `fmi3InstantiateCoSimulation`.
pub const INSTANTIATION_TOKEN_FMI3: &str = "{3235e12b-3b21-4a52-8ba3-90daf45fd4d7}";

/// The log category of every error message (declared in both model descriptions).
pub const LOG_STATUS_ERROR: &str = "logStatusError";

/// Text for a C string argument, `"(null)"` for a null pointer.
///
/// # Safety
///
/// `p` is null or points to a NUL-terminated string that stays valid for `'a`.
unsafe fn c_text<'a>(p: *const std::ffi::c_char) -> std::borrow::Cow<'a, str> {
    if p.is_null() {
        return "(null)".into();
    }
    // SAFETY: non-null and NUL-terminated, valid for 'a (the caller's contract).
    unsafe { std::ffi::CStr::from_ptr(p) }.to_string_lossy()
}

/// `message` as a C string: interior NULs (which C cannot carry) shown as `\0`.
fn c_message(message: &str) -> std::ffi::CString {
    std::ffi::CString::new(message.replace('\0', "\\0")).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_model_descriptions_carry_the_identifiers_the_code_checks() {
        let md2 = FmiVersion::Fmi2.model_description();
        let md3 = FmiVersion::Fmi3.model_description();
        assert!(md2.contains(&format!("guid=\"{GUID_FMI2}\"")));
        assert!(md3.contains(&format!(
            "instantiationToken=\"{INSTANTIATION_TOKEN_FMI3}\""
        )));
        assert_ne!(GUID_FMI2, INSTANTIATION_TOKEN_FMI3);
        for md in [md2, md3] {
            assert!(md.contains(&format!("modelIdentifier=\"{MODEL_IDENTIFIER}\"")));
            assert!(md.contains(&format!("<Category name=\"{LOG_STATUS_ERROR}\"")));
            assert!(md.contains("generationTool=\"hil-fmu-cstr\""));
            assert!(
                md.contains(
                    "<DefaultExperiment startTime=\"0\" stopTime=\"60\" stepSize=\"0.3\"/>"
                )
            );
        }
    }

    #[test]
    fn value_references_in_the_model_descriptions_match_the_code() {
        use model::vr;
        for (name, r) in [
            ("u", vr::U),
            ("y", vr::Y),
            ("x1", vr::X1),
            ("da", vr::DA),
            ("phi", vr::PHI),
            ("b", vr::B),
            ("beta", vr::BETA),
            ("x1_0", vr::X1_0),
            ("x2_0", vr::X2_0),
            ("substeps", vr::SUBSTEPS),
            ("time", vr::TIME),
        ] {
            let needle = format!("name=\"{name}\" valueReference=\"{r}\"");
            assert!(
                FmiVersion::Fmi2.model_description().contains(&needle),
                "{needle}"
            );
            assert!(
                FmiVersion::Fmi3.model_description().contains(&needle),
                "{needle}"
            );
        }
    }

    #[test]
    fn c_messages_survive_interior_nuls() {
        assert_eq!(c_message("a\0b").to_str().unwrap(), "a\\0b");
    }
}

//! The packed FMUs, loaded with `dlopen` as an importer would, against the plant crate's
//! functions called directly: 200 communication steps of h = Ts = 0.3 with the same input
//! sequence give bit-identical y and x1, for eq (37) and RK4, for FMI 2.0 and FMI 3.0. Also:
//! every function of the standards' headers is exported, instantiation checks the GUID /
//! token and the interface type, and a diverging state is an error that is logged.

use crate::support;

use std::ffi::{CStr, c_char, c_int, c_void};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use hil_common::scenario::CstrParams;
use hil_fmu_cstr::fmi2::{
    FMI2_CO_SIMULATION, FMI2_ERROR, FMI2_MODEL_EXCHANGE, FMI2_OK, Fmi2Boolean,
    Fmi2CallbackFunctions, Fmi2Component, Fmi2Integer, Fmi2Real, Fmi2Status, Fmi2String, Fmi2Type,
    Fmi2ValueReference,
};
use hil_fmu_cstr::fmi3::{
    FMI3_ERROR, FMI3_OK, Fmi3Boolean, Fmi3Float64, Fmi3Instance, Fmi3InstanceEnvironment,
    Fmi3Int32, Fmi3IntermediateUpdateCallback, Fmi3LogMessageCallback, Fmi3Status, Fmi3String,
    Fmi3ValueReference,
};
use hil_fmu_cstr::model::vr;
use hil_fmu_cstr::{FmiVersion, GUID_FMI2, INSTANTIATION_TOKEN_FMI3};
use hil_plant::cstr::CstrState;
use libloading::Library;
use support::{STEPS, TS, input, packed, reference};

/// Extract the shared library of the archive at `fmu` into `dir` and load it.
fn load(fmu: &Path, version: FmiVersion, dir: &Path) -> Library {
    let mut archive = zip::ZipArchive::new(File::open(fmu).unwrap()).unwrap();
    let names: Vec<String> = archive.file_names().map(str::to_string).collect();
    assert!(
        names.contains(&"modelDescription.xml".to_string()),
        "{names:?}"
    );
    let mut md = String::new();
    std::io::Read::read_to_string(
        &mut archive.by_name("modelDescription.xml").unwrap(),
        &mut md,
    )
    .unwrap();
    assert_eq!(md, version.model_description());
    let so: PathBuf = dir.join(format!("{version}-hil_cstr.so"));
    let mut entry = archive.by_name(&version.binary_entry()).unwrap();
    assert_eq!(entry.unix_mode().map(|m| m & 0o777), Some(0o755));
    std::io::copy(&mut entry, &mut File::create(&so).unwrap()).unwrap();
    // SAFETY: the library is this crate's cdylib; its initialisers are Rust's (none of
    // ours) and have no preconditions.
    unsafe { Library::new(&so) }.unwrap()
}

/// Resolve `name` in `lib` as a function pointer of type `T`.
///
/// # Safety
///
/// `T` is the C signature of the exported function `name`.
unsafe fn sym<T: Copy>(lib: &Library, name: &str) -> T {
    // SAFETY: `T` is the symbol's type (the caller's contract).
    *unsafe { lib.get::<T>(name.as_bytes()) }.unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The FMI 2.0 functions the tests call.
struct Fmi2 {
    _lib: Library,
    instantiate: unsafe extern "C" fn(
        Fmi2String,
        Fmi2Type,
        Fmi2String,
        Fmi2String,
        *const Fmi2CallbackFunctions,
        Fmi2Boolean,
        Fmi2Boolean,
    ) -> Fmi2Component,
    free: unsafe extern "C" fn(Fmi2Component),
    setup: unsafe extern "C" fn(
        Fmi2Component,
        Fmi2Boolean,
        Fmi2Real,
        Fmi2Real,
        Fmi2Boolean,
        Fmi2Real,
    ) -> Fmi2Status,
    enter_init: unsafe extern "C" fn(Fmi2Component) -> Fmi2Status,
    exit_init: unsafe extern "C" fn(Fmi2Component) -> Fmi2Status,
    terminate: unsafe extern "C" fn(Fmi2Component) -> Fmi2Status,
    reset: unsafe extern "C" fn(Fmi2Component) -> Fmi2Status,
    get_real: unsafe extern "C" fn(
        Fmi2Component,
        *const Fmi2ValueReference,
        usize,
        *mut Fmi2Real,
    ) -> Fmi2Status,
    set_real: unsafe extern "C" fn(
        Fmi2Component,
        *const Fmi2ValueReference,
        usize,
        *const Fmi2Real,
    ) -> Fmi2Status,
    set_integer: unsafe extern "C" fn(
        Fmi2Component,
        *const Fmi2ValueReference,
        usize,
        *const Fmi2Integer,
    ) -> Fmi2Status,
    do_step: unsafe extern "C" fn(Fmi2Component, Fmi2Real, Fmi2Real, Fmi2Boolean) -> Fmi2Status,
}

impl Fmi2 {
    fn load(lib: Library) -> Self {
        // SAFETY: each type is the function's signature in fmi2FunctionTypes.h.
        unsafe {
            Self {
                instantiate: sym(&lib, "fmi2Instantiate"),
                free: sym(&lib, "fmi2FreeInstance"),
                setup: sym(&lib, "fmi2SetupExperiment"),
                enter_init: sym(&lib, "fmi2EnterInitializationMode"),
                exit_init: sym(&lib, "fmi2ExitInitializationMode"),
                terminate: sym(&lib, "fmi2Terminate"),
                reset: sym(&lib, "fmi2Reset"),
                get_real: sym(&lib, "fmi2GetReal"),
                set_real: sym(&lib, "fmi2SetReal"),
                set_integer: sym(&lib, "fmi2SetInteger"),
                do_step: sym(&lib, "fmi2DoStep"),
                _lib: lib,
            }
        }
    }
}

/// The FMI 3.0 functions the tests call.
struct Fmi3 {
    _lib: Library,
    instantiate: unsafe extern "C" fn(
        Fmi3String,
        Fmi3String,
        Fmi3String,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        *const Fmi3ValueReference,
        usize,
        Fmi3InstanceEnvironment,
        Option<Fmi3LogMessageCallback>,
        Option<Fmi3IntermediateUpdateCallback>,
    ) -> Fmi3Instance,
    free: unsafe extern "C" fn(Fmi3Instance),
    enter_init: unsafe extern "C" fn(
        Fmi3Instance,
        Fmi3Boolean,
        Fmi3Float64,
        Fmi3Float64,
        Fmi3Boolean,
        Fmi3Float64,
    ) -> Fmi3Status,
    exit_init: unsafe extern "C" fn(Fmi3Instance) -> Fmi3Status,
    terminate: unsafe extern "C" fn(Fmi3Instance) -> Fmi3Status,
    reset: unsafe extern "C" fn(Fmi3Instance) -> Fmi3Status,
    get_f64: unsafe extern "C" fn(
        Fmi3Instance,
        *const Fmi3ValueReference,
        usize,
        *mut Fmi3Float64,
        usize,
    ) -> Fmi3Status,
    set_f64: unsafe extern "C" fn(
        Fmi3Instance,
        *const Fmi3ValueReference,
        usize,
        *const Fmi3Float64,
        usize,
    ) -> Fmi3Status,
    get_i32: unsafe extern "C" fn(
        Fmi3Instance,
        *const Fmi3ValueReference,
        usize,
        *mut Fmi3Int32,
        usize,
    ) -> Fmi3Status,
    set_i32: unsafe extern "C" fn(
        Fmi3Instance,
        *const Fmi3ValueReference,
        usize,
        *const Fmi3Int32,
        usize,
    ) -> Fmi3Status,
    do_step: unsafe extern "C" fn(
        Fmi3Instance,
        Fmi3Float64,
        Fmi3Float64,
        Fmi3Boolean,
        *mut Fmi3Boolean,
        *mut Fmi3Boolean,
        *mut Fmi3Boolean,
        *mut Fmi3Float64,
    ) -> Fmi3Status,
}

impl Fmi3 {
    fn load(lib: Library) -> Self {
        // SAFETY: each type is the function's signature in fmi3FunctionTypes.h.
        unsafe {
            Self {
                instantiate: sym(&lib, "fmi3InstantiateCoSimulation"),
                free: sym(&lib, "fmi3FreeInstance"),
                enter_init: sym(&lib, "fmi3EnterInitializationMode"),
                exit_init: sym(&lib, "fmi3ExitInitializationMode"),
                terminate: sym(&lib, "fmi3Terminate"),
                reset: sym(&lib, "fmi3Reset"),
                get_f64: sym(&lib, "fmi3GetFloat64"),
                set_f64: sym(&lib, "fmi3SetFloat64"),
                get_i32: sym(&lib, "fmi3GetInt32"),
                set_i32: sym(&lib, "fmi3SetInt32"),
                do_step: sym(&lib, "fmi3DoStep"),
                _lib: lib,
            }
        }
    }
}

/// Messages an FMI 3.0 instance logged: (status, category, message).
type Log = Mutex<Vec<(Fmi3Status, String, String)>>;

/// The FMI 3.0 log message callback: appends to the [`Log`] the environment points to.
unsafe extern "C" fn log_message(
    env: Fmi3InstanceEnvironment,
    status: Fmi3Status,
    category: Fmi3String,
    message: Fmi3String,
) {
    // SAFETY: every instance of these tests gets a `&Log` as its environment, alive
    // for the instance's life, and the FMU passes NUL-terminated strings.
    let (log, category, message) = unsafe {
        (
            &*env.cast::<Log>(),
            CStr::from_ptr(category).to_string_lossy().into_owned(),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    log.lock().unwrap().push((status, category, message));
}

fn packed_library(version: FmiVersion) -> (tempfile::TempDir, Library) {
    let dir = tempfile::tempdir().unwrap();
    let fmu = packed(dir.path(), version);
    let lib = load(&fmu, version, dir.path());
    (dir, lib)
}

/// Parameters other than the paper's nominal ones, and a non-zero initial state.
fn custom() -> (CstrParams, CstrState) {
    (
        CstrParams {
            da: 0.078,
            phi: 19.5,
            b: 7.6,
            beta: 0.32,
        },
        CstrState { x1: 0.12, x2: 0.9 },
    )
}

const PARAMETER_VRS: [u32; 6] = [vr::DA, vr::PHI, vr::B, vr::BETA, vr::X1_0, vr::X2_0];

fn parameter_values(p: &CstrParams, x0: CstrState) -> [f64; 6] {
    [p.da, p.phi, p.b, p.beta, x0.x1, x0.x2]
}

/// Run the FMI 2.0 FMU over [`STEPS`] steps of h = Ts; returns (y, x1) at k = 0..=STEPS.
fn run_fmi2(api: &Fmi2, p: &CstrParams, x0: CstrState, substeps: i32) -> Vec<(f64, f64)> {
    let callbacks = Fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let guid = std::ffi::CString::new(GUID_FMI2).unwrap();
    // SAFETY: the FMI 2.0 calling sequence with valid arguments: arrays of the lengths
    // passed, NUL-terminated strings, an instance used until it is freed.
    unsafe {
        let c = (api.instantiate)(
            c"cstr".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            &callbacks,
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!((api.setup)(c, 0, 0.0, 0.0, 1, 60.0), FMI2_OK);
        let values = parameter_values(p, x0);
        assert_eq!(
            (api.set_real)(c, PARAMETER_VRS.as_ptr(), 6, values.as_ptr()),
            FMI2_OK
        );
        assert_eq!((api.set_integer)(c, &vr::SUBSTEPS, 1, &substeps), FMI2_OK);
        assert_eq!((api.enter_init)(c), FMI2_OK);
        assert_eq!((api.set_real)(c, &vr::U, 1, &input(0)), FMI2_OK);
        assert_eq!((api.exit_init)(c), FMI2_OK);
        let outputs = [vr::Y, vr::X1];
        let get = || {
            let mut v = [0.0; 2];
            assert_eq!(
                (api.get_real)(c, outputs.as_ptr(), 2, v.as_mut_ptr()),
                FMI2_OK
            );
            (v[0], v[1])
        };
        let mut out = vec![get()];
        let mut t = 0.0;
        for k in 0..STEPS {
            assert_eq!((api.set_real)(c, &vr::U, 1, &input(k)), FMI2_OK);
            assert_eq!((api.do_step)(c, t, TS, 1), FMI2_OK, "k = {k}");
            t += TS;
            out.push(get());
        }
        assert_eq!((api.terminate)(c), FMI2_OK);
        (api.free)(c);
        out
    }
}

/// Run the FMI 3.0 FMU over [`STEPS`] steps of h = Ts; returns (y, x1) at k = 0..=STEPS.
fn run_fmi3(api: &Fmi3, p: &CstrParams, x0: CstrState, substeps: i32) -> Vec<(f64, f64)> {
    let log = Log::default();
    let token = std::ffi::CString::new(INSTANTIATION_TOKEN_FMI3).unwrap();
    // SAFETY: the FMI 3.0 calling sequence with valid arguments: arrays of the lengths
    // passed, NUL-terminated strings, out-pointers to locals, the log outliving the
    // instance.
    let out = unsafe {
        let c = (api.instantiate)(
            c"cstr".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            false,
            false,
            std::ptr::null(),
            0,
            (&raw const log).cast_mut().cast(),
            Some(log_message),
            None,
        );
        assert!(!c.is_null());
        let values = parameter_values(p, x0);
        assert_eq!(
            (api.set_f64)(c, PARAMETER_VRS.as_ptr(), 6, values.as_ptr(), 6),
            FMI3_OK
        );
        assert_eq!((api.set_i32)(c, &vr::SUBSTEPS, 1, &substeps, 1), FMI3_OK);
        let mut n = -1;
        assert_eq!((api.get_i32)(c, &vr::SUBSTEPS, 1, &mut n, 1), FMI3_OK);
        assert_eq!(n, substeps);
        assert_eq!((api.enter_init)(c, false, 0.0, 0.0, true, 60.0), FMI3_OK);
        assert_eq!((api.set_f64)(c, &vr::U, 1, &input(0), 1), FMI3_OK);
        assert_eq!((api.exit_init)(c), FMI3_OK);
        let outputs = [vr::Y, vr::X1];
        let get = || {
            let mut v = [0.0; 2];
            assert_eq!(
                (api.get_f64)(c, outputs.as_ptr(), 2, v.as_mut_ptr(), 2),
                FMI3_OK
            );
            (v[0], v[1])
        };
        let mut out = vec![get()];
        let mut t = 0.0;
        for k in 0..STEPS {
            assert_eq!((api.set_f64)(c, &vr::U, 1, &input(k), 1), FMI3_OK);
            let (mut event, mut terminate, mut early, mut last) = (true, true, true, -1.0);
            assert_eq!(
                (api.do_step)(
                    c,
                    t,
                    TS,
                    true,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last
                ),
                FMI3_OK,
                "k = {k}"
            );
            assert!(!event && !terminate && !early);
            assert_eq!(last, t + TS);
            t += TS;
            out.push(get());
        }
        let mut time = 0.0;
        assert_eq!((api.get_f64)(c, &vr::TIME, 1, &mut time, 1), FMI3_OK);
        assert_eq!(time, t);
        assert_eq!((api.terminate)(c), FMI3_OK);
        (api.free)(c);
        out
    };
    assert!(log.lock().unwrap().is_empty(), "{:?}", log.lock().unwrap());
    out
}

/// Assert `fmu` equals the direct iteration bit for bit.
fn assert_bit_identical(fmu: &[(f64, f64)], p: &CstrParams, x0: CstrState, substeps: u32) {
    let direct = reference(p, x0, substeps, STEPS, |_| TS);
    assert_eq!(fmu.len(), direct.len());
    for (k, (&(y, x1), x)) in fmu.iter().zip(&direct).enumerate() {
        assert_eq!(y.to_bits(), x.x2.to_bits(), "y at k = {k}: {y} vs {}", x.x2);
        assert_eq!(
            x1.to_bits(),
            x.x1.to_bits(),
            "x1 at k = {k}: {x1} vs {}",
            x.x1
        );
    }
    // The run left the neighbourhood of the start: the comparison saw real dynamics.
    let span = direct
        .iter()
        .map(|x| x.x2)
        .fold(f64::NEG_INFINITY, f64::max)
        - direct.iter().map(|x| x.x2).fold(f64::INFINITY, f64::min);
    assert!(span > 0.5, "y varied by {span} only");
}

#[test]
fn fmi2_steps_are_bit_identical_to_step_discrete_and_step_rk4() {
    let (_dir, lib) = packed_library(FmiVersion::Fmi2);
    let api = Fmi2::load(lib);
    let nominal = CstrParams::default();
    let rest = CstrState { x1: 0.0, x2: 0.0 };
    assert_bit_identical(&run_fmi2(&api, &nominal, rest, 0), &nominal, rest, 0);
    assert_bit_identical(&run_fmi2(&api, &nominal, rest, 10), &nominal, rest, 10);
    let (p, x0) = custom();
    assert_bit_identical(&run_fmi2(&api, &p, x0, 0), &p, x0, 0);
    assert_bit_identical(&run_fmi2(&api, &p, x0, 10), &p, x0, 10);
}

#[test]
fn fmi3_steps_are_bit_identical_to_step_discrete_and_step_rk4() {
    let (_dir, lib) = packed_library(FmiVersion::Fmi3);
    let api = Fmi3::load(lib);
    let nominal = CstrParams::default();
    let rest = CstrState { x1: 0.0, x2: 0.0 };
    assert_bit_identical(&run_fmi3(&api, &nominal, rest, 0), &nominal, rest, 0);
    assert_bit_identical(&run_fmi3(&api, &nominal, rest, 10), &nominal, rest, 10);
    let (p, x0) = custom();
    assert_bit_identical(&run_fmi3(&api, &p, x0, 0), &p, x0, 0);
    assert_bit_identical(&run_fmi3(&api, &p, x0, 10), &p, x0, 10);
}

/// Every function of fmi2FunctionTypes.h a co-simulation FMU provides.
const FMI2_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// Every function of fmi3FunctionTypes.h.
const FMI3_FUNCTIONS: [&str; 75] = [
    "fmi3GetVersion",
    "fmi3SetDebugLogging",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterEventMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt8",
    "fmi3GetUInt8",
    "fmi3GetInt16",
    "fmi3GetUInt16",
    "fmi3GetInt32",
    "fmi3GetUInt32",
    "fmi3GetInt64",
    "fmi3GetUInt64",
    "fmi3GetBoolean",
    "fmi3GetString",
    "fmi3GetBinary",
    "fmi3GetClock",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt8",
    "fmi3SetUInt8",
    "fmi3SetInt16",
    "fmi3SetUInt16",
    "fmi3SetInt32",
    "fmi3SetUInt32",
    "fmi3SetInt64",
    "fmi3SetUInt64",
    "fmi3SetBoolean",
    "fmi3SetString",
    "fmi3SetBinary",
    "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives",
    "fmi3DoStep",
    "fmi3ActivateModelPartition",
];

#[test]
fn every_function_of_both_headers_is_exported_and_the_versions_are_right() {
    for version in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
        let (_dir, lib) = packed_library(version);
        // One library answers both standards: every symbol of both headers, whichever
        // archive it came from.
        for name in FMI2_FUNCTIONS.iter().chain(FMI3_FUNCTIONS.iter()) {
            // SAFETY: only the address is looked up, never called through this type.
            let _: *const c_void = unsafe { sym(&lib, name) };
        }
        let text = |name: &str| {
            // SAFETY: `const char* (void)` returning a static string, per
            // fmi2/fmi3FunctionTypes.h.
            unsafe {
                let f: unsafe extern "C" fn() -> *const c_char = sym(&lib, name);
                CStr::from_ptr(f()).to_str().unwrap().to_string()
            }
        };
        assert_eq!(text("fmi2GetVersion"), "2.0");
        assert_eq!(text("fmi2GetTypesPlatform"), "default");
        assert_eq!(text("fmi3GetVersion"), "3.0");
    }
}

#[test]
fn fmi2_instantiate_checks_the_guid_and_the_interface_type() {
    let (_dir, lib) = packed_library(FmiVersion::Fmi2);
    let api = Fmi2::load(lib);
    let callbacks = Fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let guid = std::ffi::CString::new(GUID_FMI2).unwrap();
    let token3 = std::ffi::CString::new(INSTANTIATION_TOKEN_FMI3).unwrap();
    // SAFETY: valid strings and callbacks; the instance that is created is freed.
    unsafe {
        let inst = |guid: &CStr, kind: c_int, name: &CStr| {
            (api.instantiate)(
                name.as_ptr(),
                kind,
                guid.as_ptr(),
                std::ptr::null(),
                &callbacks,
                0,
                0,
            )
        };
        assert!(inst(&token3, FMI2_CO_SIMULATION, c"a").is_null());
        assert!(inst(c"{}", FMI2_CO_SIMULATION, c"a").is_null());
        assert!(inst(&guid, FMI2_MODEL_EXCHANGE, c"a").is_null());
        assert!(inst(&guid, FMI2_CO_SIMULATION, c"").is_null());
        let c = inst(&guid, FMI2_CO_SIMULATION, c"a");
        assert!(!c.is_null());
        // No callbacks at all: null, not a crash.
        assert!(
            (api.instantiate)(
                c"a".as_ptr(),
                FMI2_CO_SIMULATION,
                guid.as_ptr(),
                std::ptr::null(),
                std::ptr::null(),
                0,
                0
            )
            .is_null()
        );
        // Out of sequence: no step before initialisation.
        assert_eq!((api.do_step)(c, 0.0, TS, 1), FMI2_ERROR);
        (api.free)(c);
    }
}

#[test]
fn fmi3_instantiate_checks_the_token_and_logs_why() {
    let (_dir, lib) = packed_library(FmiVersion::Fmi3);
    let api = Fmi3::load(lib);
    let log = Log::default();
    let token = std::ffi::CString::new(INSTANTIATION_TOKEN_FMI3).unwrap();
    let guid2 = std::ffi::CString::new(GUID_FMI2).unwrap();
    // SAFETY: valid strings, the log outliving every instance; none is created.
    unsafe {
        let inst = |token: &CStr, event_mode: bool| {
            (api.instantiate)(
                c"cstr".as_ptr(),
                token.as_ptr(),
                std::ptr::null(),
                false,
                false,
                event_mode,
                false,
                std::ptr::null(),
                0,
                (&raw const log).cast_mut().cast(),
                Some(log_message),
                None,
            )
        };
        assert!(inst(&guid2, false).is_null());
        assert!(inst(&token, true).is_null());
    }
    let log = log.into_inner().unwrap();
    assert_eq!(log.len(), 2, "{log:?}");
    assert!(
        log.iter()
            .all(|(s, c, _)| *s == FMI3_ERROR && c == "logStatusError")
    );
    assert!(log[0].2.contains("instantiationToken"), "{}", log[0].2);
    assert!(log[1].2.contains("Event Mode"), "{}", log[1].2);
}

/// Step a diverging CSTR (Da = 1000) until DoStep fails; returns the failing step.
fn diverge(mut step: impl FnMut(usize) -> c_int, error: c_int) -> usize {
    for k in 0..100 {
        let s = step(k);
        if s == error {
            return k;
        }
        assert_eq!(s, 0, "k = {k}");
    }
    panic!("the state never became non-finite");
}

#[test]
fn fmi3_a_non_finite_state_is_an_error_logged_as_log_status_error() {
    let (_dir, lib) = packed_library(FmiVersion::Fmi3);
    let api = Fmi3::load(lib);
    let log = Log::default();
    let token = std::ffi::CString::new(INSTANTIATION_TOKEN_FMI3).unwrap();
    // SAFETY: the FMI 3.0 calling sequence with valid arguments, the log outliving the
    // instance.
    unsafe {
        let c = (api.instantiate)(
            c"diverging".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            false,
            false,
            std::ptr::null(),
            0,
            (&raw const log).cast_mut().cast(),
            Some(log_message),
            None,
        );
        assert!(!c.is_null());
        assert_eq!((api.set_f64)(c, &vr::DA, 1, &1000.0, 1), FMI3_OK);
        assert_eq!((api.enter_init)(c, false, 0.0, 0.0, false, 0.0), FMI3_OK);
        assert_eq!((api.exit_init)(c), FMI3_OK);
        let mut last = 0.0;
        let k = diverge(
            |k| {
                let (mut e, mut t, mut r) = (false, false, false);
                (api.do_step)(
                    c,
                    k as f64 * TS,
                    TS,
                    true,
                    &mut e,
                    &mut t,
                    &mut r,
                    &mut last,
                )
            },
            FMI3_ERROR,
        );
        assert_eq!(
            last,
            k as f64 * TS,
            "the last successful time is the step's start"
        );
        // The state before the failed step is kept and readable.
        let mut y = f64::NAN;
        assert_eq!((api.get_f64)(c, &vr::Y, 1, &mut y, 1), FMI3_OK);
        assert!(y.is_finite());
        // No further steps; Reset starts over.
        assert_eq!(
            (api.do_step)(
                c, 0.0, TS, true, &mut false, &mut false, &mut false, &mut last
            ),
            FMI3_ERROR
        );
        assert_eq!((api.reset)(c), FMI3_OK);
        assert_eq!((api.enter_init)(c, false, 0.0, 0.0, false, 0.0), FMI3_OK);
        assert_eq!((api.exit_init)(c), FMI3_OK);
        assert_eq!(
            (api.do_step)(
                c, 0.0, TS, true, &mut false, &mut false, &mut false, &mut last
            ),
            FMI3_OK
        );
        (api.free)(c);
    }
    let log = log.into_inner().unwrap();
    let (status, category, message) = &log[0];
    assert_eq!((*status, category.as_str()), (FMI3_ERROR, "logStatusError"));
    assert!(
        message.contains("[diverging] fmi3DoStep: the state is not finite"),
        "{message}"
    );
    assert!(log[1].2.contains("not allowed in Error"), "{log:?}");
}

#[test]
fn fmi2_a_non_finite_state_is_an_error() {
    // The FMI 2.0 logger is variadic, which stable Rust cannot define: its messages are
    // checked through fmpy's logger (tests/it/fmpy.rs).
    let (_dir, lib) = packed_library(FmiVersion::Fmi2);
    let api = Fmi2::load(lib);
    let callbacks = Fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let guid = std::ffi::CString::new(GUID_FMI2).unwrap();
    // SAFETY: the FMI 2.0 calling sequence with valid arguments.
    unsafe {
        let c = (api.instantiate)(
            c"diverging".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            &callbacks,
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!((api.set_real)(c, &vr::DA, 1, &1000.0), FMI2_OK);
        assert_eq!((api.enter_init)(c), FMI2_OK);
        assert_eq!((api.exit_init)(c), FMI2_OK);
        diverge(|k| (api.do_step)(c, k as f64 * TS, TS, 1), FMI2_ERROR);
        assert_eq!((api.do_step)(c, 0.0, TS, 1), FMI2_ERROR);
        assert_eq!((api.terminate)(c), FMI2_ERROR);
        assert_eq!((api.reset)(c), FMI2_OK);
        (api.free)(c);
    }
}

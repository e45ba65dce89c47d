//! The FMI 3.0 interface: every function of `fmi3FunctionTypes.h` with the C ABI
//! (importers such as fmpy resolve them all when they load the library), co-simulation
//! implemented over one [`Cstr`] per instance.
//!
//! Implemented: `fmi3GetVersion`, `fmi3SetDebugLogging`, `fmi3InstantiateCoSimulation`,
//! `fmi3FreeInstance`, `fmi3EnterInitializationMode`, `fmi3ExitInitializationMode`,
//! `fmi3Terminate`, `fmi3Reset`, `fmi3GetFloat64`/`fmi3SetFloat64`,
//! `fmi3GetInt32`/`fmi3SetInt32` (`substeps`) and `fmi3DoStep`. The getters and setters of
//! the other types accept an empty request (there are no variables of those types).
//! Everything else — Model Exchange, Scheduled Execution, Event Mode, Configuration Mode,
//! clocks, FMU states, derivatives — logs why and returns `fmi3Error`
//! (`fmi3InstantiateModelExchange`/`…ScheduledExecution` return null).
//!
//! Errors are reported through the log message callback under `logStatusError`, whatever
//! `loggingOn` says (hil_cstr has no debug messages).

use std::ffi::{CStr, CString, c_char, c_int, c_void};

use crate::model::{Cstr, Phase, StepError, VariableError};
use crate::{INSTANTIATION_TOKEN_FMI3, c_message, c_text};

/// `fmi3Instance`.
pub type Fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`: the importer's pointer, handed back to its callbacks.
pub type Fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState` (never produced by this FMU).
pub type Fmi3FmuState = *mut c_void;
/// `fmi3ValueReference`.
pub type Fmi3ValueReference = u32;
/// `fmi3Float32`.
pub type Fmi3Float32 = f32;
/// `fmi3Float64`.
pub type Fmi3Float64 = f64;
/// `fmi3Int8`.
pub type Fmi3Int8 = i8;
/// `fmi3UInt8`.
pub type Fmi3UInt8 = u8;
/// `fmi3Int16`.
pub type Fmi3Int16 = i16;
/// `fmi3UInt16`.
pub type Fmi3UInt16 = u16;
/// `fmi3Int32`.
pub type Fmi3Int32 = i32;
/// `fmi3UInt32`.
pub type Fmi3UInt32 = u32;
/// `fmi3Int64`.
pub type Fmi3Int64 = i64;
/// `fmi3UInt64`.
pub type Fmi3UInt64 = u64;
/// `fmi3Boolean` (C `bool`).
pub type Fmi3Boolean = bool;
/// `fmi3Char`.
pub type Fmi3Char = c_char;
/// `fmi3String`.
pub type Fmi3String = *const c_char;
/// `fmi3Byte`.
pub type Fmi3Byte = u8;
/// `fmi3Binary` (`const fmi3Byte*`).
pub type Fmi3Binary = *const Fmi3Byte;
/// `fmi3Clock` (C `bool`).
pub type Fmi3Clock = bool;
/// `fmi3Status` (a C enum).
pub type Fmi3Status = c_int;
/// `fmi3DependencyKind` (a C enum).
pub type Fmi3DependencyKind = c_int;
/// `fmi3IntervalQualifier` (a C enum).
pub type Fmi3IntervalQualifier = c_int;

/// `fmi3OK`.
pub const FMI3_OK: Fmi3Status = 0;
/// `fmi3Warning`.
pub const FMI3_WARNING: Fmi3Status = 1;
/// `fmi3Discard`.
pub const FMI3_DISCARD: Fmi3Status = 2;
/// `fmi3Error`.
pub const FMI3_ERROR: Fmi3Status = 3;
/// `fmi3Fatal`.
pub const FMI3_FATAL: Fmi3Status = 4;

/// `fmi3LogMessageCallback`.
pub type Fmi3LogMessageCallback =
    unsafe extern "C" fn(Fmi3InstanceEnvironment, Fmi3Status, Fmi3String, Fmi3String);
/// `fmi3ClockUpdateCallback`.
pub type Fmi3ClockUpdateCallback = unsafe extern "C" fn(Fmi3InstanceEnvironment);
/// `fmi3IntermediateUpdateCallback`.
pub type Fmi3IntermediateUpdateCallback = unsafe extern "C" fn(
    Fmi3InstanceEnvironment,
    Fmi3Float64,
    Fmi3Boolean,
    Fmi3Boolean,
    Fmi3Boolean,
    Fmi3Boolean,
    *mut Fmi3Boolean,
    *mut Fmi3Float64,
);
/// `fmi3LockPreemptionCallback`.
pub type Fmi3LockPreemptionCallback = unsafe extern "C" fn();
/// `fmi3UnlockPreemptionCallback`.
pub type Fmi3UnlockPreemptionCallback = unsafe extern "C" fn();

/// One FMI 3.0 instance.
struct Instance {
    name: CString,
    log_message: Option<Fmi3LogMessageCallback>,
    environment: Fmi3InstanceEnvironment,
    phase: Phase,
    model: Cstr,
}

/// Call `log_message` with category `logStatusError`.
fn log_to(
    log_message: Option<Fmi3LogMessageCallback>,
    environment: Fmi3InstanceEnvironment,
    instance_name: &CStr,
    message: &str,
) {
    let Some(log_message) = log_message else {
        return;
    };
    let text = c_message(&format!("[{}] {message}", instance_name.to_string_lossy()));
    // SAFETY: the importer's fmi3LogMessageCallback, called with its declared arguments;
    // both strings are NUL-terminated and outlive the call.
    unsafe {
        log_message(
            environment,
            FMI3_ERROR,
            c"logStatusError".as_ptr(),
            text.as_ptr(),
        );
    }
}

impl Instance {
    /// Log `message` as an error of `function` and return `fmi3Error`.
    fn error(&self, function: &str, message: impl std::fmt::Display) -> Fmi3Status {
        log_to(
            self.log_message,
            self.environment,
            &self.name,
            &format!("{function}: {message}"),
        );
        FMI3_ERROR
    }

    /// `fmi3Error` unless the instance is in `allowed`.
    fn expect_phase(&self, function: &str, allowed: &[Phase]) -> Result<(), Fmi3Status> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            Err(self.error(function, format!("not allowed in {}", self.phase.name())))
        }
    }
}

/// The instance behind `instance`, or `None` for a null pointer.
///
/// # Safety
///
/// `instance` is null or a pointer returned by [`fmi3InstantiateCoSimulation`] and not yet
/// freed, used by one thread at a time.
unsafe fn get<'a>(instance: Fmi3Instance) -> Option<&'a mut Instance> {
    // SAFETY: null or a live, exclusively used `Box<Instance>` pointer (the caller's contract).
    unsafe { instance.cast::<Instance>().as_mut() }
}

/// Log that `function` is not supported and return `fmi3Error`.
///
/// # Safety
///
/// `instance` is null or live (see [`get`]).
unsafe fn unsupported_call(instance: Fmi3Instance, function: &str, why: &str) -> Fmi3Status {
    // SAFETY: null or live (the caller's contract).
    match unsafe { get(instance) } {
        Some(inst) => inst.error(function, format!("not supported by hil_cstr ({why})")),
        None => FMI3_ERROR,
    }
}

/// Check the scalar request shape (`n_values == n_value_references`, arrays non-null when
/// non-empty); `Err` after logging.
fn check_shape<T>(
    inst: &Instance,
    function: &str,
    vrs: *const Fmi3ValueReference,
    nvr: usize,
    values: *const T,
    n_values: usize,
) -> Result<(), Fmi3Status> {
    if n_values != nvr {
        return Err(inst.error(
            function,
            format!("nValues = {n_values} for {nvr} value references (all variables are scalars)"),
        ));
    }
    if nvr > 0 && (vrs.is_null() || values.is_null()) {
        return Err(inst.error(function, "null value reference or value array"));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Inquire version numbers and set debug logging
// ---------------------------------------------------------------------------------------

/// `fmi3GetVersion`: `"3.0"`.
///
/// # Safety
///
/// None: the returned string is static.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// `fmi3SetDebugLogging`: every named category must be the model description's
/// `logStatusError`. The switch changes nothing: hil_cstr has no debug messages, and its
/// error messages are always logged.
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`];
/// `categories` is null or holds `n_categories` NUL-terminated strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: Fmi3Instance,
    logging_on: Fmi3Boolean,
    n_categories: usize,
    categories: *const Fmi3String,
) -> Fmi3Status {
    let _ = logging_on;
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    if n_categories > 0 {
        if categories.is_null() {
            return inst.error("fmi3SetDebugLogging", "null category array");
        }
        // SAFETY: non-null, `n_categories` elements (this function's contract).
        let names = unsafe { std::slice::from_raw_parts(categories, n_categories) };
        for &name in names {
            // SAFETY: null or NUL-terminated (this function's contract).
            let text = unsafe { c_text(name) };
            if text != crate::LOG_STATUS_ERROR {
                return inst.error(
                    "fmi3SetDebugLogging",
                    format!("unknown log category {text:?} (hil_cstr has logStatusError)"),
                );
            }
        }
    }
    FMI3_OK
}

// ---------------------------------------------------------------------------------------
// Creation and destruction of FMU instances
// ---------------------------------------------------------------------------------------

/// `fmi3InstantiateModelExchange`: hil_cstr is co-simulation only; logs and returns null.
///
/// # Safety
///
/// `log_message`, if any, is callable with `instance_environment`; the strings are null or
/// NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    resource_path: Fmi3String,
    visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
) -> Fmi3Instance {
    let _ = (instantiation_token, resource_path, visible, logging_on);
    // SAFETY: null or NUL-terminated (this function's contract).
    let name = CString::new(unsafe { c_text(instance_name) }.as_bytes()).unwrap_or_default();
    log_to(
        log_message,
        instance_environment,
        &name,
        "fmi3InstantiateModelExchange: hil_cstr is a co-simulation FMU only",
    );
    std::ptr::null_mut()
}

/// `fmi3InstantiateCoSimulation`: a new instance, or null (after logging why) if the token
/// is not [`INSTANTIATION_TOKEN_FMI3`], `instance_name` is null or empty, `event_mode_used`
/// is true (`hasEventMode="false"`) or intermediate variables are requested (there are
/// none). `resource_path`, `visible`, `logging_on`, `early_return_allowed` (the FMU never
/// returns early) and `intermediate_update` are not used.
///
/// # Safety
///
/// `log_message`, if any, stays callable with `instance_environment` for the instance's
/// life; the strings are null or NUL-terminated.
#[allow(
    clippy::too_many_arguments,
    reason = "the signature is fmi3InstantiateCoSimulationTYPE"
)]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    resource_path: Fmi3String,
    visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    early_return_allowed: Fmi3Boolean,
    required_intermediate_variables: *const Fmi3ValueReference,
    n_required_intermediate_variables: usize,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
    intermediate_update: Option<Fmi3IntermediateUpdateCallback>,
) -> Fmi3Instance {
    let _ = (
        resource_path,
        visible,
        logging_on,
        early_return_allowed,
        required_intermediate_variables,
        intermediate_update,
    );
    let name = if instance_name.is_null() {
        CString::default()
    } else {
        // SAFETY: non-null and NUL-terminated (this function's contract).
        unsafe { CStr::from_ptr(instance_name) }.to_owned()
    };
    let fail = |message: String| {
        log_to(
            log_message,
            instance_environment,
            &name,
            &format!("fmi3InstantiateCoSimulation: {message}"),
        );
        std::ptr::null_mut()
    };
    if name.is_empty() {
        return fail("instanceName is null or empty".into());
    }
    // SAFETY: null or NUL-terminated (this function's contract).
    let token = unsafe { c_text(instantiation_token) };
    if token != INSTANTIATION_TOKEN_FMI3 {
        return fail(format!(
            "instantiationToken {token} does not match this FMU's {INSTANTIATION_TOKEN_FMI3} \
             (modelDescription.xml of another build?)"
        ));
    }
    if event_mode_used {
        return fail(
            "eventModeUsed = true, but hil_cstr has no Event Mode (hasEventMode=\"false\")".into(),
        );
    }
    if n_required_intermediate_variables > 0 {
        return fail(format!(
            "{n_required_intermediate_variables} required intermediate variables requested; hil_cstr has none"
        ));
    }
    let inst = Box::new(Instance {
        name,
        log_message,
        environment: instance_environment,
        phase: Phase::Instantiated,
        model: Cstr::default(),
    });
    Box::into_raw(inst).cast()
}

/// `fmi3InstantiateScheduledExecution`: hil_cstr is co-simulation only; logs and returns
/// null.
///
/// # Safety
///
/// `log_message`, if any, is callable with `instance_environment`; the strings are null or
/// NUL-terminated.
#[allow(
    clippy::too_many_arguments,
    reason = "the signature is fmi3InstantiateScheduledExecutionTYPE"
)]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    resource_path: Fmi3String,
    visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
    clock_update: Option<Fmi3ClockUpdateCallback>,
    lock_preemption: Option<Fmi3LockPreemptionCallback>,
    unlock_preemption: Option<Fmi3UnlockPreemptionCallback>,
) -> Fmi3Instance {
    let _ = (
        instantiation_token,
        resource_path,
        visible,
        logging_on,
        clock_update,
        lock_preemption,
        unlock_preemption,
    );
    // SAFETY: null or NUL-terminated (this function's contract).
    let name = CString::new(unsafe { c_text(instance_name) }.as_bytes()).unwrap_or_default();
    log_to(
        log_message,
        instance_environment,
        &name,
        "fmi3InstantiateScheduledExecution: hil_cstr is a co-simulation FMU only",
    );
    std::ptr::null_mut()
}

/// `fmi3FreeInstance`: release the instance (null is ignored).
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; it is
/// dangling afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(instance: Fmi3Instance) {
    if !instance.is_null() {
        // SAFETY: a live pointer from Box::into_raw in fmi3InstantiateCoSimulation, freed once.
        drop(unsafe { Box::from_raw(instance.cast::<Instance>()) });
    }
}

// ---------------------------------------------------------------------------------------
// Enter and exit initialization mode, terminate and reset
// ---------------------------------------------------------------------------------------

/// `fmi3EnterInitializationMode`: record the start time (tolerance and stop time are not
/// needed: the step is exact for any h).
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: Fmi3Instance,
    tolerance_defined: Fmi3Boolean,
    tolerance: Fmi3Float64,
    start_time: Fmi3Float64,
    stop_time_defined: Fmi3Boolean,
    stop_time: Fmi3Float64,
) -> Fmi3Status {
    let _ = (tolerance_defined, tolerance, stop_time_defined, stop_time);
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    if let Err(s) = inst.expect_phase("fmi3EnterInitializationMode", &[Phase::Instantiated]) {
        return s;
    }
    if !start_time.is_finite() {
        return inst.error(
            "fmi3EnterInitializationMode",
            format!("startTime = {start_time}"),
        );
    }
    inst.model.start_time = start_time;
    inst.phase = Phase::Initialization;
    FMI3_OK
}

/// `fmi3ExitInitializationMode`: the state starts at (x1_0, x2_0); Step Mode follows (no
/// Event Mode).
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: Fmi3Instance) -> Fmi3Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    if let Err(s) = inst.expect_phase("fmi3ExitInitializationMode", &[Phase::Initialization]) {
        return s;
    }
    inst.model.initialize();
    inst.phase = Phase::Stepping;
    FMI3_OK
}

/// `fmi3Terminate`.
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(instance: Fmi3Instance) -> Fmi3Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    if let Err(s) = inst.expect_phase("fmi3Terminate", &[Phase::Stepping]) {
        return s;
    }
    inst.phase = Phase::Terminated;
    FMI3_OK
}

/// `fmi3Reset`: back to Instantiated with the start values.
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(instance: Fmi3Instance) -> Fmi3Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    inst.model = Cstr::default();
    inst.phase = Phase::Instantiated;
    FMI3_OK
}

// ---------------------------------------------------------------------------------------
// Getting and setting variable values
// ---------------------------------------------------------------------------------------

/// `fmi3GetFloat64`: `u`, `y`, `x1`, the Float64 parameters and `time` (any phase; before
/// the end of initialisation the outputs are the initial unknowns y = x2_0, x1 = x1_0).
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; non-null
/// `value_references` holds `n_value_references` elements, non-null `values` `n_values`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: Fmi3Instance,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    values: *mut Fmi3Float64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    let f = "fmi3GetFloat64";
    if let Err(s) = check_shape(
        inst,
        f,
        value_references,
        n_value_references,
        values,
        n_values,
    ) {
        return s;
    }
    for i in 0..n_value_references {
        // SAFETY: i < n_value_references, the array's length (this function's contract).
        let r = unsafe { *value_references.add(i) };
        match inst.model.get_real(inst.phase, r) {
            // SAFETY: i < n_values = n_value_references, writable (this function's contract).
            Ok(x) => unsafe { *values.add(i) = x },
            Err(e) => return inst.error(f, e),
        }
    }
    FMI3_OK
}

/// `fmi3SetFloat64`: `u` and the tunable parameters (`da`, `phi`, `b`, `beta`) from
/// instantiation through Step Mode, `x1_0`/`x2_0` until initialisation ends; finite values
/// only.
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; non-null
/// `value_references` holds `n_value_references` elements, non-null `values` `n_values`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: Fmi3Instance,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    values: *const Fmi3Float64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    let f = "fmi3SetFloat64";
    if let Err(s) = check_shape(
        inst,
        f,
        value_references,
        n_value_references,
        values,
        n_values,
    ) {
        return s;
    }
    for i in 0..n_value_references {
        // SAFETY: i < n_value_references = n_values, both readable (this function's contract).
        let (r, v) = unsafe { (*value_references.add(i), *values.add(i)) };
        let phase = inst.phase;
        if let Err(e) = inst.model.set_real(phase, r, v) {
            return inst.error(f, e);
        }
    }
    FMI3_OK
}

/// `fmi3GetInt32`: `substeps`.
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; non-null
/// `value_references` holds `n_value_references` elements, non-null `values` `n_values`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt32(
    instance: Fmi3Instance,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    values: *mut Fmi3Int32,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    let f = "fmi3GetInt32";
    if let Err(s) = check_shape(
        inst,
        f,
        value_references,
        n_value_references,
        values,
        n_values,
    ) {
        return s;
    }
    for i in 0..n_value_references {
        // SAFETY: i < n_value_references, the array's length (this function's contract).
        let r = unsafe { *value_references.add(i) };
        match inst.model.get_integer(r) {
            // SAFETY: i < n_values = n_value_references, writable (this function's contract).
            Ok(x) => unsafe { *values.add(i) = x },
            Err(e) => return inst.error(f, e),
        }
    }
    FMI3_OK
}

/// `fmi3SetInt32`: `substeps` (≥ 0) until initialisation ends.
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; non-null
/// `value_references` holds `n_value_references` elements, non-null `values` `n_values`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: Fmi3Instance,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    values: *const Fmi3Int32,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    let f = "fmi3SetInt32";
    if let Err(s) = check_shape(
        inst,
        f,
        value_references,
        n_value_references,
        values,
        n_values,
    ) {
        return s;
    }
    for i in 0..n_value_references {
        // SAFETY: i < n_value_references = n_values, both readable (this function's contract).
        let (r, v) = unsafe { (*value_references.add(i), *values.add(i)) };
        let phase = inst.phase;
        if let Err(e) = inst.model.set_integer(phase, r, v) {
            return inst.error(f, e);
        }
    }
    FMI3_OK
}

/// A getter or setter of a type hil_cstr has no variable of: `fmi3OK` for an empty request,
/// else `fmi3Error` naming the first value reference.
///
/// # Safety
///
/// `instance` is null or live; non-null `value_references` holds `n_value_references`
/// elements.
unsafe fn no_variables_of_type(
    instance: Fmi3Instance,
    function: &str,
    type_name: &'static str,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
) -> Fmi3Status {
    // SAFETY: null or live (the caller's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    if n_value_references == 0 {
        return FMI3_OK;
    }
    if value_references.is_null() {
        return inst.error(function, "null value reference array");
    }
    // SAFETY: non-null with at least one element (the caller's contract).
    let first = unsafe { *value_references };
    inst.error(function, VariableError::Unknown(first, type_name))
}

/// Getters and setters `(instance, valueReferences, nValueReferences, values, nValues)` of
/// the types hil_cstr has no variables of.
macro_rules! no_variables {
    ($($name:ident, $ty:ty, $type_name:literal;)+) => {$(
        #[doc = concat!("`", stringify!($name), "`: hil_cstr has no ", $type_name,
            " variable; an empty request is `fmi3OK`, any other `fmi3Error` (logged).")]
        ///
        /// # Safety
        ///
        /// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`];
        /// non-null `value_references` holds `n_value_references` elements; `values` is not
        /// accessed.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            instance: Fmi3Instance,
            value_references: *const Fmi3ValueReference,
            n_value_references: usize,
            values: $ty,
            n_values: usize,
        ) -> Fmi3Status {
            let _ = (values, n_values);
            // SAFETY: forwarded from this function's contract.
            unsafe {
                no_variables_of_type(
                    instance,
                    stringify!($name),
                    $type_name,
                    value_references,
                    n_value_references,
                )
            }
        }
    )+};
}

no_variables! {
    fmi3GetFloat32, *mut Fmi3Float32, "Float32";
    fmi3GetInt8, *mut Fmi3Int8, "Int8";
    fmi3GetUInt8, *mut Fmi3UInt8, "UInt8";
    fmi3GetInt16, *mut Fmi3Int16, "Int16";
    fmi3GetUInt16, *mut Fmi3UInt16, "UInt16";
    fmi3GetUInt32, *mut Fmi3UInt32, "UInt32";
    fmi3GetInt64, *mut Fmi3Int64, "Int64";
    fmi3GetUInt64, *mut Fmi3UInt64, "UInt64";
    fmi3GetBoolean, *mut Fmi3Boolean, "Boolean";
    fmi3GetString, *mut Fmi3String, "String";
    fmi3SetFloat32, *const Fmi3Float32, "Float32";
    fmi3SetInt8, *const Fmi3Int8, "Int8";
    fmi3SetUInt8, *const Fmi3UInt8, "UInt8";
    fmi3SetInt16, *const Fmi3Int16, "Int16";
    fmi3SetUInt16, *const Fmi3UInt16, "UInt16";
    fmi3SetUInt32, *const Fmi3UInt32, "UInt32";
    fmi3SetInt64, *const Fmi3Int64, "Int64";
    fmi3SetUInt64, *const Fmi3UInt64, "UInt64";
    fmi3SetBoolean, *const Fmi3Boolean, "Boolean";
    fmi3SetString, *const Fmi3String, "String";
}

/// `fmi3GetBinary`: hil_cstr has no Binary variable; an empty request is `fmi3OK`, any
/// other `fmi3Error` (logged).
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; non-null
/// `value_references` holds `n_value_references` elements; the value arrays are not
/// accessed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: Fmi3Instance,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    value_sizes: *mut usize,
    values: *mut Fmi3Binary,
    n_values: usize,
) -> Fmi3Status {
    let _ = (value_sizes, values, n_values);
    // SAFETY: forwarded from this function's contract.
    unsafe {
        no_variables_of_type(
            instance,
            "fmi3GetBinary",
            "Binary",
            value_references,
            n_value_references,
        )
    }
}

/// `fmi3SetBinary`: hil_cstr has no Binary variable; an empty request is `fmi3OK`, any
/// other `fmi3Error` (logged).
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; non-null
/// `value_references` holds `n_value_references` elements; the value arrays are not
/// accessed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: Fmi3Instance,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    value_sizes: *const usize,
    values: *const Fmi3Binary,
    n_values: usize,
) -> Fmi3Status {
    let _ = (value_sizes, values, n_values);
    // SAFETY: forwarded from this function's contract.
    unsafe {
        no_variables_of_type(
            instance,
            "fmi3SetBinary",
            "Binary",
            value_references,
            n_value_references,
        )
    }
}

/// `fmi3GetClock`: hil_cstr has no clock; an empty request is `fmi3OK`, any other
/// `fmi3Error` (logged).
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; non-null
/// `value_references` holds `n_value_references` elements; `values` is not accessed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetClock(
    instance: Fmi3Instance,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    values: *mut Fmi3Clock,
) -> Fmi3Status {
    let _ = values;
    // SAFETY: forwarded from this function's contract.
    unsafe {
        no_variables_of_type(
            instance,
            "fmi3GetClock",
            "Clock",
            value_references,
            n_value_references,
        )
    }
}

/// `fmi3SetClock`: hil_cstr has no clock; an empty request is `fmi3OK`, any other
/// `fmi3Error` (logged).
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; non-null
/// `value_references` holds `n_value_references` elements; `values` is not accessed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetClock(
    instance: Fmi3Instance,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    values: *const Fmi3Clock,
) -> Fmi3Status {
    let _ = values;
    // SAFETY: forwarded from this function's contract.
    unsafe {
        no_variables_of_type(
            instance,
            "fmi3SetClock",
            "Clock",
            value_references,
            n_value_references,
        )
    }
}

// ---------------------------------------------------------------------------------------
// Co-simulation: DoStep
// ---------------------------------------------------------------------------------------

/// `fmi3DoStep`: one step from `current_communication_point` over
/// `communication_step_size` with `u` held: exactly one `step_discrete`/`step_rk4` call with
/// `ts = communication_step_size` ([`Cstr::do_step`]). The out-parameters (written when
/// non-null): no event handling needed, no termination requested, no early return,
/// `last_successful_time` the communication point reached (the start point after a failed
/// step). A non-finite result returns `fmi3Error` (logged under `logStatusError`) and leaves
/// the instance in its error state with the state before the step.
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; each
/// out-pointer is null or writable.
#[allow(clippy::too_many_arguments, reason = "the signature is fmi3DoStepTYPE")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    instance: Fmi3Instance,
    current_communication_point: Fmi3Float64,
    communication_step_size: Fmi3Float64,
    no_set_fmu_state_prior_to_current_point: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut Fmi3Float64,
) -> Fmi3Status {
    let _ = no_set_fmu_state_prior_to_current_point;
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { get(instance) }) else {
        return FMI3_ERROR;
    };
    let write_outs = |time: f64| {
        // SAFETY: each pointer is null or writable (this function's contract).
        unsafe {
            if let Some(p) = event_handling_needed.as_mut() {
                *p = false;
            }
            if let Some(p) = terminate_simulation.as_mut() {
                *p = false;
            }
            if let Some(p) = early_return.as_mut() {
                *p = false;
            }
            if let Some(p) = last_successful_time.as_mut() {
                *p = time;
            }
        }
    };
    if let Err(s) = inst.expect_phase("fmi3DoStep", &[Phase::Stepping]) {
        write_outs(inst.model.time);
        return s;
    }
    let result = inst
        .model
        .do_step(current_communication_point, communication_step_size);
    write_outs(match result {
        Ok(()) => inst.model.time,
        Err(_) => current_communication_point,
    });
    match result {
        Ok(()) => FMI3_OK,
        Err(e @ StepError::StepSize(_)) => inst.error("fmi3DoStep", e),
        Err(e) => {
            inst.phase = Phase::Error;
            inst.error("fmi3DoStep", e)
        }
    }
}

// ---------------------------------------------------------------------------------------
// Everything else: exported with the header's signature, answering fmi3Error
// ---------------------------------------------------------------------------------------

/// Functions `(instance, …) -> fmi3Status` that hil_cstr does not support.
macro_rules! unsupported {
    ($($name:ident($($arg:ident: $ty:ty),* $(,)?), $why:literal;)+) => {$(
        #[doc = concat!("`", stringify!($name), "`: not supported by hil_cstr (", $why,
            "); logs and returns `fmi3Error`.")]
        ///
        /// # Safety
        ///
        /// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; no
        /// other argument is accessed.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(instance: Fmi3Instance, $($arg: $ty),*) -> Fmi3Status {
            $(let _ = $arg;)*
            // SAFETY: forwarded from this function's contract.
            unsafe { unsupported_call(instance, stringify!($name), $why) }
        }
    )+};
}

unsupported! {
    fmi3EnterEventMode(), "hasEventMode=\"false\"";
    fmi3GetNumberOfVariableDependencies(
        value_reference: Fmi3ValueReference,
        n_dependencies: *mut usize,
    ), "the dependencies are in modelDescription.xml";
    fmi3GetVariableDependencies(
        dependent: Fmi3ValueReference,
        element_indices_of_dependent: *mut usize,
        independents: *mut Fmi3ValueReference,
        element_indices_of_independents: *mut usize,
        dependency_kinds: *mut Fmi3DependencyKind,
        n_dependencies: usize,
    ), "the dependencies are in modelDescription.xml";
    fmi3GetFMUState(fmu_state: *mut Fmi3FmuState), "canGetAndSetFMUState=\"false\"";
    fmi3SetFMUState(fmu_state: Fmi3FmuState), "canGetAndSetFMUState=\"false\"";
    fmi3SerializedFMUStateSize(fmu_state: Fmi3FmuState, size: *mut usize),
        "canSerializeFMUState=\"false\"";
    fmi3SerializeFMUState(
        fmu_state: Fmi3FmuState,
        serialized_state: *mut Fmi3Byte,
        size: usize,
    ), "canSerializeFMUState=\"false\"";
    fmi3DeserializeFMUState(
        serialized_state: *const Fmi3Byte,
        size: usize,
        fmu_state: *mut Fmi3FmuState,
    ), "canSerializeFMUState=\"false\"";
    fmi3GetDirectionalDerivative(
        unknowns: *const Fmi3ValueReference,
        n_unknowns: usize,
        knowns: *const Fmi3ValueReference,
        n_knowns: usize,
        seed: *const Fmi3Float64,
        n_seed: usize,
        sensitivity: *mut Fmi3Float64,
        n_sensitivity: usize,
    ), "providesDirectionalDerivatives=\"false\"";
    fmi3GetAdjointDerivative(
        unknowns: *const Fmi3ValueReference,
        n_unknowns: usize,
        knowns: *const Fmi3ValueReference,
        n_knowns: usize,
        seed: *const Fmi3Float64,
        n_seed: usize,
        sensitivity: *mut Fmi3Float64,
        n_sensitivity: usize,
    ), "providesAdjointDerivatives=\"false\"";
    fmi3EnterConfigurationMode(), "no structural parameters";
    fmi3ExitConfigurationMode(), "no structural parameters";
    fmi3GetIntervalDecimal(
        value_references: *const Fmi3ValueReference,
        n_value_references: usize,
        intervals: *mut Fmi3Float64,
        qualifiers: *mut Fmi3IntervalQualifier,
    ), "no clocks";
    fmi3GetIntervalFraction(
        value_references: *const Fmi3ValueReference,
        n_value_references: usize,
        counters: *mut Fmi3UInt64,
        resolutions: *mut Fmi3UInt64,
        qualifiers: *mut Fmi3IntervalQualifier,
    ), "no clocks";
    fmi3GetShiftDecimal(
        value_references: *const Fmi3ValueReference,
        n_value_references: usize,
        shifts: *mut Fmi3Float64,
    ), "no clocks";
    fmi3GetShiftFraction(
        value_references: *const Fmi3ValueReference,
        n_value_references: usize,
        counters: *mut Fmi3UInt64,
        resolutions: *mut Fmi3UInt64,
    ), "no clocks";
    fmi3SetIntervalDecimal(
        value_references: *const Fmi3ValueReference,
        n_value_references: usize,
        intervals: *const Fmi3Float64,
    ), "no clocks";
    fmi3SetIntervalFraction(
        value_references: *const Fmi3ValueReference,
        n_value_references: usize,
        counters: *const Fmi3UInt64,
        resolutions: *const Fmi3UInt64,
    ), "no clocks";
    fmi3SetShiftDecimal(
        value_references: *const Fmi3ValueReference,
        n_value_references: usize,
        shifts: *const Fmi3Float64,
    ), "no clocks";
    fmi3SetShiftFraction(
        value_references: *const Fmi3ValueReference,
        n_value_references: usize,
        counters: *const Fmi3UInt64,
        resolutions: *const Fmi3UInt64,
    ), "no clocks";
    fmi3EvaluateDiscreteStates(), "no Event Mode";
    fmi3UpdateDiscreteStates(
        discrete_states_need_update: *mut Fmi3Boolean,
        terminate_simulation: *mut Fmi3Boolean,
        nominals_of_continuous_states_changed: *mut Fmi3Boolean,
        values_of_continuous_states_changed: *mut Fmi3Boolean,
        next_event_time_defined: *mut Fmi3Boolean,
        next_event_time: *mut Fmi3Float64,
    ), "no Event Mode";
    fmi3EnterContinuousTimeMode(), "co-simulation only";
    fmi3CompletedIntegratorStep(
        no_set_fmu_state_prior_to_current_point: Fmi3Boolean,
        enter_event_mode: *mut Fmi3Boolean,
        terminate_simulation: *mut Fmi3Boolean,
    ), "co-simulation only";
    fmi3SetTime(time: Fmi3Float64), "co-simulation only";
    fmi3SetContinuousStates(continuous_states: *const Fmi3Float64, n_continuous_states: usize),
        "co-simulation only";
    fmi3GetContinuousStateDerivatives(derivatives: *mut Fmi3Float64, n_continuous_states: usize),
        "co-simulation only";
    fmi3GetEventIndicators(event_indicators: *mut Fmi3Float64, n_event_indicators: usize),
        "co-simulation only";
    fmi3GetContinuousStates(continuous_states: *mut Fmi3Float64, n_continuous_states: usize),
        "co-simulation only";
    fmi3GetNominalsOfContinuousStates(nominals: *mut Fmi3Float64, n_continuous_states: usize),
        "co-simulation only";
    fmi3GetNumberOfEventIndicators(n_event_indicators: *mut usize), "co-simulation only";
    fmi3GetNumberOfContinuousStates(n_continuous_states: *mut usize), "co-simulation only";
    fmi3EnterStepMode(), "Step Mode follows initialisation directly: no Event Mode";
    fmi3GetOutputDerivatives(
        value_references: *const Fmi3ValueReference,
        n_value_references: usize,
        orders: *const Fmi3Int32,
        values: *mut Fmi3Float64,
        n_values: usize,
    ), "maxOutputDerivativeOrder=\"0\"";
    fmi3ActivateModelPartition(clock_reference: Fmi3ValueReference, activation_time: Fmi3Float64),
        "co-simulation only";
}

/// `fmi3FreeFMUState`: `fmi3OK` for a null state (or a pointer to one: nothing to free, as
/// this FMU never hands out states), `fmi3Error` otherwise.
///
/// # Safety
///
/// `instance` is null or a live instance from [`fmi3InstantiateCoSimulation`]; `fmu_state`
/// is null or valid to read.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: Fmi3Instance,
    fmu_state: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: null or readable (this function's contract).
    match unsafe { fmu_state.as_ref() } {
        None => FMI3_OK,
        Some(s) if s.is_null() => FMI3_OK,
        // SAFETY: null or live (this function's contract).
        Some(_) => unsafe {
            unsupported_call(
                instance,
                "fmi3FreeFMUState",
                "this FMU never created that state",
            )
        },
    }
}

//! The FMI 2.0 co-simulation interface: the `fmi2…` functions of `fmi2FunctionTypes.h`
//! (FMI 2.0.x) with the C ABI, over one [`Cstr`] per instance.
//!
//! Types follow `fmi2TypesPlatform.h` ("default" platform): `fmi2Boolean` is `int`,
//! `fmi2Real` is `double`, the enums are `int`. Every error is reported through the
//! importer's logger under the category `logStatusError`, whatever `loggingOn` says (the
//! debug-logging switch only concerns debug categories, of which this FMU has none); the
//! logger is variadic, so it is called with the format `"%s"` and the message as its one
//! argument, never with a message as the format.
//!
//! State handling (`fmi2GetFMUstate` and friends), directional derivatives, input/output
//! derivatives and asynchronous steps are not supported (`canGetAndSetFMUstate="false"`,
//! `maxOutputDerivativeOrder="0"`, …): those functions log and return `fmi2Error`. A step
//! that leaves the state non-finite returns `fmi2Error` and leaves the instance in its error
//! state (values still readable; `fmi2Reset` or `fmi2FreeInstance` go on).

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};

use crate::model::{Cstr, Phase, VariableError};
use crate::{GUID_FMI2, c_message, c_text};

/// `fmi2Component`: an instance, as the importer holds it.
pub type Fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the importer's pointer, handed back to its logger.
pub type Fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`: a saved state (never produced by this FMU).
pub type Fmi2FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type Fmi2ValueReference = c_uint;
/// `fmi2Real`.
pub type Fmi2Real = f64;
/// `fmi2Integer`.
pub type Fmi2Integer = c_int;
/// `fmi2Boolean` (`int`, [`FMI2_TRUE`] or [`FMI2_FALSE`]).
pub type Fmi2Boolean = c_int;
/// `fmi2String`.
pub type Fmi2String = *const c_char;
/// `fmi2Byte`.
pub type Fmi2Byte = c_char;
/// `fmi2Status` (a C enum).
pub type Fmi2Status = c_int;
/// `fmi2Type` (a C enum).
pub type Fmi2Type = c_int;
/// `fmi2StatusKind` (a C enum).
pub type Fmi2StatusKind = c_int;

/// `fmi2True`.
pub const FMI2_TRUE: Fmi2Boolean = 1;
/// `fmi2False`.
pub const FMI2_FALSE: Fmi2Boolean = 0;
/// `fmi2OK`.
pub const FMI2_OK: Fmi2Status = 0;
/// `fmi2Warning`.
pub const FMI2_WARNING: Fmi2Status = 1;
/// `fmi2Discard`.
pub const FMI2_DISCARD: Fmi2Status = 2;
/// `fmi2Error`.
pub const FMI2_ERROR: Fmi2Status = 3;
/// `fmi2Fatal`.
pub const FMI2_FATAL: Fmi2Status = 4;
/// `fmi2Pending`.
pub const FMI2_PENDING: Fmi2Status = 5;
/// `fmi2ModelExchange`.
pub const FMI2_MODEL_EXCHANGE: Fmi2Type = 0;
/// `fmi2CoSimulation`.
pub const FMI2_CO_SIMULATION: Fmi2Type = 1;
/// `fmi2DoStepStatus`.
pub const FMI2_DO_STEP_STATUS: Fmi2StatusKind = 0;
/// `fmi2PendingStatus`.
pub const FMI2_PENDING_STATUS: Fmi2StatusKind = 1;
/// `fmi2LastSuccessfulTime`.
pub const FMI2_LAST_SUCCESSFUL_TIME: Fmi2StatusKind = 2;
/// `fmi2Terminated`.
pub const FMI2_TERMINATED: Fmi2StatusKind = 3;

/// `fmi2CallbackLogger`: `void (*)(fmi2ComponentEnvironment, fmi2String instanceName,
/// fmi2Status, fmi2String category, fmi2String message, ...)`, `message` a printf format.
pub type Fmi2CallbackLogger = unsafe extern "C" fn(
    Fmi2ComponentEnvironment,
    Fmi2String,
    Fmi2Status,
    Fmi2String,
    Fmi2String,
    ...
);
/// `fmi2CallbackAllocateMemory` (not used: `canNotUseMemoryManagementFunctions="true"`).
pub type Fmi2CallbackAllocateMemory = unsafe extern "C" fn(usize, usize) -> *mut c_void;
/// `fmi2CallbackFreeMemory` (not used).
pub type Fmi2CallbackFreeMemory = unsafe extern "C" fn(*mut c_void);
/// `fmi2StepFinished` (not used: steps are synchronous).
pub type Fmi2StepFinished = unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status);

/// `fmi2CallbackFunctions`, as laid out by `fmi2FunctionTypes.h` (8-byte packing, the
/// natural layout on x86-64).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Fmi2CallbackFunctions {
    /// The logger; may be null (then nothing is logged).
    pub logger: Option<Fmi2CallbackLogger>,
    /// The importer's allocator (ignored).
    pub allocate_memory: Option<Fmi2CallbackAllocateMemory>,
    /// The importer's deallocator (ignored).
    pub free_memory: Option<Fmi2CallbackFreeMemory>,
    /// Asynchronous step notification (ignored).
    pub step_finished: Option<Fmi2StepFinished>,
    /// Passed back to the logger.
    pub component_environment: Fmi2ComponentEnvironment,
}

/// One FMI 2.0 instance.
struct Instance {
    name: CString,
    logger: Option<Fmi2CallbackLogger>,
    environment: Fmi2ComponentEnvironment,
    phase: Phase,
    model: Cstr,
    /// Status of the last `fmi2DoStep` (`fmi2GetStatus(fmi2DoStepStatus)`).
    last_step: Fmi2Status,
}

/// Call `logger` with `"%s"` and `message`.
fn log_to(
    logger: Option<Fmi2CallbackLogger>,
    environment: Fmi2ComponentEnvironment,
    instance_name: &CStr,
    status: Fmi2Status,
    message: &str,
) {
    let Some(logger) = logger else { return };
    let text = c_message(message);
    // SAFETY: the importer's fmi2CallbackLogger, called as the standard defines it: every
    // string argument is NUL-terminated and outlives the call, and the format "%s" consumes
    // exactly the one variadic argument passed, a `const char*`.
    unsafe {
        logger(
            environment,
            instance_name.as_ptr(),
            status,
            c"logStatusError".as_ptr(),
            c"%s".as_ptr(),
            text.as_ptr(),
        );
    }
}

impl Instance {
    /// Log `message` as an error of `function` and return `fmi2Error`.
    fn error(&self, function: &str, message: impl std::fmt::Display) -> Fmi2Status {
        log_to(
            self.logger,
            self.environment,
            &self.name,
            FMI2_ERROR,
            &format!("{function}: {message}"),
        );
        FMI2_ERROR
    }

    /// `fmi2Error` unless the instance is in `allowed`.
    fn expect_phase(&self, function: &str, allowed: &[Phase]) -> Result<(), Fmi2Status> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            Err(self.error(function, format!("not allowed in {}", self.phase.name())))
        }
    }

    fn unsupported(&self, function: &str, why: &str) -> Fmi2Status {
        self.error(function, format!("not supported by hil_cstr ({why})"))
    }
}

/// The instance behind `c`, or `None` for a null pointer.
///
/// # Safety
///
/// `c` is null or a pointer returned by [`fmi2Instantiate`] and not yet freed, used by one
/// thread at a time (the standard's rule for an instance).
unsafe fn instance<'a>(c: Fmi2Component) -> Option<&'a mut Instance> {
    // SAFETY: null or a live, exclusively used `Box<Instance>` pointer (the caller's contract).
    unsafe { c.cast::<Instance>().as_mut() }
}

/// `nvr` value references and values to write as slices; `None` (after logging) if an
/// array is null while `nvr > 0`.
///
/// # Safety
///
/// Non-null `vr` and `values` point to `nvr` valid elements, `values` writable and not
/// aliased during the call.
unsafe fn arrays_mut<'a, T>(
    inst: &Instance,
    function: &str,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    values: *mut T,
) -> Option<(&'a [Fmi2ValueReference], &'a mut [T])> {
    if nvr == 0 {
        return Some((&[], &mut []));
    }
    if vr.is_null() || values.is_null() {
        inst.error(function, "null value reference or value array");
        return None;
    }
    // SAFETY: both non-null and of `nvr` elements, `values` writable (the caller's contract).
    Some(unsafe {
        (
            std::slice::from_raw_parts(vr, nvr),
            std::slice::from_raw_parts_mut(values, nvr),
        )
    })
}

/// `nvr` value references and values to read as slices; `None` (after logging) if an array
/// is null while `nvr > 0`.
///
/// # Safety
///
/// Non-null `vr` and `values` point to `nvr` valid elements.
unsafe fn arrays<'a, T>(
    inst: &Instance,
    function: &str,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    values: *const T,
) -> Option<(&'a [Fmi2ValueReference], &'a [T])> {
    if nvr == 0 {
        return Some((&[], &[]));
    }
    if vr.is_null() || values.is_null() {
        inst.error(function, "null value reference or value array");
        return None;
    }
    // SAFETY: both non-null and of `nvr` elements (the caller's contract).
    Some(unsafe {
        (
            std::slice::from_raw_parts(vr, nvr),
            std::slice::from_raw_parts(values, nvr),
        )
    })
}

fn variable_status(
    inst: &Instance,
    function: &str,
    result: Result<(), VariableError>,
) -> Fmi2Status {
    match result {
        Ok(()) => FMI2_OK,
        Err(e) => inst.error(function, e),
    }
}

// ---------------------------------------------------------------------------------------
// Inquire version numbers and set logging status
// ---------------------------------------------------------------------------------------

/// `fmi2GetTypesPlatform`: `"default"` (`fmi2TypesPlatform.h`).
///
/// # Safety
///
/// None: the returned string is static.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: `"2.0"`.
///
/// # Safety
///
/// None: the returned string is static.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`: every named category must be one of the model description's
/// (`logStatusError`). The switch changes nothing: hil_cstr has no debug messages, and its
/// error messages are always logged.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; `categories` is null or holds
/// `n_categories` NUL-terminated strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n_categories: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    if n_categories > 0 {
        if categories.is_null() {
            return inst.error("fmi2SetDebugLogging", "null category array");
        }
        // SAFETY: non-null, `n_categories` elements (this function's contract).
        let names = unsafe { std::slice::from_raw_parts(categories, n_categories) };
        for &name in names {
            // SAFETY: null or NUL-terminated (this function's contract).
            let text = unsafe { c_text(name) };
            if text != crate::LOG_STATUS_ERROR {
                return inst.error(
                    "fmi2SetDebugLogging",
                    format!("unknown log category {text:?} (hil_cstr has logStatusError)"),
                );
            }
        }
    }
    let _ = logging_on;
    FMI2_OK
}

// ---------------------------------------------------------------------------------------
// Creation and destruction of FMU instances
// ---------------------------------------------------------------------------------------

/// `fmi2Instantiate`: a new co-simulation instance, or null (after logging why) if the GUID
/// is not [`GUID_FMI2`], `fmu_type` is not `fmi2CoSimulation`, or `instance_name` is
/// null or empty. `fmu_resource_location`, `visible`, `logging_on` (see
/// [`fmi2SetDebugLogging`]) and the memory callbacks are not used.
///
/// # Safety
///
/// `functions` is null or points to a valid `fmi2CallbackFunctions` whose logger, if any,
/// stays callable for the instance's life; the strings are null or NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: Fmi2Type,
    fmu_guid: Fmi2String,
    fmu_resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let _ = (fmu_resource_location, visible, logging_on);
    // SAFETY: null or a valid callback struct (this function's contract).
    let Some(functions) = (unsafe { functions.as_ref() }) else {
        return std::ptr::null_mut();
    };
    let name = if instance_name.is_null() {
        CString::default()
    } else {
        // SAFETY: non-null and NUL-terminated (this function's contract).
        unsafe { CStr::from_ptr(instance_name) }.to_owned()
    };
    let fail = |message: String| {
        log_to(
            functions.logger,
            functions.component_environment,
            &name,
            FMI2_ERROR,
            &format!("fmi2Instantiate: {message}"),
        );
        std::ptr::null_mut()
    };
    if name.is_empty() {
        return fail("instanceName is null or empty".into());
    }
    // SAFETY: null or NUL-terminated (this function's contract).
    let guid = unsafe { c_text(fmu_guid) };
    if guid != GUID_FMI2 {
        return fail(format!(
            "GUID {guid} does not match this FMU's {GUID_FMI2} (modelDescription.xml of another build?)"
        ));
    }
    if fmu_type != FMI2_CO_SIMULATION {
        return fail(format!(
            "fmuType {fmu_type} requested; hil_cstr is a co-simulation FMU only (fmi2CoSimulation = 1)"
        ));
    }
    let inst = Box::new(Instance {
        name,
        logger: functions.logger,
        environment: functions.component_environment,
        phase: Phase::Instantiated,
        model: Cstr::default(),
        last_step: FMI2_OK,
    });
    Box::into_raw(inst).cast()
}

/// `fmi2FreeInstance`: release the instance (null is ignored).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; it is dangling afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    if !c.is_null() {
        // SAFETY: a live pointer from Box::into_raw in fmi2Instantiate, freed once.
        drop(unsafe { Box::from_raw(c.cast::<Instance>()) });
    }
}

// ---------------------------------------------------------------------------------------
// Enter and exit initialization mode, terminate and reset
// ---------------------------------------------------------------------------------------

/// `fmi2SetupExperiment`: record the start time (tolerance and stop time are not needed:
/// the step is exact for any h).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: Fmi2Real,
    start_time: Fmi2Real,
    stop_time_defined: Fmi2Boolean,
    stop_time: Fmi2Real,
) -> Fmi2Status {
    let _ = (tolerance_defined, tolerance, stop_time_defined, stop_time);
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    if let Err(s) = inst.expect_phase("fmi2SetupExperiment", &[Phase::Instantiated]) {
        return s;
    }
    if !start_time.is_finite() {
        return inst.error("fmi2SetupExperiment", format!("startTime = {start_time}"));
    }
    inst.model.start_time = start_time;
    FMI2_OK
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    if let Err(s) = inst.expect_phase("fmi2EnterInitializationMode", &[Phase::Instantiated]) {
        return s;
    }
    inst.phase = Phase::Initialization;
    FMI2_OK
}

/// `fmi2ExitInitializationMode`: the state starts at (x1_0, x2_0).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    if let Err(s) = inst.expect_phase("fmi2ExitInitializationMode", &[Phase::Initialization]) {
        return s;
    }
    inst.model.initialize();
    inst.phase = Phase::Stepping;
    FMI2_OK
}

/// `fmi2Terminate`.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    if let Err(s) = inst.expect_phase("fmi2Terminate", &[Phase::Stepping]) {
        return s;
    }
    inst.phase = Phase::Terminated;
    FMI2_OK
}

/// `fmi2Reset`: back to the instantiated state with the start values.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    inst.model = Cstr::default();
    inst.phase = Phase::Instantiated;
    inst.last_step = FMI2_OK;
    FMI2_OK
}

// ---------------------------------------------------------------------------------------
// Getting and setting variable values
// ---------------------------------------------------------------------------------------

/// `fmi2GetReal`: `u`, `y`, `x1`, the real parameters and `time` (any phase; before the end
/// of initialisation the outputs are the initial unknowns y = x2_0, x1 = x1_0).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; non-null `vr` and `value` hold
/// `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    // SAFETY: `nvr` elements each (this function's contract).
    let Some((vrs, values)) = (unsafe { arrays_mut(inst, "fmi2GetReal", vr, nvr, value) }) else {
        return FMI2_ERROR;
    };
    for (&r, v) in vrs.iter().zip(values.iter_mut()) {
        match inst.model.get_real(inst.phase, r) {
            Ok(x) => *v = x,
            Err(e) => return inst.error("fmi2GetReal", e),
        }
    }
    FMI2_OK
}

/// `fmi2GetInteger`: `substeps`.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; non-null `vr` and `value` hold
/// `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    // SAFETY: `nvr` elements each (this function's contract).
    let Some((vrs, values)) = (unsafe { arrays_mut(inst, "fmi2GetInteger", vr, nvr, value) })
    else {
        return FMI2_ERROR;
    };
    for (&r, v) in vrs.iter().zip(values.iter_mut()) {
        match inst.model.get_integer(r) {
            Ok(x) => *v = x,
            Err(e) => return inst.error("fmi2GetInteger", e),
        }
    }
    FMI2_OK
}

/// `fmi2GetBoolean`: hil_cstr has no Boolean variable (`nvr = 0` is accepted).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; non-null `vr` holds `nvr`
/// elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    unsafe { no_variables_of_type(c, "fmi2GetBoolean", "Boolean", vr, nvr, value.cast()) }
}

/// `fmi2GetString`: hil_cstr has no String variable (`nvr = 0` is accepted).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; non-null `vr` holds `nvr`
/// elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    unsafe { no_variables_of_type(c, "fmi2GetString", "String", vr, nvr, value.cast()) }
}

/// `fmi2SetReal`: `u` and the tunable parameters (`da`, `phi`, `b`, `beta`) from
/// instantiation through stepping, `x1_0`/`x2_0` until initialisation ends; finite values
/// only. A refused value leaves the others of the call that came before it set.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; non-null `vr` and `value` hold
/// `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Real,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    // SAFETY: `nvr` elements each (this function's contract).
    let Some((vrs, values)) = (unsafe { arrays(inst, "fmi2SetReal", vr, nvr, value) }) else {
        return FMI2_ERROR;
    };
    for (&r, &v) in vrs.iter().zip(values.iter()) {
        let phase = inst.phase;
        let result = inst.model.set_real(phase, r, v);
        if result.is_err() {
            return variable_status(inst, "fmi2SetReal", result);
        }
    }
    FMI2_OK
}

/// `fmi2SetInteger`: `substeps` (≥ 0) until initialisation ends.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; non-null `vr` and `value` hold
/// `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    // SAFETY: `nvr` elements each (this function's contract).
    let Some((vrs, values)) = (unsafe { arrays(inst, "fmi2SetInteger", vr, nvr, value) }) else {
        return FMI2_ERROR;
    };
    for (&r, &v) in vrs.iter().zip(values.iter()) {
        let phase = inst.phase;
        let result = inst.model.set_integer(phase, r, v);
        if result.is_err() {
            return variable_status(inst, "fmi2SetInteger", result);
        }
    }
    FMI2_OK
}

/// `fmi2SetBoolean`: hil_cstr has no Boolean variable (`nvr = 0` is accepted).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; non-null `vr` holds `nvr`
/// elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    unsafe {
        no_variables_of_type(
            c,
            "fmi2SetBoolean",
            "Boolean",
            vr,
            nvr,
            value.cast_mut().cast(),
        )
    }
}

/// `fmi2SetString`: hil_cstr has no String variable (`nvr = 0` is accepted).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; non-null `vr` holds `nvr`
/// elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    unsafe {
        no_variables_of_type(
            c,
            "fmi2SetString",
            "String",
            vr,
            nvr,
            value.cast_mut().cast(),
        )
    }
}

/// Getter or setter of a type hil_cstr has no variable of: `fmi2OK` for `nvr = 0`, else
/// `fmi2Error` naming the first value reference.
///
/// # Safety
///
/// `c` is null or live; non-null `vr` holds `nvr` elements; `values` is never read.
unsafe fn no_variables_of_type(
    c: Fmi2Component,
    function: &str,
    type_name: &'static str,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    values: *mut u8,
) -> Fmi2Status {
    // SAFETY: null or live (the caller's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    if nvr == 0 {
        return FMI2_OK;
    }
    if vr.is_null() || values.is_null() {
        return inst.error(function, "null value reference or value array");
    }
    // SAFETY: non-null with `nvr ≥ 1` elements (the caller's contract).
    let first = unsafe { *vr };
    inst.error(function, VariableError::Unknown(first, type_name))
}

// ---------------------------------------------------------------------------------------
// Getting and setting the internal FMU state (not supported)
// ---------------------------------------------------------------------------------------

const NO_STATE: &str = "canGetAndSetFMUstate=\"false\"";

/// `fmi2GetFMUstate`: not supported (logs, `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; `fmu_state` is not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: Fmi2Component,
    fmu_state: *mut Fmi2FmuState,
) -> Fmi2Status {
    let _ = fmu_state;
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| i.unsupported("fmi2GetFMUstate", NO_STATE))
}

/// `fmi2SetFMUstate`: not supported (logs, `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; `fmu_state` is not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, fmu_state: Fmi2FmuState) -> Fmi2Status {
    let _ = fmu_state;
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| i.unsupported("fmi2SetFMUstate", NO_STATE))
}

/// `fmi2FreeFMUstate`: `fmi2OK` for a null state (or a pointer to one: nothing to free, as
/// this FMU never hands out states), `fmi2Error` otherwise.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; `fmu_state` is null or valid to
/// read.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: Fmi2Component,
    fmu_state: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    // SAFETY: null or readable (this function's contract).
    match unsafe { fmu_state.as_ref() } {
        None => FMI2_OK,
        Some(s) if s.is_null() => FMI2_OK,
        Some(_) => inst.unsupported("fmi2FreeFMUstate", "this FMU never created that state"),
    }
}

/// `fmi2SerializedFMUstateSize`: not supported (logs, `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; the other arguments are not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    fmu_state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    let _ = (fmu_state, size);
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| {
        i.unsupported("fmi2SerializedFMUstateSize", NO_STATE)
    })
}

/// `fmi2SerializeFMUstate`: not supported (logs, `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; the other arguments are not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    fmu_state: Fmi2FmuState,
    serialized_state: *mut Fmi2Byte,
    size: usize,
) -> Fmi2Status {
    let _ = (fmu_state, serialized_state, size);
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| {
        i.unsupported("fmi2SerializeFMUstate", NO_STATE)
    })
}

/// `fmi2DeSerializeFMUstate`: not supported (logs, `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; the other arguments are not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    serialized_state: *const Fmi2Byte,
    size: usize,
    fmu_state: *mut Fmi2FmuState,
) -> Fmi2Status {
    let _ = (serialized_state, size, fmu_state);
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| {
        i.unsupported("fmi2DeSerializeFMUstate", NO_STATE)
    })
}

// ---------------------------------------------------------------------------------------
// Getting partial derivatives (not supported)
// ---------------------------------------------------------------------------------------

/// `fmi2GetDirectionalDerivative`: not supported (logs, `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; the other arguments are not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    v_unknown_ref: *const Fmi2ValueReference,
    n_unknown: usize,
    v_known_ref: *const Fmi2ValueReference,
    n_known: usize,
    dv_known: *const Fmi2Real,
    dv_unknown: *mut Fmi2Real,
) -> Fmi2Status {
    let _ = (
        v_unknown_ref,
        n_unknown,
        v_known_ref,
        n_known,
        dv_known,
        dv_unknown,
    );
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| {
        i.unsupported(
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative=\"false\"",
        )
    })
}

// ---------------------------------------------------------------------------------------
// Co-simulation: simulating the slave
// ---------------------------------------------------------------------------------------

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs="false"`; logs,
/// `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; the other arguments are not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    order: *const Fmi2Integer,
    value: *const Fmi2Real,
) -> Fmi2Status {
    let _ = (vr, nvr, order, value);
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| {
        i.unsupported(
            "fmi2SetRealInputDerivatives",
            "canInterpolateInputs=\"false\": u is held over the step",
        )
    })
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder="0"`; logs,
/// `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; the other arguments are not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    order: *const Fmi2Integer,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    let _ = (vr, nvr, order, value);
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| {
        i.unsupported(
            "fmi2GetRealOutputDerivatives",
            "maxOutputDerivativeOrder=\"0\"",
        )
    })
}

/// `fmi2DoStep`: one step from `current_communication_point` over
/// `communication_step_size` with `u` held: exactly one `step_discrete`/`step_rk4` call with
/// `ts = communication_step_size` ([`Cstr::do_step`]). A non-finite result returns
/// `fmi2Error` (logged under `logStatusError`) and leaves the instance in its error state
/// with the state before the step.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: Fmi2Real,
    communication_step_size: Fmi2Real,
    no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Fmi2Status {
    let _ = no_set_fmu_state_prior_to_current_point;
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    if let Err(s) = inst.expect_phase("fmi2DoStep", &[Phase::Stepping]) {
        return s;
    }
    match inst
        .model
        .do_step(current_communication_point, communication_step_size)
    {
        Ok(()) => {
            inst.last_step = FMI2_OK;
            FMI2_OK
        }
        Err(e @ crate::model::StepError::StepSize(_)) => inst.error("fmi2DoStep", e),
        Err(e) => {
            inst.phase = Phase::Error;
            inst.last_step = FMI2_ERROR;
            inst.error("fmi2DoStep", e)
        }
    }
}

/// `fmi2CancelStep`: there is never a pending step (logs, `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| {
        i.unsupported(
            "fmi2CancelStep",
            "steps are synchronous, none is ever pending",
        )
    })
}

// ---------------------------------------------------------------------------------------
// Co-simulation: inquire slave status
// ---------------------------------------------------------------------------------------

/// Write `v` through `value` (non-null) or log.
///
/// # Safety
///
/// `value` is null or valid to write.
unsafe fn put<T>(inst: &Instance, function: &str, value: *mut T, v: T) -> Fmi2Status {
    if value.is_null() {
        return inst.error(function, "null value pointer");
    }
    // SAFETY: non-null and writable (the caller's contract).
    unsafe { value.write(v) };
    FMI2_OK
}

/// `fmi2GetStatus`: `fmi2DoStepStatus` gives the last step's status; `fmi2PendingStatus`
/// has none (no asynchronous steps).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; `value` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2Status,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    match s {
        // SAFETY: null or writable (this function's contract).
        FMI2_DO_STEP_STATUS => unsafe { put(inst, "fmi2GetStatus", value, inst.last_step) },
        _ => inst.error(
            "fmi2GetStatus",
            format!("status kind {s} not available (no asynchronous steps)"),
        ),
    }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` is the current communication point.
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; `value` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    match s {
        // SAFETY: null or writable (this function's contract).
        FMI2_LAST_SUCCESSFUL_TIME => unsafe {
            put(inst, "fmi2GetRealStatus", value, inst.model.time)
        },
        _ => inst.error(
            "fmi2GetRealStatus",
            format!("status kind {s} is not a Real status"),
        ),
    }
}

/// `fmi2GetIntegerStatus`: FMI 2.0 defines no Integer status (logs, `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; `value` is not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    let _ = value;
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| {
        i.error(
            "fmi2GetIntegerStatus",
            format!("status kind {s} is not an Integer status"),
        )
    })
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` is always false (the FMU never asks to stop).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; `value` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: null or live (this function's contract).
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    match s {
        // SAFETY: null or writable (this function's contract).
        FMI2_TERMINATED => unsafe { put(inst, "fmi2GetBooleanStatus", value, FMI2_FALSE) },
        _ => inst.error(
            "fmi2GetBooleanStatus",
            format!("status kind {s} is not a Boolean status"),
        ),
    }
}

/// `fmi2GetStringStatus`: `fmi2PendingStatus` has no text (no asynchronous steps; logs,
/// `fmi2Error`).
///
/// # Safety
///
/// `c` is null or a live instance from [`fmi2Instantiate`]; `value` is not used.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    s: Fmi2StatusKind,
    value: *mut Fmi2String,
) -> Fmi2Status {
    let _ = value;
    // SAFETY: null or live (this function's contract).
    unsafe { instance(c) }.map_or(FMI2_ERROR, |i| {
        i.error(
            "fmi2GetStringStatus",
            format!("status kind {s} not available (no asynchronous steps)"),
        )
    })
}

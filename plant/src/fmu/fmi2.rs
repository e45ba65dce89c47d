//! FMI 2.0 co-simulation: the C types of `fmi2TypesPlatform.h` / `fmi2FunctionTypes.h`
//! that the plant calls, the library's function table, and one instance.
//!
//! The functions are resolved by their standard names (`fmi2Instantiate`, ...), as the
//! standard requires of a shared library in `binaries/<platform>/`; every one the plant
//! calls must be present, or loading fails naming it.

use std::ffi::{c_char, c_double, c_int, c_uint, c_void};
use std::path::Path;

use super::description::VarType;
use super::log::{LogLine, LogSink, hil_fmi2_logger};
use super::slave::{CallError, Calls, LoadError, Value, cstring, resolve};

type Component = *mut c_void;
type Status = c_int;
type Boolean = c_int;
type ValueReference = c_uint;

/// `fmi2CoSimulation` of `fmi2Type`.
const FMI2_CO_SIMULATION: c_int = 1;

/// `fmi2CallbackFunctions`.
#[repr(C)]
struct CallbackFunctions {
    logger:
        unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...),
    allocate_memory: extern "C" fn(usize, usize) -> *mut c_void,
    free_memory: extern "C" fn(*mut c_void),
    step_finished: Option<extern "C" fn(*mut c_void, Status)>,
    component_environment: *mut c_void,
}

extern "C" fn allocate(n: usize, size: usize) -> *mut c_void {
    // SAFETY: calloc with any sizes is defined (NULL on failure or overflow).
    unsafe { libc::calloc(n, size) }
}

extern "C" fn free(p: *mut c_void) {
    // SAFETY: p was returned by calloc above (or is NULL), as the standard requires.
    unsafe { libc::free(p) }
}

type Instantiate = unsafe extern "C" fn(
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const CallbackFunctions,
    Boolean,
    Boolean,
) -> Component;
type FreeInstance = unsafe extern "C" fn(Component);
type SetDebugLogging =
    unsafe extern "C" fn(Component, Boolean, usize, *const *const c_char) -> Status;
type SetupExperiment =
    unsafe extern "C" fn(Component, Boolean, c_double, c_double, Boolean, c_double) -> Status;
type Plain = unsafe extern "C" fn(Component) -> Status;
type GetReal =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *mut c_double) -> Status;
type SetReal =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const c_double) -> Status;
type SetInteger =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const c_int) -> Status;
type SetString =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const *const c_char) -> Status;
type DoStep = unsafe extern "C" fn(Component, c_double, c_double, Boolean) -> Status;

/// The functions the plant calls, resolved from the library.
struct Api {
    instantiate: Instantiate,
    free_instance: FreeInstance,
    set_debug_logging: SetDebugLogging,
    setup_experiment: SetupExperiment,
    enter_initialization_mode: Plain,
    exit_initialization_mode: Plain,
    terminate: Plain,
    get_real: GetReal,
    set_real: SetReal,
    set_integer: SetInteger,
    set_boolean: SetInteger,
    set_string: SetString,
    do_step: DoStep,
}

/// One FMI 2.0 co-simulation instance (freed, then its library unloaded, on drop).
pub struct Instance {
    api: Api,
    component: Component,
    /// Boxed: its address is the component environment the FMU holds.
    /// The FMU's log and the Fatal flag; the sink's address is the instance environment.
    calls: Calls,
    /// The callbacks the FMU keeps a pointer to (FMI 2.0 allows it).
    _callbacks: Box<CallbackFunctions>,
    // Last: unloaded after the instance is freed.
    _library: libloading::Library,
}

impl Instance {
    /// Load `library` and call `fmi2Instantiate` for co-simulation.
    pub fn new(
        library: &Path,
        instance_name: &str,
        guid: &str,
        resources: &Path,
        logging: bool,
        echo_log: bool,
    ) -> Result<Self, LoadError> {
        // SAFETY: loading runs the FMU's initialisers: the plant trusts the FMU it was given
        // (README: an FMU runs with the plant's rights).
        let lib = unsafe { libloading::Library::new(library) }.map_err(|e| LoadError::Library {
            path: library.display().to_string(),
            reason: e.to_string(),
        })?;
        let api = Api {
            instantiate: resolve(&lib, library, "fmi2Instantiate", "2.0")?,
            free_instance: resolve(&lib, library, "fmi2FreeInstance", "2.0")?,
            set_debug_logging: resolve(&lib, library, "fmi2SetDebugLogging", "2.0")?,
            setup_experiment: resolve(&lib, library, "fmi2SetupExperiment", "2.0")?,
            enter_initialization_mode: resolve(
                &lib,
                library,
                "fmi2EnterInitializationMode",
                "2.0",
            )?,
            exit_initialization_mode: resolve(&lib, library, "fmi2ExitInitializationMode", "2.0")?,
            terminate: resolve(&lib, library, "fmi2Terminate", "2.0")?,
            get_real: resolve(&lib, library, "fmi2GetReal", "2.0")?,
            set_real: resolve(&lib, library, "fmi2SetReal", "2.0")?,
            set_integer: resolve(&lib, library, "fmi2SetInteger", "2.0")?,
            set_boolean: resolve(&lib, library, "fmi2SetBoolean", "2.0")?,
            set_string: resolve(&lib, library, "fmi2SetString", "2.0")?,
            do_step: resolve(&lib, library, "fmi2DoStep", "2.0")?,
        };
        let sink = std::sync::Arc::new(LogSink::new("hil-plant", echo_log));
        let callbacks = Box::new(CallbackFunctions {
            logger: hil_fmi2_logger,
            allocate_memory: allocate,
            free_memory: free,
            step_finished: None,
            component_environment: &*sink as *const LogSink as *mut c_void,
        });
        let name = cstring(instance_name);
        let guid = cstring(guid);
        let uri = cstring(&format!("file://{}", resources.display()));
        // SAFETY: every pointer is valid for the call; the callbacks and the sink they name
        // live in boxes owned by the instance, so they outlive the component.
        let component = unsafe {
            (api.instantiate)(
                name.as_ptr(),
                FMI2_CO_SIMULATION,
                guid.as_ptr(),
                uri.as_ptr(),
                &*callbacks,
                0,
                Boolean::from(logging),
            )
        };
        if component.is_null() {
            return Err(LoadError::Instantiate {
                function: "fmi2Instantiate",
                last_log: sink.last(),
            });
        }
        let me = Self {
            api,
            component,
            calls: Calls::new(sink),
            _callbacks: callbacks,
            _library: lib,
        };
        if logging {
            // SAFETY: a live component; zero categories means all of them.
            let s = unsafe { (me.api.set_debug_logging)(me.component, 1, 0, std::ptr::null()) };
            me.calls.check("fmi2SetDebugLogging", s)?;
        }
        Ok(me)
    }

    /// Set one variable of type `ty`.
    pub fn set(&mut self, vr: u32, ty: VarType, v: &Value) -> Result<(), CallError> {
        let vr = [vr];
        let c = self.component;
        let status = match (ty, v) {
            (_, Value::Real(x)) => {
                // SAFETY: a live component; one reference and one value.
                let s = unsafe { (self.api.set_real)(c, vr.as_ptr(), 1, x) };
                ("fmi2SetReal", s)
            }
            (_, Value::Integer(i)) if ty != VarType::Boolean => {
                // SAFETY: a live component; one reference and one value.
                let s = unsafe { (self.api.set_integer)(c, vr.as_ptr(), 1, i) };
                ("fmi2SetInteger", s)
            }
            (_, Value::Integer(i)) => {
                let b = c_int::from(*i != 0);
                // SAFETY: a live component; one reference and one value.
                let s = unsafe { (self.api.set_boolean)(c, vr.as_ptr(), 1, &b) };
                ("fmi2SetBoolean", s)
            }
            (_, Value::Boolean(b)) => {
                let b = c_int::from(*b);
                // SAFETY: a live component; one reference and one value.
                let s = unsafe { (self.api.set_boolean)(c, vr.as_ptr(), 1, &b) };
                ("fmi2SetBoolean", s)
            }
            (_, Value::Str(text)) => {
                let text = cstring(text);
                let p = text.as_ptr();
                // SAFETY: a live component; one reference and one NUL-terminated string,
                // which the FMU copies before the call returns.
                let s = unsafe { (self.api.set_string)(c, vr.as_ptr(), 1, &p) };
                ("fmi2SetString", s)
            }
        };
        self.calls.check(status.0, status.1)
    }

    /// Set one Real.
    pub fn set_real(&mut self, vr: u32, v: f64) -> Result<(), CallError> {
        // SAFETY: a live component; one value reference and one value.
        let s = unsafe { (self.api.set_real)(self.component, &vr, 1, &v) };
        self.calls.check("fmi2SetReal", s)
    }

    /// Read Reals.
    pub fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), CallError> {
        assert_eq!(vrs.len(), out.len(), "one value per reference");
        // SAFETY: a live component; `out` holds one value per reference.
        let s = unsafe {
            (self.api.get_real)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
        };
        self.calls.check("fmi2GetReal", s)
    }

    /// SetupExperiment (no tolerance, no stop time) then EnterInitializationMode.
    pub fn enter_initialization(&mut self, start_time: f64) -> Result<(), CallError> {
        // SAFETY: a live component.
        let s = unsafe { (self.api.setup_experiment)(self.component, 0, 0.0, start_time, 0, 0.0) };
        self.calls.check("fmi2SetupExperiment", s)?;
        // SAFETY: a live component.
        let s = unsafe { (self.api.enter_initialization_mode)(self.component) };
        self.calls.check("fmi2EnterInitializationMode", s)
    }

    /// ExitInitializationMode.
    pub fn exit_initialization(&mut self) -> Result<(), CallError> {
        // SAFETY: a live component.
        let s = unsafe { (self.api.exit_initialization_mode)(self.component) };
        self.calls.check("fmi2ExitInitializationMode", s)
    }

    /// DoStep from `t` over `h`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        // SAFETY: a live component; noSetFMUStatePriorToCurrentPoint = true (we never roll
        // back).
        let s = unsafe { (self.api.do_step)(self.component, t, h, 1) };
        self.calls.check("fmi2DoStep", s)
    }

    /// Terminate.
    pub fn terminate(&mut self) -> Result<(), CallError> {
        // SAFETY: a live component.
        let s = unsafe { (self.api.terminate)(self.component) };
        self.calls.check("fmi2Terminate", s)
    }

    /// The FMU's last message.
    pub fn last_log(&self) -> Option<LogLine> {
        self.calls.sink.last()
    }

    /// Where the FMU's messages go (shared with a watchdog thread).
    pub fn log_sink(&self) -> std::sync::Arc<LogSink> {
        self.calls.sink.clone()
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        if self.calls.fatal() {
            // After Fatal the standard allows no call at all: the instance is leaked.
            return;
        }
        // SAFETY: the component is live and freed exactly once, before the library (a later
        // field) is unloaded.
        unsafe { (self.api.free_instance)(self.component) };
    }
}

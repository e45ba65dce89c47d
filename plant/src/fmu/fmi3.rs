//! FMI 3.0 co-simulation: the C types of `fmi3PlatformTypes.h` / `fmi3FunctionTypes.h`
//! that the plant calls, the library's function table, and one instance.
//!
//! Differences from FMI 2.0 that matter here: the instance is created by
//! `fmi3InstantiateCoSimulation` with an instantiation token (FMI 2's GUID) and a resource
//! *path* (not a URI) ending in a separator; the logger is not variadic; initialisation
//! takes the start time directly; DoStep reports early returns and termination requests
//! through out-parameters; values are typed by width (`Float64`, `Int32`, ...).

use std::ffi::{c_char, c_double, c_int, c_void};
use std::path::Path;

use super::log::{LogLine, LogSink, fmi3_log};
use super::slave::{CallError, Calls, Failure, LoadError, Value, cstring, resolve};

type Instance3 = *mut c_void;
type Status = c_int;
type ValueReference = u32;

type LogMessage = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);
type Instantiate = unsafe extern "C" fn(
    *const c_char,                  // instanceName
    *const c_char,                  // instantiationToken
    *const c_char,                  // resourcePath
    bool,                           // visible
    bool,                           // loggingOn
    bool,                           // eventModeUsed
    bool,                           // earlyReturnAllowed
    *const ValueReference,          // requiredIntermediateVariables
    usize,                          // nRequiredIntermediateVariables
    *mut c_void,                    // instanceEnvironment
    Option<LogMessage>,             // logMessage
    Option<unsafe extern "C" fn()>, // intermediateUpdate (none)
) -> Instance3;
type FreeInstance = unsafe extern "C" fn(Instance3);
type SetDebugLogging = unsafe extern "C" fn(Instance3, bool, usize, *const *const c_char) -> Status;
type EnterInitializationMode =
    unsafe extern "C" fn(Instance3, bool, c_double, c_double, bool, c_double) -> Status;
type Plain = unsafe extern "C" fn(Instance3) -> Status;
type GetFloat64 =
    unsafe extern "C" fn(Instance3, *const ValueReference, usize, *mut c_double, usize) -> Status;
type SetFloat64 =
    unsafe extern "C" fn(Instance3, *const ValueReference, usize, *const c_double, usize) -> Status;
type SetInt32 =
    unsafe extern "C" fn(Instance3, *const ValueReference, usize, *const i32, usize) -> Status;
type SetBoolean =
    unsafe extern "C" fn(Instance3, *const ValueReference, usize, *const bool, usize) -> Status;
type SetString = unsafe extern "C" fn(
    Instance3,
    *const ValueReference,
    usize,
    *const *const c_char,
    usize,
) -> Status;
type DoStep = unsafe extern "C" fn(
    Instance3,
    c_double,
    c_double,
    bool,
    *mut bool,
    *mut bool,
    *mut bool,
    *mut c_double,
) -> Status;

struct Api {
    instantiate: Instantiate,
    free_instance: FreeInstance,
    set_debug_logging: SetDebugLogging,
    enter_initialization_mode: EnterInitializationMode,
    exit_initialization_mode: Plain,
    terminate: Plain,
    get_float64: GetFloat64,
    set_float64: SetFloat64,
    set_int32: SetInt32,
    set_boolean: SetBoolean,
    set_string: SetString,
    do_step: DoStep,
}

/// One FMI 3.0 co-simulation instance (freed, then its library unloaded, on drop).
pub struct Instance {
    api: Api,
    instance: Instance3,
    /// The FMU's log and the Fatal flag; the sink's address is the instance environment.
    calls: Calls,
    /// DoStep asked to terminate the simulation.
    _library: libloading::Library,
}

impl Instance {
    /// Load `library` and call `fmi3InstantiateCoSimulation`.
    pub fn new(
        library: &Path,
        instance_name: &str,
        token: &str,
        resources: &Path,
        logging: bool,
        echo_log: bool,
    ) -> Result<Self, LoadError> {
        // SAFETY: loading runs the FMU's initialisers: the plant trusts the FMU it was given.
        let lib = unsafe { libloading::Library::new(library) }.map_err(|e| LoadError::Library {
            path: library.display().to_string(),
            reason: e.to_string(),
        })?;
        let api = Api {
            instantiate: resolve(&lib, library, "fmi3InstantiateCoSimulation", "3.0")?,
            free_instance: resolve(&lib, library, "fmi3FreeInstance", "3.0")?,
            set_debug_logging: resolve(&lib, library, "fmi3SetDebugLogging", "3.0")?,
            enter_initialization_mode: resolve(
                &lib,
                library,
                "fmi3EnterInitializationMode",
                "3.0",
            )?,
            exit_initialization_mode: resolve(&lib, library, "fmi3ExitInitializationMode", "3.0")?,
            terminate: resolve(&lib, library, "fmi3Terminate", "3.0")?,
            get_float64: resolve(&lib, library, "fmi3GetFloat64", "3.0")?,
            set_float64: resolve(&lib, library, "fmi3SetFloat64", "3.0")?,
            set_int32: resolve(&lib, library, "fmi3SetInt32", "3.0")?,
            set_boolean: resolve(&lib, library, "fmi3SetBoolean", "3.0")?,
            set_string: resolve(&lib, library, "fmi3SetString", "3.0")?,
            do_step: resolve(&lib, library, "fmi3DoStep", "3.0")?,
        };
        let sink = std::sync::Arc::new(LogSink::new("hil-plant", echo_log));
        let name = cstring(instance_name);
        let token = cstring(token);
        let path = cstring(&format!("{}/", resources.display()));
        // SAFETY: every pointer is valid for the call; the sink lives in a box owned by the
        // instance, so it outlives it.
        let instance = unsafe {
            (api.instantiate)(
                name.as_ptr(),
                token.as_ptr(),
                path.as_ptr(),
                false,
                logging,
                false,
                false,
                std::ptr::null(),
                0,
                &*sink as *const LogSink as *mut c_void,
                Some(fmi3_log),
                None,
            )
        };
        if instance.is_null() {
            return Err(LoadError::Instantiate {
                function: "fmi3InstantiateCoSimulation",
                last_log: sink.last(),
            });
        }
        let me = Self {
            api,
            instance,
            calls: Calls::new(sink),
            _library: lib,
        };
        if logging {
            // SAFETY: a live instance; zero categories means all of them.
            let s = unsafe { (me.api.set_debug_logging)(me.instance, true, 0, std::ptr::null()) };
            me.calls.check("fmi3SetDebugLogging", s)?;
        }
        Ok(me)
    }

    /// Set one variable (its FMI 3 type follows the value's).
    pub fn set(&mut self, vr: u32, v: &Value) -> Result<(), CallError> {
        let vr = [vr];
        let c = self.instance;
        let status = match v {
            Value::Real(x) => {
                // SAFETY: a live instance; one reference and one value.
                let s = unsafe { (self.api.set_float64)(c, vr.as_ptr(), 1, x, 1) };
                ("fmi3SetFloat64", s)
            }
            Value::Integer(i) => {
                // SAFETY: a live instance; one reference and one value.
                let s = unsafe { (self.api.set_int32)(c, vr.as_ptr(), 1, i, 1) };
                ("fmi3SetInt32", s)
            }
            Value::Boolean(b) => {
                // SAFETY: a live instance; one reference and one value.
                let s = unsafe { (self.api.set_boolean)(c, vr.as_ptr(), 1, b, 1) };
                ("fmi3SetBoolean", s)
            }
            Value::Str(text) => {
                let text = cstring(text);
                let p = text.as_ptr();
                // SAFETY: a live instance; one reference and one NUL-terminated string,
                // which the FMU copies before the call returns.
                let s = unsafe { (self.api.set_string)(c, vr.as_ptr(), 1, &p, 1) };
                ("fmi3SetString", s)
            }
        };
        self.calls.check(status.0, status.1)
    }

    /// Set one Float64.
    pub fn set_float64(&mut self, vr: u32, v: f64) -> Result<(), CallError> {
        // SAFETY: a live instance; one value reference and one value.
        let s = unsafe { (self.api.set_float64)(self.instance, &vr, 1, &v, 1) };
        self.calls.check("fmi3SetFloat64", s)
    }

    /// Read Float64s.
    pub fn get_float64s(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), CallError> {
        assert_eq!(vrs.len(), out.len(), "one value per reference");
        // SAFETY: a live instance; `out` holds one value per (scalar) reference.
        let s = unsafe {
            (self.api.get_float64)(
                self.instance,
                vrs.as_ptr(),
                vrs.len(),
                out.as_mut_ptr(),
                out.len(),
            )
        };
        self.calls.check("fmi3GetFloat64", s)
    }

    /// EnterInitializationMode at `start_time` (no tolerance, no stop time).
    pub fn enter_initialization(&mut self, start_time: f64) -> Result<(), CallError> {
        // SAFETY: a live instance.
        let s = unsafe {
            (self.api.enter_initialization_mode)(self.instance, false, 0.0, start_time, false, 0.0)
        };
        self.calls.check("fmi3EnterInitializationMode", s)
    }

    /// ExitInitializationMode.
    pub fn exit_initialization(&mut self) -> Result<(), CallError> {
        // SAFETY: a live instance.
        let s = unsafe { (self.api.exit_initialization_mode)(self.instance) };
        self.calls.check("fmi3ExitInitializationMode", s)
    }

    /// DoStep from `t` over `h`. A step that returned early, or asked to terminate, is a
    /// `Discard`: the plant needs the whole period.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, t);
        // SAFETY: a live instance; the out-parameters point at locals.
        let s = unsafe {
            (self.api.do_step)(
                self.instance,
                t,
                h,
                true,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        self.calls.check("fmi3DoStep", s)?;
        if terminate || early {
            return Err(CallError {
                function: "fmi3DoStep",
                failure: Failure::Discard,
                last_log: Some(LogLine {
                    category: "hil".into(),
                    status: "Discard",
                    message: if terminate {
                        format!("the FMU asked to terminate the simulation at t = {last} s")
                    } else {
                        format!(
                            "the FMU returned early at t = {last} s of a step to {} s",
                            t + h
                        )
                    },
                }),
            });
        }
        Ok(())
    }

    /// Terminate.
    pub fn terminate(&mut self) -> Result<(), CallError> {
        // SAFETY: a live instance.
        let s = unsafe { (self.api.terminate)(self.instance) };
        self.calls.check("fmi3Terminate", s)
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
        // SAFETY: the instance is live and freed exactly once, before the library (a later
        // field) is unloaded.
        unsafe { (self.api.free_instance)(self.instance) };
    }
}

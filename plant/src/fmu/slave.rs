//! One co-simulation instance, FMI 2.0 or 3.0, behind one interface: the calls the plant
//! makes, in the order the standards allow (instantiate → set parameters and starts →
//! enter/exit initialisation → set input, DoStep, get outputs ... → terminate → free).

use std::cell::Cell;
use std::ffi::CString;
use std::path::Path;
use std::sync::Arc;

use super::archive::Unpacked;
use super::description::{FmiVersion, VarType};
use super::log::{LogLine, LogSink};
use super::{fmi2, fmi3};

/// Status of an FMI call that did not return OK or Warning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// `Discard`: the step was not completed (the FMU cannot go on with this step size).
    Discard,
    /// `Error`: the instance cannot go on.
    Error,
    /// `Fatal`: no instance of the FMU can go on.
    Fatal,
    /// `Pending` (FMI 2 asynchronous steps) or a value outside the enum.
    Other(i32),
}

impl Failure {
    /// From a raw status (0 OK and 1 Warning are successes: `None`).
    pub fn from_status(s: i32) -> Option<Self> {
        match s {
            0 | 1 => None,
            2 => Some(Self::Discard),
            3 => Some(Self::Error),
            4 => Some(Self::Fatal),
            other => Some(Self::Other(other)),
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Discard => write!(f, "Discard"),
            Self::Error => write!(f, "Error"),
            Self::Fatal => write!(f, "Fatal"),
            Self::Other(5) => write!(f, "Pending"),
            Self::Other(s) => write!(f, "status {s}"),
        }
    }
}

/// A failed FMI call: which function, its status, the FMU's last log message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{function} returned {failure}{}", last_log.as_ref().map(|l| format!(" (the FMU's last message: {l})")).unwrap_or_default())]
pub struct CallError {
    /// The FMI function, e.g. `fmi2DoStep`.
    pub function: &'static str,
    /// Its status.
    pub failure: Failure,
    /// The FMU's last log message, if it logged one.
    pub last_log: Option<LogLine>,
}

/// Why an instance could not be created.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The shared library cannot be loaded.
    #[error("cannot load {path}: {reason}")]
    Library {
        /// The library.
        path: String,
        /// The loader's message.
        reason: String,
    },
    /// A function the standard requires is missing from the library.
    #[error("{path} does not export {symbol}, which FMI {version} co-simulation requires")]
    MissingSymbol {
        /// The library.
        path: String,
        /// The missing function.
        symbol: String,
        /// "2.0" or "3.0".
        version: &'static str,
    },
    /// A call right after instantiation (debug logging) failed.
    #[error(transparent)]
    Call(#[from] CallError),
    /// The instantiate function returned NULL.
    #[error("{function} returned NULL{}", last_log.as_ref().map(|l| format!(" (the FMU's last message: {l})")).unwrap_or_default())]
    Instantiate {
        /// `fmi2Instantiate` or `fmi3InstantiateCoSimulation`.
        function: &'static str,
        /// The FMU's last log message.
        last_log: Option<LogLine>,
    },
}

/// What an instance of either version keeps for its calls: where the FMU logs, and
/// whether a call returned Fatal (after which the standards allow no call at all).
#[derive(Debug)]
pub struct Calls {
    /// The FMU's messages (its address is the instance environment).
    pub sink: Arc<LogSink>,
    fatal: Cell<bool>,
}

impl Calls {
    /// Calls logging to `sink`.
    pub fn new(sink: Arc<LogSink>) -> Self {
        Self {
            sink,
            fatal: Cell::new(false),
        }
    }

    /// `Ok` for OK and Warning, else the failure with the FMU's last message.
    pub fn check(&self, function: &'static str, status: i32) -> Result<(), CallError> {
        let Some(failure) = Failure::from_status(status) else {
            return Ok(());
        };
        if failure == Failure::Fatal {
            self.fatal.set(true);
        }
        Err(CallError {
            function,
            failure,
            last_log: self.sink.last(),
        })
    }

    /// Whether a call returned Fatal.
    pub fn fatal(&self) -> bool {
        self.fatal.get()
    }
}

/// The function `name` of FMI `version` from `lib` (at `path`, for the message).
pub fn resolve<T: Copy>(
    lib: &libloading::Library,
    path: &Path,
    name: &str,
    version: &'static str,
) -> Result<T, LoadError> {
    // SAFETY: T is the function type the standard gives this symbol (the callers' tables).
    match unsafe { lib.get::<T>(name.as_bytes()) } {
        Ok(s) => Ok(*s),
        Err(_) => Err(LoadError::MissingSymbol {
            path: path.display().to_string(),
            symbol: name.to_string(),
            version,
        }),
    }
}

/// A C string of `s` (NUL bytes dropped).
pub fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "")).expect("NULs removed")
}

/// A value to set.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Real / Float64 (FMI 3 Float32 is set through Float64 only if declared so: refused
    /// before).
    Real(f64),
    /// Integer / Int32 (and enumerations).
    Integer(i32),
    /// Boolean.
    Boolean(bool),
    /// String.
    Str(String),
}

/// A co-simulation instance of either FMI version.
pub enum Slave {
    /// FMI 2.0.
    V2(fmi2::Instance),
    /// FMI 3.0.
    V3(fmi3::Instance),
}

impl std::fmt::Debug for Slave {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Slave::V2(_) => write!(f, "Slave::V2"),
            Slave::V3(_) => write!(f, "Slave::V3"),
        }
    }
}

impl Slave {
    /// Load the FMU's library and instantiate it for co-simulation. `echo_log`: write the
    /// FMU's messages to standard error as they come.
    pub fn instantiate(
        fmu: &Unpacked,
        library: &Path,
        instance_name: &str,
        logging: bool,
        echo_log: bool,
    ) -> Result<Self, LoadError> {
        let d = &fmu.description;
        match d.fmi_version {
            FmiVersion::V2 => fmi2::Instance::new(
                library,
                instance_name,
                &d.guid,
                &fmu.resources(),
                logging,
                echo_log,
            )
            .map(Slave::V2),
            FmiVersion::V3 => fmi3::Instance::new(
                library,
                instance_name,
                &d.guid,
                &fmu.resources(),
                logging,
                echo_log,
            )
            .map(Slave::V3),
        }
    }

    /// Set one variable of type `ty` (before initialisation, or an input between steps).
    pub fn set(&mut self, vr: u32, ty: VarType, v: &Value) -> Result<(), CallError> {
        match self {
            Slave::V2(s) => s.set(vr, ty, v),
            Slave::V3(s) => s.set(vr, v),
        }
    }

    /// Set a Real / Float64 input.
    pub fn set_real(&mut self, vr: u32, v: f64) -> Result<(), CallError> {
        match self {
            Slave::V2(s) => s.set_real(vr, v),
            Slave::V3(s) => s.set_float64(vr, v),
        }
    }

    /// Read Real / Float64 variables into `out` (one per value reference).
    pub fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), CallError> {
        match self {
            Slave::V2(s) => s.get_reals(vrs, out),
            Slave::V3(s) => s.get_float64s(vrs, out),
        }
    }

    /// Enter initialisation mode (FMI 2: after SetupExperiment) at `start_time`, s.
    pub fn enter_initialization(&mut self, start_time: f64) -> Result<(), CallError> {
        match self {
            Slave::V2(s) => s.enter_initialization(start_time),
            Slave::V3(s) => s.enter_initialization(start_time),
        }
    }

    /// Leave initialisation mode.
    pub fn exit_initialization(&mut self) -> Result<(), CallError> {
        match self {
            Slave::V2(s) => s.exit_initialization(),
            Slave::V3(s) => s.exit_initialization(),
        }
    }

    /// One communication step from `t` over `h`, seconds.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        match self {
            Slave::V2(s) => s.do_step(t, h),
            Slave::V3(s) => s.do_step(t, h),
        }
    }

    /// The FMU's last log message.
    pub fn last_log(&self) -> Option<LogLine> {
        match self {
            Slave::V2(s) => s.last_log(),
            Slave::V3(s) => s.last_log(),
        }
    }

    /// Where the FMU's messages go.
    pub fn log_sink(&self) -> std::sync::Arc<super::log::LogSink> {
        match self {
            Slave::V2(s) => s.log_sink(),
            Slave::V3(s) => s.log_sink(),
        }
    }

    /// Terminate the simulation (the instance is freed on drop either way).
    pub fn terminate(&mut self) -> Result<(), CallError> {
        match self {
            Slave::V2(s) => s.terminate(),
            Slave::V3(s) => s.terminate(),
        }
    }
}

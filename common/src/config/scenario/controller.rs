//! The `[controller]` table: which law, its tuning and the actuator limits.

use serde::{Deserialize, Serialize};

/// The control laws the stack offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawKind {
    /// Unrestricted horizon predictive control (eqs 12/14, designed by eqs 15-21).
    Uhpc,
    /// Generalized predictive control (Clarke, Mohtadi, Tuffs 1987), C = 1.
    Gpc,
    /// Generalized minimum variance: UHPC with Ny = d.
    Gmv,
    /// Minimum variance: UHPC with Ny = d and λ = 0.
    Mv,
    /// Discrete incremental PID in RST form.
    Pid,
}

impl LawKind {
    /// Lower-case name as used in files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            LawKind::Uhpc => "uhpc",
            LawKind::Gpc => "gpc",
            LawKind::Gmv => "gmv",
            LawKind::Mv => "mv",
            LawKind::Pid => "pid",
        }
    }
}

impl std::str::FromStr for LawKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "uhpc" => Ok(LawKind::Uhpc),
            "gpc" => Ok(LawKind::Gpc),
            "gmv" => Ok(LawKind::Gmv),
            "mv" => Ok(LawKind::Mv),
            "pid" => Ok(LawKind::Pid),
            other => Err(format!(
                "unknown law `{other}` (expected uhpc, gpc, gmv, mv or pid)"
            )),
        }
    }
}

/// Law and tuning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Which law.
    pub law: LawKind,
    /// Output prediction horizon Ny >= d, samples (UHPC, GPC). GMV/MV force Ny = d.
    #[serde(default)]
    pub ny: Option<usize>,
    /// Control horizon Nu <= Ny, samples (GPC only; defaults to Ny as in the paper).
    #[serde(default)]
    pub nu: Option<usize>,
    /// Control weighting λ >= 0, dimensionless (UHPC, GPC, GMV).
    #[serde(default)]
    pub lambda: f64,
    /// PID proportional gain (dimensionless); without kp/ki/kd the GMV-derived default is used.
    #[serde(default)]
    pub kp: Option<f64>,
    /// PID integral gain, 1/s.
    #[serde(default)]
    pub ki: Option<f64>,
    /// PID derivative gain, s.
    #[serde(default)]
    pub kd: Option<f64>,
    /// PID derivative filter time constant, s (none: unfiltered, the paper's 8-parameter form).
    #[serde(default)]
    pub tf: Option<f64>,
    /// Actuator limits applied by the RST runtime (with anti-windup).
    #[serde(default)]
    pub limits: Limits,
    /// Run a tuning whose closed loop on the design model is unstable (refused by default).
    #[serde(default)]
    pub allow_unstable: bool,
}

impl ControllerSpec {
    /// A law with horizon `ny` and weighting `lambda`, everything else at its default (no
    /// PID gains, no limits, unstable designs refused).
    pub fn new(law: LawKind, ny: Option<usize>, lambda: f64) -> Self {
        Self {
            law,
            ny,
            nu: None,
            lambda,
            kp: None,
            ki: None,
            kd: None,
            tf: None,
            limits: Limits::default(),
            allow_unstable: false,
        }
    }
}

/// Actuator limits in engineering units of u. Absent means unlimited.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Lowest u.
    pub u_min: Option<f64>,
    /// Highest u.
    pub u_max: Option<f64>,
    /// Largest |Δu| per sample.
    pub du_max: Option<f64>,
}

//! The settings as written (`[rt]` tables, `--rt` flags), their merge and their validation.
//!
//! Two shapes: [`RtTable`] is one layer as written, every key optional (an absent key
//! inherits from the layer below); [`RtSettings`] is the resolved, validated result that a
//! process applies. [`resolve_layers`] merges layers in order, later ones winning field by
//! field, and names the layer a refused value came from (`rt.priority`,
//! `process.plant.rt.cpus`, `--rt`).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Lowest real-time priority (SCHED_FIFO, SCHED_RR).
pub const PRIORITY_MIN: u8 = 1;
/// Highest real-time priority.
pub const PRIORITY_MAX: u8 = 99;
/// Largest timer slack accepted, ns (1 s; the kernel's default is 50 µs).
pub const TIMER_SLACK_MAX_NS: u64 = 1_000_000_000;
/// CPU numbers must be below this (the size of a `cpu_set_t`).
pub const CPU_SETSIZE: usize = libc::CPU_SETSIZE as usize;

/// Scheduling policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RtPolicy {
    /// SCHED_FIFO: runs until it blocks or a higher priority wants the CPU.
    Fifo,
    /// SCHED_RR: SCHED_FIFO with a time slice among equal priorities.
    Rr,
    /// SCHED_OTHER: the normal time-sharing policy (no priority).
    #[default]
    Other,
}

impl RtPolicy {
    /// `fifo`, `rr` or `other`.
    pub fn as_str(self) -> &'static str {
        match self {
            RtPolicy::Fifo => "fifo",
            RtPolicy::Rr => "rr",
            RtPolicy::Other => "other",
        }
    }

    /// A real-time policy (takes a priority).
    pub fn is_realtime(self) -> bool {
        self != RtPolicy::Other
    }

    /// The `SCHED_*` constant.
    pub fn sched(self) -> libc::c_int {
        match self {
            RtPolicy::Fifo => libc::SCHED_FIFO,
            RtPolicy::Rr => libc::SCHED_RR,
            RtPolicy::Other => libc::SCHED_OTHER,
        }
    }

    /// The policy of a `SCHED_*` constant (batch and idle count as other).
    pub fn from_sched(policy: libc::c_int) -> Self {
        match policy & !libc::SCHED_RESET_ON_FORK {
            libc::SCHED_FIFO => RtPolicy::Fifo,
            libc::SCHED_RR => RtPolicy::Rr,
            _ => RtPolicy::Other,
        }
    }
}

impl fmt::Display for RtPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for RtPolicy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "fifo" => Ok(RtPolicy::Fifo),
            "rr" => Ok(RtPolicy::Rr),
            "other" => Ok(RtPolicy::Other),
            _ => Err(POLICY_EXPECTED.into()),
        }
    }
}

const POLICY_EXPECTED: &str = "unknown policy; expected \"fifo\", \"rr\" or \"other\"";

/// A refused setting, or one that could not be obtained while `required` was set.
///
/// The validation variants name the field (as written: `rt.priority`,
/// `process.plant.rt.cpus`, `--rt`), the value and the limit.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum RtError {
    /// An unknown policy.
    #[error("field `{field}` = {value}: {limit}")]
    Policy {
        /// Where it was written.
        field: String,
        /// The value as written.
        value: String,
        /// What is accepted.
        limit: String,
    },
    /// A priority out of 1..=99, one with policy `other`, or a real-time policy without one.
    #[error("field `{field}` = {value}: {limit}")]
    Priority {
        /// Where it was written.
        field: String,
        /// The value as written.
        value: String,
        /// What is accepted.
        limit: String,
    },
    /// A CPU that does not exist here or that the process may not run on, or an empty list.
    #[error("field `{field}` = {value}: {limit}")]
    Cpus {
        /// Where it was written.
        field: String,
        /// The value as written.
        value: String,
        /// What is accepted.
        limit: String,
    },
    /// A timer slack out of 1..=[`TIMER_SLACK_MAX_NS`].
    #[error("field `{field}` = {value}: {limit}")]
    TimerSlack {
        /// Where it was written.
        field: String,
        /// The value as written.
        value: String,
        /// What is accepted.
        limit: String,
    },
    /// With `required = true`: what could not be obtained (one line per setting).
    #[error("refusing to start (required = true): {}", .0.join("; "))]
    NotObtained(Vec<String>),
}

impl RtError {
    /// (field, value, limit) of a validation error; `None` for [`RtError::NotObtained`].
    pub fn parts(&self) -> Option<(&str, &str, &str)> {
        match self {
            RtError::Policy {
                field,
                value,
                limit,
            }
            | RtError::Priority {
                field,
                value,
                limit,
            }
            | RtError::Cpus {
                field,
                value,
                limit,
            }
            | RtError::TimerSlack {
                field,
                value,
                limit,
            } => Some((field, value, limit)),
            RtError::NotObtained(_) => None,
        }
    }
}

/// The real-time settings of one process, resolved and validated.
///
/// Applies to the calling thread and the threads it starts afterwards (see
/// [`crate::rt::apply()`]).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(try_from = "RtTable")]
pub struct RtSettings {
    /// Scheduling policy (`other` by default).
    pub policy: RtPolicy,
    /// Priority 1..=99 for `fifo` and `rr` (required there); none for `other`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub priority: Option<u8>,
    /// CPUs to run on (affinity); all allowed ones when unset.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cpus: Option<Vec<usize>>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE) and pre-fault the stack.
    pub lock_memory: bool,
    /// PR_SET_TIMERSLACK, ns; unset: 1 ns for a loop process under `other`, else untouched.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timer_slack_ns: Option<u64>,
    /// Refuse to start (error) when a setting cannot be obtained, instead of a warning.
    pub required: bool,
}

impl TryFrom<RtTable> for RtSettings {
    type Error = RtError;
    fn try_from(t: RtTable) -> Result<Self, RtError> {
        t.resolve("rt")
    }
}

/// One `[rt]` table or set of flags as written: every key optional.
///
/// Integers are read as `i64` so that a negative or oversized value is refused by the
/// validation with its field name rather than by the TOML reader.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtTable {
    /// `"fifo"`, `"rr"` or `"other"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<String>,
    /// 1..=99.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub priority: Option<i64>,
    /// CPU numbers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpus: Option<Vec<i64>>,
    /// Lock the process's memory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lock_memory: Option<bool>,
    /// Timer slack, ns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timer_slack_ns: Option<i64>,
    /// Refuse to start when a setting cannot be obtained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub required: Option<bool>,
}

impl RtTable {
    /// No key set.
    pub fn is_empty(&self) -> bool {
        *self == RtTable::default()
    }

    /// `self` overridden by `over`, field by field (a key set in `over` wins). A layer that
    /// sets `policy = "other"` without a priority drops the inherited priority.
    pub fn merge(&self, over: &RtTable) -> RtTable {
        let priority = match (&over.priority, over.policy.as_deref()) {
            (Some(p), _) => Some(*p),
            (None, Some("other")) => None,
            (None, _) => self.priority,
        };
        RtTable {
            policy: over.policy.clone().or_else(|| self.policy.clone()),
            priority,
            cpus: over.cpus.clone().or_else(|| self.cpus.clone()),
            lock_memory: over.lock_memory.or(self.lock_memory),
            timer_slack_ns: over.timer_slack_ns.or(self.timer_slack_ns),
            required: over.required.or(self.required),
        }
    }

    /// Resolve this one table; `prefix` names it in errors (`rt`, `process.plant.rt`). CPUs
    /// are checked against the host ([`CpuCheck::Host`]).
    pub fn resolve(&self, prefix: &str) -> Result<RtSettings, RtError> {
        resolve_layers(&[RtLayer::table(prefix, self)], CpuCheck::Host)
    }
}

/// How strictly CPU numbers are checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CpuCheck {
    /// Each CPU must exist on this host (below the number of configured CPUs).
    Host,
    /// Each CPU must be one the calling process may run on (`sched_getaffinity`): what the
    /// launcher checks before anything starts.
    Allowed,
}

/// Where a layer's values were written, for error messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RtSource<'a> {
    /// A TOML table; its dotted name (`rt`, `process.plant.rt`).
    Table(&'a str),
    /// Command-line flags (`--rt`, `--cpus`, ...).
    Flags,
}

impl RtSource<'_> {
    /// The name of `key` in this source.
    pub fn field(&self, key: &str) -> String {
        match self {
            RtSource::Table(prefix) => format!("{prefix}.{key}"),
            RtSource::Flags => match key {
                "policy" | "priority" => "--rt".into(),
                "cpus" => "--cpus".into(),
                "lock_memory" => "--lock-memory".into(),
                "timer_slack_ns" => "--timer-slack-ns".into(),
                "required" => "--rt-required".into(),
                other => format!("--{other}"),
            },
        }
    }
}

/// One layer of [`resolve_layers`].
#[derive(Debug, Clone, Copy)]
pub struct RtLayer<'a> {
    /// Where it was written.
    pub source: RtSource<'a>,
    /// Its keys.
    pub table: &'a RtTable,
}

impl<'a> RtLayer<'a> {
    /// A TOML table named `prefix`.
    pub fn table(prefix: &'a str, table: &'a RtTable) -> Self {
        Self {
            source: RtSource::Table(prefix),
            table,
        }
    }

    /// Command-line flags.
    pub fn flags(table: &'a RtTable) -> Self {
        Self {
            source: RtSource::Flags,
            table,
        }
    }
}

/// Merge `layers` in order (later ones override earlier ones field by field, see
/// [`RtTable::merge`]) and validate the result; a refused value is named by the layer that
/// set it.
pub fn resolve_layers(layers: &[RtLayer], cpu_check: CpuCheck) -> Result<RtSettings, RtError> {
    let mut policy: Option<(RtPolicy, String)> = None;
    let mut priority: Option<(u8, String)> = None;
    let mut cpus: Option<(Vec<usize>, String)> = None;
    let mut out = RtSettings::default();
    for layer in layers {
        let t = layer.table;
        let field = |key: &str| layer.source.field(key);
        if let Some(p) = &t.policy {
            let pol = check_policy(&field("policy"), p)?;
            if pol == RtPolicy::Other && t.priority.is_none() {
                priority = None;
            }
            policy = Some((pol, field("priority")));
        }
        if let Some(n) = t.priority {
            priority = Some((check_priority(&field("priority"), n)?, field("priority")));
        }
        if let Some(list) = &t.cpus {
            cpus = Some((check_cpus(&field("cpus"), list, cpu_check)?, field("cpus")));
        }
        if let Some(b) = t.lock_memory {
            out.lock_memory = b;
        }
        if let Some(ns) = t.timer_slack_ns {
            out.timer_slack_ns = Some(check_timer_slack(&field("timer_slack_ns"), ns)?);
        }
        if let Some(b) = t.required {
            out.required = b;
        }
    }
    let (pol, pol_field) = policy.unwrap_or((RtPolicy::Other, String::new()));
    match (pol, priority) {
        (RtPolicy::Other, Some((n, field))) => {
            return Err(RtError::Priority {
                field,
                value: n.to_string(),
                limit: "policy other takes no priority (fifo and rr take 1..=99)".into(),
            });
        }
        (p, None) if p.is_realtime() => {
            return Err(RtError::Priority {
                field: pol_field,
                value: "(missing)".into(),
                limit: format!(
                    "policy {p} needs a priority {PRIORITY_MIN}..={PRIORITY_MAX}, e.g. {p}:50"
                ),
            });
        }
        (_, p) => out.priority = p.map(|(n, _)| n),
    }
    out.policy = pol;
    out.cpus = cpus.map(|(c, _)| c);
    Ok(out)
}

impl RtSettings {
    /// Nothing asked: the process runs as it was started (except a loop process's default
    /// timer slack).
    pub fn is_default(&self) -> bool {
        *self == RtSettings::default()
    }

    /// Check every value (as [`resolve_layers`] does), fields named `prefix.<key>`.
    pub fn validate(&self, prefix: &str, cpu_check: CpuCheck) -> Result<(), RtError> {
        resolve_layers(&[RtLayer::table(prefix, &self.to_table())], cpu_check).map(|_| ())
    }

    /// The same settings as one layer (for writing and merging).
    pub fn to_table(&self) -> RtTable {
        RtTable {
            policy: (self.policy != RtPolicy::Other || self.priority.is_some())
                .then(|| self.policy.as_str().to_string()),
            priority: self.priority.map(i64::from),
            cpus: self
                .cpus
                .as_ref()
                .map(|c| c.iter().map(|&n| n as i64).collect()),
            lock_memory: self.lock_memory.then_some(true),
            timer_slack_ns: self.timer_slack_ns.map(|n| n as i64),
            required: self.required.then_some(true),
        }
    }

    /// The process flags that give these settings (see [`crate::rt::RtArgs`]); empty for the
    /// defaults.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = Vec::new();
        match (self.policy, self.priority) {
            (RtPolicy::Other, None) => {}
            (p, Some(n)) => a.extend(["--rt".into(), format!("{p}:{n}")]),
            (p, None) => a.extend(["--rt".into(), p.to_string()]),
        }
        if let Some(c) = &self.cpus {
            a.extend(["--cpus".into(), cpu_list(c)]);
        }
        if self.lock_memory {
            a.push("--lock-memory".into());
        }
        if let Some(ns) = self.timer_slack_ns {
            a.extend(["--timer-slack-ns".into(), ns.to_string()]);
        }
        if self.required {
            a.push("--rt-required".into());
        }
        a
    }

    /// `fifo:50`, `rr:10` or `other`.
    pub fn policy_text(&self) -> String {
        policy_text(self.policy, self.priority.unwrap_or(0))
    }
}

/// `fifo:50`, `rr:10` or `other`.
pub fn policy_text(policy: RtPolicy, priority: u8) -> String {
    if policy.is_realtime() {
        format!("{policy}:{priority}")
    } else {
        policy.to_string()
    }
}

/// `0,1,3` (as `--cpus` takes it).
pub fn cpu_list(cpus: &[usize]) -> String {
    cpus.iter()
        .map(|c| c.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// `0-3,6`: a compact CPU list for messages.
pub fn cpu_ranges(cpus: &[usize]) -> String {
    let mut v = cpus.to_vec();
    v.sort_unstable();
    v.dedup();
    let mut parts = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            v[i].to_string()
        } else {
            format!("{}-{}", v[i], v[j])
        });
        i = j + 1;
    }
    if parts.is_empty() {
        "none".into()
    } else {
        parts.join(",")
    }
}

fn check_policy(field: &str, p: &str) -> Result<RtPolicy, RtError> {
    p.parse().map_err(|limit| RtError::Policy {
        field: field.into(),
        value: format!("{p:?}"),
        limit,
    })
}

/// A priority in 1..=99.
pub(crate) fn check_priority(field: &str, n: i64) -> Result<u8, RtError> {
    if (i64::from(PRIORITY_MIN)..=i64::from(PRIORITY_MAX)).contains(&n) {
        Ok(n as u8)
    } else {
        Err(RtError::Priority {
            field: field.into(),
            value: n.to_string(),
            limit: format!(
                "a real-time priority is {PRIORITY_MIN}..={PRIORITY_MAX} (SCHED_FIFO, SCHED_RR)"
            ),
        })
    }
}

/// A timer slack in 1..=[`TIMER_SLACK_MAX_NS`].
pub(crate) fn check_timer_slack(field: &str, ns: i64) -> Result<u64, RtError> {
    if ns >= 1 && ns as u64 <= TIMER_SLACK_MAX_NS {
        Ok(ns as u64)
    } else {
        Err(RtError::TimerSlack {
            field: field.into(),
            value: ns.to_string(),
            limit: format!(
                "the timer slack is 1..={TIMER_SLACK_MAX_NS} ns (0 would reset it to the \
                 default of 50 µs)"
            ),
        })
    }
}

fn check_cpus(field: &str, list: &[i64], check: CpuCheck) -> Result<Vec<usize>, RtError> {
    let value = format!(
        "[{}]",
        list.iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let err = |limit: String| RtError::Cpus {
        field: field.into(),
        value: value.clone(),
        limit,
    };
    if list.is_empty() {
        return Err(err("must name at least one CPU".into()));
    }
    let host = crate::rt::apply::host_cpus();
    let allowed = match check {
        CpuCheck::Host => None,
        CpuCheck::Allowed => Some(crate::rt::apply::allowed_cpus()),
    };
    let mut out = Vec::with_capacity(list.len());
    for &c in list {
        if c < 0 || c as usize >= CPU_SETSIZE.min(host) {
            return Err(err(format!(
                "CPU {c} does not exist on this host (CPUs 0..={})",
                host.saturating_sub(1)
            )));
        }
        let c = c as usize;
        if let Some(a) = &allowed
            && !a.contains(&c)
        {
            return Err(err(format!(
                "CPU {c} is not one this process may run on (allowed: {})",
                cpu_ranges(a)
            )));
        }
        if !out.contains(&c) {
            out.push(c);
        }
    }
    out.sort_unstable();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> RtTable {
        toml::from_str(text).unwrap()
    }

    fn resolve(text: &str) -> Result<RtSettings, RtError> {
        table(text).resolve("rt")
    }

    #[test]
    fn a_table_is_read() {
        let s = resolve(
            "policy = \"fifo\"\npriority = 50\ncpus = [0]\nlock_memory = true\n\
             timer_slack_ns = 1000\nrequired = true\n",
        )
        .unwrap();
        assert_eq!(
            s,
            RtSettings {
                policy: RtPolicy::Fifo,
                priority: Some(50),
                cpus: Some(vec![0]),
                lock_memory: true,
                timer_slack_ns: Some(1000),
                required: true,
            }
        );
        assert_eq!(resolve("").unwrap(), RtSettings::default());
        assert!(resolve("").unwrap().is_default());
        let rr = resolve("policy = \"rr\"\npriority = 1\n").unwrap();
        assert_eq!((rr.policy, rr.priority), (RtPolicy::Rr, Some(1)));
        // RtSettings reads TOML directly too (validated the same way).
        let direct: RtSettings = toml::from_str("policy = \"rr\"\npriority = 99\n").unwrap();
        assert_eq!(direct.priority, Some(99));
        assert!(toml::from_str::<RtSettings>("priority = 0\n").is_err());
    }

    fn refused(text: &str) -> RtError {
        resolve(text).unwrap_err()
    }

    fn assert_names(e: &RtError, field: &str, value: &str, limit: &str) {
        let (f, v, l) = e.parts().unwrap();
        assert_eq!(f, field, "{e}");
        assert_eq!(v, value, "{e}");
        assert!(l.contains(limit), "{e}");
        let text = e.to_string();
        assert!(
            text.contains(field) && text.contains(value) && text.contains(limit),
            "{text}"
        );
    }

    #[test]
    fn priority_0_and_100_are_refused() {
        let e = refused("policy = \"fifo\"\npriority = 0\n");
        assert!(matches!(e, RtError::Priority { .. }));
        assert_names(&e, "rt.priority", "0", "1..=99");
        let e = refused("policy = \"rr\"\npriority = 100\n");
        assert_names(&e, "rt.priority", "100", "1..=99");
        assert_names(
            &refused("policy = \"fifo\"\npriority = -5\n"),
            "rt.priority",
            "-5",
            "1..=99",
        );
    }

    #[test]
    fn a_priority_with_other_and_fifo_without_one_are_refused() {
        let e = refused("policy = \"other\"\npriority = 10\n");
        assert_names(&e, "rt.priority", "10", "policy other takes no priority");
        // No policy means other.
        assert_names(
            &refused("priority = 10\n"),
            "rt.priority",
            "10",
            "takes no priority",
        );
        let e = refused("policy = \"fifo\"\n");
        assert_names(&e, "rt.priority", "(missing)", "needs a priority 1..=99");
    }

    #[test]
    fn an_unknown_policy_is_refused() {
        let e = refused("policy = \"deadline\"\n");
        assert!(matches!(e, RtError::Policy { .. }));
        assert_names(
            &e,
            "rt.policy",
            "\"deadline\"",
            "\"fifo\", \"rr\" or \"other\"",
        );
        // Unknown keys are refused by the reader.
        assert!(toml::from_str::<RtTable>("priorty = 5\n").is_err());
    }

    #[test]
    fn a_cpu_that_does_not_exist_is_refused() {
        let e = refused("cpus = [4096]\n");
        assert!(matches!(e, RtError::Cpus { .. }));
        assert_names(
            &e,
            "rt.cpus",
            "[4096]",
            "CPU 4096 does not exist on this host",
        );
        assert_names(
            &refused("cpus = [-1]\n"),
            "rt.cpus",
            "[-1]",
            "does not exist",
        );
        assert_names(&refused("cpus = []\n"), "rt.cpus", "[]", "at least one CPU");
        let e = table("cpus = [0, 4096]\n")
            .resolve("process.plant.rt")
            .unwrap_err();
        assert_names(&e, "process.plant.rt.cpus", "[0, 4096]", "CPU 4096");
        // Against the CPUs this process may run on.
        let e = resolve_layers(
            &[RtLayer::table("rt", &table("cpus = [4096]\n"))],
            CpuCheck::Allowed,
        )
        .unwrap_err();
        assert!(e.to_string().contains("CPU 4096"), "{e}");
        let first = crate::rt::apply::allowed_cpus()[0];
        let ok = resolve_layers(
            &[RtLayer::table(
                "rt",
                &table(&format!("cpus = [{first}, {first}]\n")),
            )],
            CpuCheck::Allowed,
        )
        .unwrap();
        assert_eq!(ok.cpus, Some(vec![first]), "duplicates are merged");
    }

    #[test]
    fn an_absurd_timer_slack_is_refused() {
        let e = refused("timer_slack_ns = 0\n");
        assert!(matches!(e, RtError::TimerSlack { .. }));
        assert_names(&e, "rt.timer_slack_ns", "0", "1..=1000000000 ns");
        assert_names(
            &refused("timer_slack_ns = 5000000000\n"),
            "rt.timer_slack_ns",
            "5000000000",
            "1..=1000000000",
        );
        assert_eq!(
            resolve("timer_slack_ns = 1\n").unwrap().timer_slack_ns,
            Some(1)
        );
    }

    #[test]
    fn later_layers_win_field_by_field() {
        let stack = table("policy = \"fifo\"\npriority = 50\ncpus = [0]\nlock_memory = true\n");
        let plant = table("priority = 60\nlock_memory = false\n");
        let m = stack.merge(&plant);
        assert_eq!(m.policy.as_deref(), Some("fifo"));
        assert_eq!(m.priority, Some(60));
        assert_eq!(m.cpus, Some(vec![0]));
        assert_eq!(m.lock_memory, Some(false));
        // The reverse order gives the stack's values.
        let r = plant.merge(&stack);
        assert_eq!((r.priority, r.lock_memory), (Some(50), Some(true)));
        // A layer that switches to other drops the inherited priority.
        let other = stack.merge(&table("policy = \"other\"\n"));
        let s = other.resolve("rt").unwrap();
        assert_eq!((s.policy, s.priority), (RtPolicy::Other, None));
        // rr inherits it.
        let rr = stack
            .merge(&table("policy = \"rr\"\n"))
            .resolve("rt")
            .unwrap();
        assert_eq!((rr.policy, rr.priority), (RtPolicy::Rr, Some(50)));
        // Three layers: stack, process, flags.
        let flags = RtTable {
            priority: Some(70),
            ..Default::default()
        };
        let s = resolve_layers(
            &[
                RtLayer::table("rt", &stack),
                RtLayer::table("process.plant.rt", &plant),
                RtLayer::flags(&flags),
            ],
            CpuCheck::Host,
        )
        .unwrap();
        assert_eq!(
            (s.policy, s.priority, s.lock_memory),
            (RtPolicy::Fifo, Some(70), false)
        );
    }

    #[test]
    fn errors_name_the_layer_that_set_the_value() {
        let stack = table("policy = \"fifo\"\npriority = 50\n");
        let plant = table("priority = 100\n");
        let e = resolve_layers(
            &[
                RtLayer::table("rt", &stack),
                RtLayer::table("process.plant.rt", &plant),
            ],
            CpuCheck::Host,
        )
        .unwrap_err();
        assert_names(&e, "process.plant.rt.priority", "100", "1..=99");
        // A priority inherited from the stack, a policy from the process.
        let e = resolve_layers(
            &[
                RtLayer::table("rt", &table("priority = 5\npolicy = \"fifo\"\n")),
                RtLayer::table(
                    "process.plant.rt",
                    &table("policy = \"other\"\npriority = 5\n"),
                ),
            ],
            CpuCheck::Host,
        )
        .unwrap_err();
        assert_names(&e, "process.plant.rt.priority", "5", "takes no priority");
        let flags = RtTable {
            timer_slack_ns: Some(0),
            ..Default::default()
        };
        let e = resolve_layers(&[RtLayer::flags(&flags)], CpuCheck::Host).unwrap_err();
        assert_names(&e, "--timer-slack-ns", "0", "1..=");
    }

    #[test]
    fn settings_go_back_to_flags_and_tables() {
        let s = RtSettings {
            policy: RtPolicy::Fifo,
            priority: Some(50),
            cpus: Some(vec![0, 1]),
            lock_memory: true,
            timer_slack_ns: Some(1000),
            required: true,
        };
        assert_eq!(
            s.to_args(),
            [
                "--rt",
                "fifo:50",
                "--cpus",
                "0,1",
                "--lock-memory",
                "--timer-slack-ns",
                "1000",
                "--rt-required"
            ]
        );
        assert!(RtSettings::default().to_args().is_empty());
        assert_eq!(s.to_table().resolve("rt").unwrap(), s);
        let text = toml::to_string(&s.to_table()).unwrap();
        assert_eq!(table(&text).resolve("rt").unwrap(), s, "{text}");
        assert_eq!(cpu_ranges(&[0, 1, 2, 5, 7, 8]), "0-2,5,7-8");
        assert_eq!(cpu_ranges(&[]), "none");
    }
}

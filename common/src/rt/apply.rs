//! Applying [`RtSettings`] to the calling thread: the system calls, and what was obtained.
//!
//! Order: affinity, memory lock (and pre-faulting), scheduling policy, timer slack. Each
//! setting the process could not get (no privilege, an rlimit, a CPU outside its cpuset)
//! gives one warning line naming the setting, what was asked, the limit and what the process
//! runs with instead; with `required` the same lines make [`apply`] fail.

use std::fmt;
use std::io;

use serde::{Deserialize, Serialize};

use super::settings::{CpuCheck, RtError, RtPolicy, RtSettings, cpu_list, cpu_ranges, policy_text};
use crate::samples::Stats;

/// Stack that [`apply`] pre-faults after locking the memory, KiB.
pub const PREFAULT_STACK_KIB: usize = 256;
/// Without CAP_IPC_LOCK, RLIMIT_MEMLOCK must exceed the process's current mappings by this
/// much before the memory is locked, KiB: with MCL_FUTURE every later mapping (iceoryx2's
/// shared memory, thread stacks, the heap) counts against the limit, and one beyond it
/// would fail.
pub const MEMLOCK_HEADROOM_KIB: u64 = 64 * 1024;

/// CAP_IPC_LOCK: mlock beyond RLIMIT_MEMLOCK.
const CAP_IPC_LOCK: u32 = 14;
/// CAP_SYS_NICE: real-time priorities beyond RLIMIT_RTPRIO.
const CAP_SYS_NICE: u32 = 23;

/// What the process runs with after [`apply`] (read back from the kernel).
///
/// Serialized (into `report.json` as `processes.<name>.rt`) as
/// `{policy, priority, cpus, memory_locked, timer_slack_ns}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RtObtained {
    /// Scheduling policy.
    pub policy: RtPolicy,
    /// Its priority (0 under `other`).
    pub priority: u8,
    /// CPUs the thread may run on.
    pub cpus: Vec<usize>,
    /// mlockall succeeded.
    pub memory_locked: bool,
    /// PR_GET_TIMERSLACK, ns (0 under a real-time policy: the kernel gives those none).
    pub timer_slack_ns: u64,
    /// One line per setting that was not obtained (empty when everything was).
    #[serde(skip)]
    pub warnings: Vec<String>,
}

impl fmt::Display for RtObtained {
    /// `fifo:10, cpus 0-1, memory locked, timer slack 0 ns`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}, cpus {}, memory {}, timer slack {} ns",
            policy_text(self.policy, self.priority),
            cpu_ranges(&self.cpus),
            if self.memory_locked {
                "locked"
            } else {
                "not locked"
            },
            self.timer_slack_ns
        )
    }
}

/// `Stats::rt_policy` values.
pub mod stats_policy {
    /// The process did not report (a binary without real-time settings).
    pub const UNKNOWN: u32 = 0;
    /// SCHED_OTHER.
    pub const OTHER: u32 = 1;
    /// SCHED_FIFO.
    pub const FIFO: u32 = 2;
    /// SCHED_RR.
    pub const RR: u32 = 3;
}

impl RtObtained {
    /// What the calling thread runs with now, read from the kernel (`memory_locked` from
    /// VmLck in /proc/self/status).
    pub fn current() -> Self {
        let (policy, priority) = current_policy();
        Self {
            policy,
            priority,
            cpus: allowed_cpus(),
            memory_locked: proc_status_kib("VmLck").is_some_and(|k| k > 0),
            timer_slack_ns: current_timer_slack_ns(),
            warnings: Vec::new(),
        }
    }

    /// Fill the `rt_*` fields of a stats sample. CPUs from 64 on are not carried.
    pub fn write_stats(&self, s: &mut Stats) {
        s.rt_policy = match self.policy {
            RtPolicy::Other => stats_policy::OTHER,
            RtPolicy::Fifo => stats_policy::FIFO,
            RtPolicy::Rr => stats_policy::RR,
        };
        s.rt_priority = u32::from(self.priority);
        s.rt_cpus_mask = self
            .cpus
            .iter()
            .filter(|&&c| c < 64)
            .fold(0u64, |m, &c| m | (1 << c));
        s.rt_memory_locked = u32::from(self.memory_locked);
        s.rt_timer_slack_ns = self.timer_slack_ns;
    }

    /// What a stats sample reports; `None` if its sender did not report (`rt_policy` 0).
    pub fn from_stats(s: &Stats) -> Option<Self> {
        let policy = match s.rt_policy {
            stats_policy::OTHER => RtPolicy::Other,
            stats_policy::FIFO => RtPolicy::Fifo,
            stats_policy::RR => RtPolicy::Rr,
            _ => return None,
        };
        Some(Self {
            policy,
            priority: u8::try_from(s.rt_priority).unwrap_or(u8::MAX),
            cpus: (0..64).filter(|c| s.rt_cpus_mask & (1 << c) != 0).collect(),
            memory_locked: s.rt_memory_locked != 0,
            timer_slack_ns: s.rt_timer_slack_ns,
            warnings: Vec::new(),
        })
    }
}

/// Apply `s` to the calling thread (and so to the threads it starts later; call it before
/// starting any). `loop_process`: the plant or the controller, whose timer slack defaults
/// to 1 ns under `other`.
///
/// Values are checked first (a refused value is an error whatever `required` says; CPUs
/// against the host). What cannot be obtained goes into [`RtObtained::warnings`], or makes
/// it fail with [`RtError::NotObtained`] when `s.required`.
///
/// Memory: with `lock_memory` all current and future mappings are locked and
/// [`PREFAULT_STACK_KIB`] of stack are touched. Heap buffers are locked as they are
/// allocated, so a loop should size its buffers before its first tick (as the plant's and
/// controller's `Vec::with_capacity` inboxes do), not grow them in the loop.
pub fn apply(s: &RtSettings, loop_process: bool) -> Result<RtObtained, RtError> {
    s.validate("rt", CpuCheck::Host)?;
    let mut short: Vec<Shortfall> = Vec::new();

    if let Some(cpus) = &s.cpus {
        let before = allowed_cpus();
        match set_affinity(cpus) {
            Ok(()) => {
                let now = allowed_cpus();
                if &now != cpus {
                    let missing: Vec<usize> =
                        cpus.iter().copied().filter(|c| !now.contains(c)).collect();
                    short.push(Shortfall {
                        setting: "rt.cpus",
                        asked: cpu_list(cpus),
                        why: format!(
                            "CPU {} not allowed by this process's cpuset",
                            cpu_list(&missing)
                        ),
                        instead: format!("on CPUs {}", cpu_ranges(&now)),
                    });
                }
            }
            Err(e) => short.push(Shortfall {
                setting: "rt.cpus",
                asked: cpu_list(cpus),
                why: format!(
                    "sched_setaffinity: {} (this process may run on CPUs {})",
                    errno_text(&e),
                    cpu_ranges(&before)
                ),
                instead: format!("on CPUs {}", cpu_ranges(&allowed_cpus())),
            }),
        }
    }

    let mut memory_locked = false;
    if s.lock_memory {
        match lock_memory() {
            Ok(()) => {
                memory_locked = true;
                prefault_stack(PREFAULT_STACK_KIB);
            }
            Err(why) => short.push(Shortfall {
                setting: "rt.lock_memory",
                asked: "mlockall(MCL_CURRENT|MCL_FUTURE)".into(),
                why,
                instead: "with its memory not locked".into(),
            }),
        }
    }

    if s.policy.is_realtime() || current_policy().0.is_realtime() {
        let prio = s.priority.unwrap_or(0);
        if let Err(e) = set_scheduler(s.policy, prio) {
            let rl = rlimit(libc::RLIMIT_RTPRIO);
            let caps = if has_capability(CAP_SYS_NICE) {
                "CAP_SYS_NICE held"
            } else {
                "no CAP_SYS_NICE"
            };
            // Within RLIMIT_RTPRIO an unprivileged process may still get a lower priority.
            let ceiling = rl.soft.filter(|&n| n >= 1 && n < u64::from(prio));
            if let Some(n) = ceiling {
                let _ = set_scheduler(s.policy, n as u8);
            }
            let (pol, got) = current_policy();
            short.push(Shortfall {
                setting: "rt.policy",
                asked: policy_text(s.policy, prio),
                why: format!(
                    "sched_setscheduler: {} (RLIMIT_RTPRIO = {}, {caps})",
                    errno_text(&e),
                    rl.soft_text()
                ),
                instead: format!("with {}", policy_text(pol, got)),
            });
        }
    }

    let (policy, priority) = current_policy();
    let slack = match s.timer_slack_ns {
        Some(ns) => Some(ns),
        None if loop_process && !policy.is_realtime() => Some(1),
        None => None,
    };
    if let Some(ns) = slack {
        let result = set_timer_slack(ns);
        let got = current_timer_slack_ns();
        // Real-time threads have no slack (the kernel reports 0): nothing was lost.
        if s.timer_slack_ns.is_some() && !policy.is_realtime() && (result.is_err() || got != ns) {
            let why = match result {
                Err(e) => format!("prctl(PR_SET_TIMERSLACK): {}", errno_text(&e)),
                Ok(()) => "the kernel kept another value".into(),
            };
            short.push(Shortfall {
                setting: "rt.timer_slack_ns",
                asked: format!("{ns} ns"),
                why,
                instead: format!("with {got} ns"),
            });
        }
    }

    if s.required && !short.is_empty() {
        return Err(RtError::NotObtained(
            short.iter().map(Shortfall::refusal).collect(),
        ));
    }
    let warnings = short.iter().map(Shortfall::warning).collect();
    Ok(RtObtained {
        policy,
        priority,
        cpus: allowed_cpus(),
        memory_locked,
        timer_slack_ns: current_timer_slack_ns(),
        warnings,
    })
}

/// A setting that was not obtained.
struct Shortfall {
    /// `rt.policy`, `rt.cpus`, ...
    setting: &'static str,
    /// What was asked.
    asked: String,
    /// The call that failed and the limit.
    why: String,
    /// What the process runs with: `with other`, `on CPUs 0-1`.
    instead: String,
}

impl Shortfall {
    /// The warning line: `rt.policy: asked fifo:10; ...; runs with other instead`.
    fn warning(&self) -> String {
        format!(
            "{}: asked {}; {}; runs {} instead",
            self.setting, self.asked, self.why, self.instead
        )
    }

    /// The same when `required` is set: the process does not run.
    fn refusal(&self) -> String {
        format!(
            "{}: asked {}; {} (it would run {})",
            self.setting, self.asked, self.why, self.instead
        )
    }
}

/// `EPERM (Operation not permitted)`.
fn errno_text(e: &io::Error) -> String {
    let name = match e.raw_os_error() {
        Some(libc::EPERM) => "EPERM",
        Some(libc::EINVAL) => "EINVAL",
        Some(libc::ENOMEM) => "ENOMEM",
        Some(libc::EAGAIN) => "EAGAIN",
        Some(libc::ESRCH) => "ESRCH",
        Some(libc::EFAULT) => "EFAULT",
        _ => return e.to_string(),
    };
    let text = e.to_string();
    let text = text.split(" (os error").next().unwrap_or(&text);
    format!("{name} ({text})")
}

/// Touch `kib` KiB of stack below the caller's frame, so that those pages are mapped (and,
/// after mlockall, locked) before the loop needs them.
#[inline(never)]
pub fn prefault_stack(kib: usize) {
    const CHUNK: usize = 16 * 1024;
    #[inline(never)]
    fn touch(chunks: usize) {
        let mut buf = [0u8; CHUNK];
        for b in buf.iter_mut().step_by(4096) {
            *b = 1;
        }
        std::hint::black_box(&mut buf);
        if chunks > 1 {
            touch(chunks - 1);
        }
        std::hint::black_box(&buf);
    }
    touch(kib.div_ceil(16).max(1));
}

/// The CPUs the calling thread may run on (`sched_getaffinity`), ascending; all configured
/// CPUs if the call fails.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: the pointer and size describe `set`, which we own.
    let r = unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    if r != 0 {
        return (0..host_cpus()).collect();
    }
    (0..super::settings::CPU_SETSIZE)
        // SAFETY: cpu < CPU_SETSIZE, within `set`.
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect()
}

/// CPUs configured on this host (`sysconf(_SC_NPROCESSORS_CONF)`, at least 1).
pub fn host_cpus() -> usize {
    // SAFETY: sysconf reads a constant; no memory is passed.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_CONF) };
    if n > 0 {
        n as usize
    } else {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    }
}

fn set_affinity(cpus: &[usize]) -> io::Result<()> {
    // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus {
        // SAFETY: validated: c < CPU_SETSIZE, within `set`.
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    // SAFETY: the pointer and size describe `set`, which we own.
    let r = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

fn set_scheduler(policy: RtPolicy, priority: u8) -> io::Result<()> {
    let param = libc::sched_param {
        sched_priority: libc::c_int::from(priority),
    };
    // SAFETY: `param` is a valid sched_param that outlives the call; pid 0 is this thread.
    let r = unsafe { libc::sched_setscheduler(0, policy.sched(), &param) };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// The calling thread's policy and priority.
fn current_policy() -> (RtPolicy, u8) {
    // SAFETY: pid 0 is this thread; no memory is passed.
    let policy = unsafe { libc::sched_getscheduler(0) };
    let mut param = libc::sched_param { sched_priority: 0 };
    // SAFETY: `param` is ours and writable.
    let r = unsafe { libc::sched_getparam(0, &mut param) };
    let prio = if r == 0 {
        u8::try_from(param.sched_priority).unwrap_or(0)
    } else {
        0
    };
    (RtPolicy::from_sched(policy), prio)
}

fn lock_memory() -> Result<(), String> {
    let rl = rlimit(libc::RLIMIT_MEMLOCK);
    let cap = has_capability(CAP_IPC_LOCK);
    if !cap && let Some(limit) = rl.soft {
        let mapped = proc_status_kib("VmSize").unwrap_or(0);
        let limit_kib = limit / 1024;
        if limit_kib < mapped + MEMLOCK_HEADROOM_KIB {
            return Err(format!(
                "RLIMIT_MEMLOCK = {limit_kib} KiB is too small (this process maps {mapped} KiB \
                 and would need {MEMLOCK_HEADROOM_KIB} KiB more for its later mappings), \
                 no CAP_IPC_LOCK"
            ));
        }
    }
    // SAFETY: mlockall takes flags only.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 {
        Ok(())
    } else {
        let e = io::Error::last_os_error();
        Err(format!(
            "mlockall: {} (RLIMIT_MEMLOCK = {}, {})",
            errno_text(&e),
            rl.soft_bytes_text(),
            if cap {
                "CAP_IPC_LOCK held"
            } else {
                "no CAP_IPC_LOCK"
            }
        ))
    }
}

fn set_timer_slack(ns: u64) -> io::Result<()> {
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument; the others are unused.
    let r = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

fn current_timer_slack_ns() -> u64 {
    // SAFETY: PR_GET_TIMERSLACK takes no argument and returns the slack.
    let r = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0) };
    u64::try_from(r).unwrap_or(0)
}

/// A soft resource limit (`None`: unlimited).
#[derive(Debug, Clone, Copy)]
struct Rlimit {
    soft: Option<u64>,
}

impl Rlimit {
    fn soft_text(&self) -> String {
        self.soft.map_or("unlimited".into(), |n| n.to_string())
    }

    fn soft_bytes_text(&self) -> String {
        self.soft
            .map_or("unlimited".into(), |n| format!("{} KiB", n / 1024))
    }
}

fn rlimit(resource: libc::__rlimit_resource_t) -> Rlimit {
    let mut rl = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: `rl` is ours and writable.
    let r = unsafe { libc::getrlimit(resource, &mut rl) };
    Rlimit {
        soft: if r != 0 || rl.rlim_cur == libc::RLIM_INFINITY {
            None
        } else {
            Some(rl.rlim_cur)
        },
    }
}

/// Whether the effective capability set holds `cap` (CapEff in /proc/self/status).
fn has_capability(cap: u32) -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("CapEff:"))
                .and_then(|v| u64::from_str_radix(v.trim(), 16).ok())
        })
        .is_some_and(|mask| mask & (1 << cap) != 0)
}

/// A `kB` field of /proc/self/status (`VmSize`, `VmLck`).
fn proc_status_kib(key: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obtained_goes_through_stats() {
        let o = RtObtained {
            policy: RtPolicy::Fifo,
            priority: 10,
            cpus: vec![0, 3, 63],
            memory_locked: true,
            timer_slack_ns: 0,
            warnings: vec!["x".into()],
        };
        let mut s = Stats::default();
        assert_eq!(RtObtained::from_stats(&s), None, "not reported");
        o.write_stats(&mut s);
        let back = RtObtained::from_stats(&s).unwrap();
        assert_eq!(
            back,
            RtObtained {
                warnings: vec![],
                ..o.clone()
            }
        );
        assert_eq!(
            o.to_string(),
            "fifo:10, cpus 0,3,63, memory locked, timer slack 0 ns"
        );
        let v = serde_json::to_value(&o).unwrap();
        assert_eq!(
            v,
            serde_json::json!({"policy": "fifo", "priority": 10, "cpus": [0, 3, 63],
                               "memory_locked": true, "timer_slack_ns": 0})
        );
    }

    #[test]
    fn defaults_change_nothing_but_a_loop_processes_slack() {
        // In a thread of its own, so that the test runner's other threads are not touched.
        std::thread::spawn(|| {
            let before = RtObtained::current();
            let o = apply(&RtSettings::default(), false).unwrap();
            assert!(o.warnings.is_empty(), "{:?}", o.warnings);
            assert_eq!((o.policy, o.cpus.clone()), (before.policy, before.cpus));
            let o = apply(&RtSettings::default(), true).unwrap();
            if !o.policy.is_realtime() {
                assert_eq!(o.timer_slack_ns, 1);
            }
            let o = apply(
                &RtSettings {
                    timer_slack_ns: Some(2000),
                    ..Default::default()
                },
                true,
            )
            .unwrap();
            assert_eq!(o.timer_slack_ns, 2000);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn affinity_is_set_and_read_back() {
        std::thread::spawn(|| {
            let first = allowed_cpus()[0];
            let o = apply(
                &RtSettings {
                    cpus: Some(vec![first]),
                    ..Default::default()
                },
                false,
            )
            .unwrap();
            assert_eq!(o.cpus, vec![first]);
            assert!(o.warnings.is_empty(), "{:?}", o.warnings);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn values_are_checked_before_any_call() {
        let e = apply(
            &RtSettings {
                policy: RtPolicy::Fifo,
                priority: Some(0),
                ..Default::default()
            },
            true,
        )
        .unwrap_err();
        assert!(e.to_string().contains("rt.priority"), "{e}");
    }

    #[test]
    fn a_real_time_policy_is_obtained_or_warned_about() {
        std::thread::spawn(|| {
            let fifo = RtSettings {
                policy: RtPolicy::Fifo,
                priority: Some(1),
                ..Default::default()
            };
            let o = apply(&fifo, true).unwrap();
            if o.policy == RtPolicy::Fifo {
                assert_eq!(o.priority, 1);
                assert!(o.warnings.is_empty(), "{:?}", o.warnings);
                assert_eq!(o.timer_slack_ns, 0, "real-time threads have no slack");
            } else {
                assert_eq!(o.warnings.len(), 1, "{:?}", o.warnings);
                let w = &o.warnings[0];
                assert!(
                    w.starts_with("rt.policy: asked fifo:1;") && w.contains("RLIMIT_RTPRIO"),
                    "{w}"
                );
            }
            // Back to other (never needs a privilege).
            let o = apply(&RtSettings::default(), false).unwrap();
            assert_eq!((o.policy, o.priority), (RtPolicy::Other, 0));
        })
        .join()
        .unwrap();
    }

    #[test]
    fn the_stack_is_prefaulted() {
        prefault_stack(PREFAULT_STACK_KIB);
        prefault_stack(0);
    }
}

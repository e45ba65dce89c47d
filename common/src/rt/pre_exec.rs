//! Real-time settings applied by a parent to a child it starts, between `fork` and `exec`:
//! for a program that is not one of hil's (a Python controller), which cannot be relied on
//! to apply them itself.
//!
//! Everything is computed before the fork ([`PreExec::new`]); in the child
//! ([`PreExec::apply_in_child`]) only raw system calls run (no allocation, no lock), as a
//! `pre_exec` hook requires. Policy, priority, affinity and timer slack survive `exec`;
//! memory locking does not (`MCL_FUTURE` is cleared by `exec`), so it is left to the
//! program ([`LOCK_MEMORY_ENV`]). What the child really runs with is read back from the
//! parent ([`PreExec::shortfalls`]).
//!
//! ```
//! use hil_common::rt::{PreExec, RtSettings};
//!
//! let pre = PreExec::new(&RtSettings::default(), true);
//! // Under `other`, a loop process gets a timer slack of 1 ns, nothing else.
//! assert_eq!(pre.timer_slack_ns(), Some(1));
//! assert!(!pre.lock_memory());
//! ```

use std::io;

use super::settings::{RtPolicy, RtSettings};

/// The environment variable set to `1` for a program whose settings ask for locked memory:
/// `mlockall` does not survive `exec`, the program locks itself (the `hil` Python package
/// does).
pub const LOCK_MEMORY_ENV: &str = "HIL_RT_LOCK_MEMORY";

/// Settings ready to be applied in a forked child.
#[derive(Clone, Copy)]
pub struct PreExec {
    cpus: Option<libc::cpu_set_t>,
    cpu_list: [u16; 8],
    cpu_count: usize,
    sched: Option<(libc::c_int, libc::c_int)>,
    asked: (RtPolicy, u8),
    slack: Option<u64>,
    required: bool,
    lock_memory: bool,
}

impl std::fmt::Debug for PreExec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PreExec")
            .field("sched", &self.sched)
            .field("cpus", &self.cpus.is_some())
            .field("slack", &self.slack)
            .field("required", &self.required)
            .finish()
    }
}

impl PreExec {
    /// From validated settings; `loop_process` as for [`super::apply()`] (a loop process
    /// under `other` gets a timer slack of 1 ns unless one is set).
    pub fn new(s: &RtSettings, loop_process: bool) -> Self {
        let cpus = s.cpus.as_ref().map(|list| {
            // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
            let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
            for &c in list {
                // SAFETY: validated: c < CPU_SETSIZE, within `set`.
                unsafe { libc::CPU_SET(c, &mut set) };
            }
            set
        });
        let mut cpu_list = [0u16; 8];
        let cpu_count = s.cpus.as_ref().map_or(0, Vec::len);
        for (slot, &c) in cpu_list.iter_mut().zip(s.cpus.iter().flatten()) {
            *slot = c as u16;
        }
        let prio = s.priority.unwrap_or(0);
        let sched = s
            .policy
            .is_realtime()
            .then(|| (s.policy.sched(), libc::c_int::from(prio)));
        let slack = match s.timer_slack_ns {
            Some(ns) => Some(ns),
            None if loop_process && !s.policy.is_realtime() => Some(1),
            None => None,
        };
        Self {
            cpus,
            cpu_list,
            cpu_count,
            sched,
            asked: (s.policy, prio),
            slack,
            required: s.required,
            lock_memory: s.lock_memory,
        }
    }

    /// The timer slack the child is given, ns.
    pub fn timer_slack_ns(&self) -> Option<u64> {
        self.slack
    }

    /// Whether the settings ask for locked memory (left to the program: [`LOCK_MEMORY_ENV`]).
    pub fn lock_memory(&self) -> bool {
        self.lock_memory
    }

    /// Apply the settings to the calling (forked, not yet exec'd) process. A call that
    /// fails is skipped, unless the settings are `required`: then its error ends the
    /// spawn (the parent's `spawn` returns it).
    ///
    /// # Safety
    /// Only system calls on plain data run here; call it only in a `pre_exec` hook or on
    /// a thread whose scheduling may change.
    pub unsafe fn apply_in_child(&self) -> io::Result<()> {
        let fail = |required: bool| -> io::Result<()> {
            if required {
                Err(io::Error::last_os_error())
            } else {
                Ok(())
            }
        };
        if let Some(set) = &self.cpus {
            // SAFETY: the pointer and size describe `set`, a copy of ours.
            let r =
                unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), set) };
            if r != 0 {
                fail(self.required)?;
            }
        }
        if let Some((policy, prio)) = self.sched {
            let param = libc::sched_param {
                sched_priority: prio,
            };
            // SAFETY: `param` is a valid sched_param that outlives the call.
            if unsafe { libc::sched_setscheduler(0, policy, &param) } != 0 {
                fail(self.required)?;
            }
        }
        if let Some(ns) = self.slack {
            // SAFETY: PR_SET_TIMERSLACK takes one integer argument.
            if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) } != 0 {
                fail(self.required)?;
            }
        }
        Ok(())
    }

    /// What the child `pid` did not get, as warning lines (`rt.policy: asked fifo:50;
    /// runs with other:0 instead`), read from outside: its policy and priority and its CPUs.
    pub fn shortfalls(&self, pid: u32) -> Vec<String> {
        let pid = pid as libc::pid_t;
        let mut out = Vec::new();
        if self.sched.is_some() {
            // SAFETY: plain queries of another process; `param` is ours.
            let policy = unsafe { libc::sched_getscheduler(pid) };
            let mut param = libc::sched_param { sched_priority: 0 };
            // SAFETY: as above.
            let r = unsafe { libc::sched_getparam(pid, &mut param) };
            let (want_pol, want_prio) = self.asked;
            if r == 0
                && (policy != want_pol.sched() || param.sched_priority != i32::from(want_prio))
            {
                out.push(format!(
                    "rt.policy: asked {}:{want_prio}; the program was started with policy {policy} priority {} instead (no privilege or RLIMIT_RTPRIO)",
                    want_pol.as_str(),
                    param.sched_priority
                ));
            }
        }
        if let Some(want) = &self.cpus {
            // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
            let mut got: libc::cpu_set_t = unsafe { std::mem::zeroed() };
            // SAFETY: the pointer and size describe `got`, which we own.
            let r = unsafe {
                libc::sched_getaffinity(pid, std::mem::size_of::<libc::cpu_set_t>(), &mut got)
            };
            let same = (0..libc::CPU_SETSIZE as usize).all(|c| {
                // SAFETY: c < CPU_SETSIZE.
                unsafe { libc::CPU_ISSET(c, want) == libc::CPU_ISSET(c, &got) }
            });
            if r == 0 && !same {
                let asked: Vec<String> = self.cpu_list[..self.cpu_count.min(8)]
                    .iter()
                    .map(u16::to_string)
                    .collect();
                out.push(format!(
                    "rt.cpus: asked {}; not obtained for the program (its cpuset)",
                    asked.join(",")
                ));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_are_applied_to_a_child_before_exec() {
        // Affinity to the first allowed CPU and a timer slack: both obtainable unprivileged.
        let cpu = super::super::allowed_cpus()[0];
        let s = RtSettings {
            cpus: Some(vec![cpu]),
            timer_slack_ns: Some(12_345),
            ..RtSettings::default()
        };
        let pre = PreExec::new(&s, true);
        let mut cmd = std::process::Command::new("sh");
        cmd.args([
            "-c",
            "grep Cpus_allowed_list /proc/self/status; cat /proc/self/timerslack_ns",
        ]);
        use std::os::unix::process::CommandExt;
        // SAFETY: apply_in_child only makes system calls on plain data.
        unsafe { cmd.pre_exec(move || pre.apply_in_child()) };
        let out = cmd.output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            text.contains(&format!("Cpus_allowed_list:\t{cpu}\n")),
            "{text}"
        );
        assert!(text.contains("12345"), "{text}");
        // Read from outside: this test process is not pinned to that one CPU (when it may
        // run on more than one).
        let expected = usize::from(super::super::allowed_cpus().len() > 1);
        assert_eq!(pre.shortfalls(std::process::id()).len(), expected);
    }
}

//! Real-time settings of one process: scheduling policy and priority, CPU affinity, memory
//! locking and timer slack.
//!
//! - [`settings`]: [`RtSettings`] (resolved) and [`RtTable`] (one `[rt]` table or set of
//!   flags as written), their merge and validation, [`RtError`];
//! - [`apply`](mod@apply): [`apply()`] on the calling thread (sched_setscheduler,
//!   sched_setaffinity, mlockall and pre-faulting, PR_SET_TIMERSLACK) and [`RtObtained`],
//!   what the process really runs with;
//! - [`pre_exec`]: [`PreExec`], the same settings applied by a parent to a program that is
//!   not one of hil's, between fork and exec;
//! - [`args`]: [`RtArgs`], the `--rt`, `--cpus`, `--lock-memory`, `--timer-slack-ns` and
//!   `--rt-required` flags of every process binary.
//!
//! A process binary flattens [`RtArgs`] into its arguments and calls [`RtArgs::apply`]
//! first thing, before its loop and before it starts any thread (the settings are the
//! calling thread's; threads started later inherit them). What it could not obtain (no
//! privilege, an rlimit, a CPU outside its cpuset) is one warning line per setting, and it
//! runs on with what it got; with `required` it refuses to start instead. The plant and the
//! controller report what they obtained in their stats samples ([`stats_base`],
//! [`RtObtained::write_stats`]), so that the monitor can put it in `report.json`.
//!
//! Loops should size their buffers before their first tick: with locked memory, heap pages
//! are faulted and locked when allocated, so a buffer that grows in the loop pays for it
//! there.

pub mod apply;
pub mod args;
pub mod pre_exec;
pub mod settings;

pub use apply::{
    MEMLOCK_HEADROOM_KIB, PREFAULT_STACK_KIB, RtObtained, allowed_cpus, apply, host_cpus,
    prefault_stack,
};
pub use args::{RtArgs, RtFlag, obtained, parse_rt_flag, stats_base};
pub use pre_exec::{LOCK_MEMORY_ENV, PreExec};
pub use settings::{
    CpuCheck, PRIORITY_MAX, PRIORITY_MIN, RtError, RtLayer, RtPolicy, RtSettings, RtSource,
    RtTable, TIMER_SLACK_MAX_NS, resolve_layers,
};

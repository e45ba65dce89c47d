"""Real-time settings of the controller process (``common/src/rt/``): the flags ``hil run``
passes (``--rt fifo:50 | rr:10 | other``, ``--cpus 0,1``, ``--lock-memory``,
``--timer-slack-ns N``, ``--rt-required``), applied to the calling thread in the Rust order
(CPU affinity, memory lock, scheduling policy, timer slack), plus the memory lock that
``hil run`` asks of a launch file's ``command`` with ``HIL_RT_LOCK_MEMORY=1``, and what the
process really runs with, read back from the kernel for the ``rt_*``
fields of its :class:`~hil.samples.Stats`.

What cannot be obtained is one warning line per setting and the process runs on with what
it got; with ``--rt-required`` it refuses to start (exit code 2). The memory lock is
``mlockall(MCL_CURRENT | MCL_FUTURE)``; unlike the Rust process, the stack is not
pre-faulted (a Python frame's stack use is not under the program's control).
"""

from __future__ import annotations

import argparse
import ctypes
import errno
import os
import resource
from dataclasses import dataclass, field

from .errors import ArgumentError
from .samples import Stats, StatsPolicy

PR_SET_TIMERSLACK = 29
PR_GET_TIMERSLACK = 30
MCL_CURRENT = 1
MCL_FUTURE = 2
PRIORITY_MIN = 1
PRIORITY_MAX = 99
TIMER_SLACK_MAX_NS = 1_000_000_000
MEMLOCK_HEADROOM_KIB = 64 * 1024
"""Without CAP_IPC_LOCK, RLIMIT_MEMLOCK must exceed the current mappings by this, KiB."""
LOCK_MEMORY_ENV = "HIL_RT_LOCK_MEMORY"
"""Set to ``1`` by ``hil run`` for a ``command`` process whose settings lock memory:
``mlockall`` does not survive ``exec``, so the process locks itself."""
CAP_IPC_LOCK = 14
CAP_SYS_NICE = 23

_POLICIES = {"other": os.SCHED_OTHER, "fifo": os.SCHED_FIFO, "rr": os.SCHED_RR}

_libc = ctypes.CDLL(None, use_errno=True)
_libc.prctl.restype = ctypes.c_int
_libc.prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
_libc.mlockall.restype = ctypes.c_int
_libc.mlockall.argtypes = [ctypes.c_int]


@dataclass(frozen=True)
class RtSettings:
    """What the flags ask: policy (``other``, ``fifo``, ``rr``; ``None``: keep the one the
    process started with) and priority (1..99, real-time policies only), CPUs, memory lock,
    timer slack (ns), and whether every one is required. What is not asked is left as the
    process found it."""

    policy: str | None = None
    priority: int | None = None
    cpus: tuple[int, ...] | None = None
    lock_memory: bool = False
    timer_slack_ns: int | None = None
    required: bool = False


@dataclass
class RtObtained:
    """What the process runs with: policy and priority, the CPUs it may run on, whether its
    memory is locked (VmLck > 0), its timer slack (ns; 0 under a real-time policy)."""

    policy: str
    priority: int
    cpus: list[int]
    memory_locked: bool
    timer_slack_ns: int
    warnings: list[str] = field(default_factory=list)

    @staticmethod
    def current() -> RtObtained:
        """Read from the kernel: ``sched_getscheduler``/``sched_getparam``,
        ``sched_getaffinity``, VmLck in /proc/self/status, PR_GET_TIMERSLACK."""
        policy, priority = current_policy()
        return RtObtained(
            policy=policy,
            priority=priority,
            cpus=sorted(os.sched_getaffinity(0)),
            memory_locked=(proc_status_kib("VmLck") or 0) > 0,
            timer_slack_ns=current_timer_slack_ns(),
        )

    def write_stats(self, s: Stats) -> None:
        """Fill the ``rt_*`` fields of a stats sample (CPUs from 64 on are not carried)."""
        s.rt_policy = {"other": StatsPolicy.OTHER, "fifo": StatsPolicy.FIFO, "rr": StatsPolicy.RR}[self.policy]
        s.rt_priority = self.priority
        mask = 0
        for c in self.cpus:
            if c < 64:
                mask |= 1 << c
        s.rt_cpus_mask = mask
        s.rt_memory_locked = 1 if self.memory_locked else 0
        s.rt_timer_slack_ns = self.timer_slack_ns

    def __str__(self) -> str:
        """``fifo:10, cpus 0-1, memory locked, timer slack 0 ns``, as the Rust line."""
        return (
            f"{policy_text(self.policy, self.priority)}, cpus {cpu_ranges(self.cpus)}, "
            f"memory {'locked' if self.memory_locked else 'not locked'}, "
            f"timer slack {self.timer_slack_ns} ns"
        )


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the five real-time flags to a parser (their values are checked by :func:`settings`)."""
    p.add_argument("--rt", metavar="POLICY[:PRIORITY]", help="fifo:N, rr:N (N = 1..99) or other")
    p.add_argument("--cpus", metavar="CPU,..", help="run on these CPUs only (comma-separated)")
    p.add_argument("--lock-memory", action="store_true", help="lock all memory (mlockall)")
    p.add_argument("--timer-slack-ns", metavar="NS", help="timer slack, ns (1..=1000000000)")
    p.add_argument("--rt-required", action="store_true", help="refuse to start without them")


def settings(ns: argparse.Namespace) -> RtSettings:
    """The settings the parsed flags give; :class:`ArgumentError` names a refused value."""
    policy, priority = None, None
    if ns.rt is not None:
        name, _, prio = ns.rt.partition(":")
        if name not in _POLICIES:
            raise ArgumentError(f"--rt {ns.rt}: `{name}`: unknown policy (e.g. fifo:50, rr:10, other)")
        policy = name
        if name == "other":
            if prio:
                raise ArgumentError(f"--rt {ns.rt}: policy other takes no priority (fifo and rr take 1..=99)")
        else:
            if not prio:
                raise ArgumentError(f"--rt {ns.rt}: policy {name} needs a priority, e.g. {name}:50")
            try:
                priority = int(prio.strip())
            except ValueError:
                raise ArgumentError(f"--rt {ns.rt}: priority `{prio}` is not a number") from None
            if not PRIORITY_MIN <= priority <= PRIORITY_MAX:
                raise ArgumentError(f"--rt {ns.rt}: a real-time priority is {PRIORITY_MIN}..={PRIORITY_MAX}")
    cpus = None
    if ns.cpus is not None:
        try:
            cpus = tuple(int(c) for c in ns.cpus.split(","))
        except ValueError:
            raise ArgumentError(f"--cpus {ns.cpus}: invalid value (comma-separated CPU numbers)") from None
        host = os.cpu_count() or 1
        bad = [c for c in cpus if c < 0 or c >= host]
        if bad:
            raise ArgumentError(f"`--cpus` = {list(cpus)}: CPU {bad[0]} does not exist (this host has CPUs 0-{host - 1})")
    slack = None
    if ns.timer_slack_ns is not None:
        try:
            slack = int(ns.timer_slack_ns.strip())
        except ValueError:
            raise ArgumentError(f"--timer-slack-ns {ns.timer_slack_ns}: not a number of ns") from None
        if not 1 <= slack <= TIMER_SLACK_MAX_NS:
            raise ArgumentError(f"--timer-slack-ns {slack}: the timer slack is 1..={TIMER_SLACK_MAX_NS} ns")
    lock = bool(ns.lock_memory) or os.environ.get(LOCK_MEMORY_ENV) == "1"
    return RtSettings(policy, priority, cpus, lock, slack, bool(ns.rt_required))


def apply(s: RtSettings) -> RtObtained:
    """Apply ``s`` to the calling thread in the Rust order; the result carries one warning
    per setting not obtained. :class:`ArgumentError` when ``s.required`` and one was not.

    Only what ``s`` asks is changed: a launch file's ``command`` has ``hil run`` apply the
    controller's settings between fork and exec (policy, CPUs, a timer slack of 1 ns under
    ``other`` unless set), which the process must not undo."""
    short: list[tuple[str, str, str, str]] = []  # (setting, asked, why, instead)
    if s.cpus is not None:
        before = sorted(os.sched_getaffinity(0))
        try:
            os.sched_setaffinity(0, s.cpus)
            now = sorted(os.sched_getaffinity(0))
            if now != sorted(s.cpus):
                missing = [c for c in s.cpus if c not in now]
                short.append(("rt.cpus", cpu_list(s.cpus), f"CPU {cpu_list(missing)} not allowed by this process's cpuset", f"on CPUs {cpu_ranges(now)}"))
        except OSError as e:
            short.append(("rt.cpus", cpu_list(s.cpus), f"sched_setaffinity: {_errno_text(e)} (this process may run on CPUs {cpu_ranges(before)})", f"on CPUs {cpu_ranges(sorted(os.sched_getaffinity(0)))}"))
    if s.lock_memory:
        why = _lock_memory()
        if why is not None:
            short.append(("rt.lock_memory", "mlockall(MCL_CURRENT|MCL_FUTURE)", why, "with its memory not locked"))
    if s.policy is not None and (s.policy != "other" or current_policy()[0] != "other"):
        prio = s.priority or 0
        try:
            os.sched_setscheduler(0, _POLICIES[s.policy], os.sched_param(prio))
        except OSError as e:
            soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
            if 1 <= soft < prio:
                try:
                    os.sched_setscheduler(0, _POLICIES[s.policy], os.sched_param(soft))
                except OSError:
                    pass
            caps = "CAP_SYS_NICE held" if has_capability(CAP_SYS_NICE) else "no CAP_SYS_NICE"
            pol, got = current_policy()
            limit = "unlimited" if soft == resource.RLIM_INFINITY else str(soft)
            short.append(("rt.policy", policy_text(s.policy, prio), f"sched_setscheduler: {_errno_text(e)} (RLIMIT_RTPRIO = {limit}, {caps})", f"with {policy_text(pol, got)}"))
    policy, _ = current_policy()
    slack = s.timer_slack_ns
    if slack is not None:
        r = _libc.prctl(PR_SET_TIMERSLACK, slack, 0, 0, 0)
        err = ctypes.get_errno() if r != 0 else 0
        got = current_timer_slack_ns()
        if s.timer_slack_ns is not None and policy == "other" and (r != 0 or got != slack):
            why = f"prctl(PR_SET_TIMERSLACK): {os.strerror(err)}" if r != 0 else "the kernel kept another value"
            short.append(("rt.timer_slack_ns", f"{slack} ns", why, f"with {got} ns"))
    if s.required and short:
        raise ArgumentError(
            "real-time settings not obtained (--rt-required): "
            + "; ".join(f"{a}: asked {b}; {c} (it would run {d})" for a, b, c, d in short)
        )
    o = RtObtained.current()
    o.warnings = [f"{a}: asked {b}; {c}; runs {d} instead" for a, b, c, d in short]
    return o


def current_policy() -> tuple[str, int]:
    """The calling thread's policy (``other`` for every non-real-time one) and priority."""
    p = os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0x40000000)
    name = "fifo" if p == os.SCHED_FIFO else "rr" if p == os.SCHED_RR else "other"
    try:
        prio = os.sched_getparam(0).sched_priority
    except OSError:
        prio = 0
    return name, max(0, min(prio, 255))


def current_timer_slack_ns() -> int:
    """PR_GET_TIMERSLACK, ns (0 if the call fails)."""
    r = _libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)
    return r if r > 0 else 0


def proc_status_kib(key: str) -> int | None:
    """A ``kB`` field of /proc/self/status (``VmSize``, ``VmLck``)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


def has_capability(cap: int) -> bool:
    """Whether the effective capability set (CapEff of /proc/self/status) holds ``cap``."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("CapEff:"):
                    return bool(int(line.split()[1], 16) >> cap & 1)
    except (OSError, ValueError, IndexError):
        return False
    return False


def _lock_memory() -> str | None:
    soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    if not has_capability(CAP_IPC_LOCK) and soft != resource.RLIM_INFINITY:
        mapped = proc_status_kib("VmSize") or 0
        if soft // 1024 < mapped + MEMLOCK_HEADROOM_KIB:
            return (
                f"RLIMIT_MEMLOCK = {soft // 1024} KiB is too small (this process maps {mapped} KiB "
                f"and would need {MEMLOCK_HEADROOM_KIB} KiB more for its later mappings), no CAP_IPC_LOCK"
            )
    if _libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        return f"mlockall: {os.strerror(ctypes.get_errno())}"
    return None


def _errno_text(e: OSError) -> str:
    name = errno.errorcode.get(e.errno or 0)
    return f"{name} ({e.strerror})" if name else str(e)


def policy_text(policy: str, priority: int) -> str:
    """``fifo:50``, ``rr:10`` or ``other``."""
    return policy if policy == "other" else f"{policy}:{priority}"


def cpu_list(cpus: tuple[int, ...] | list[int]) -> str:
    """``0,1,3`` (as ``--cpus`` takes it)."""
    return ",".join(str(c) for c in cpus)


def cpu_ranges(cpus: list[int]) -> str:
    """``0-3,6``: a compact CPU list for messages."""
    v = sorted(set(cpus))
    parts: list[str] = []
    i = 0
    while i < len(v):
        j = i
        while j + 1 < len(v) and v[j + 1] == v[j] + 1:
            j += 1
        parts.append(str(v[i]) if i == j else f"{v[i]}-{v[j]}")
        i = j + 1
    return ",".join(parts)

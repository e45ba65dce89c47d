//! Real-time settings end to end: `hil run` with the real binaries passes `--rt` (and the
//! launch file's `[rt]` tables) to the processes, each applies them and `report.json` says
//! what every process obtained; without the privilege a process warns and runs as `other`,
//! or refuses to start with `--rt-required`; a bad value is refused before anything starts.
//!
//! The machine (and CI) runs as root, which may set real-time priorities through
//! CAP_SYS_NICE whatever RLIMIT_RTPRIO says. The unprivileged runs drop that capability
//! (bounding and inheritable sets, so that no exec gets it back) and set RLIMIT_RTPRIO = 0
//! in the child before it executes `hil` (system calls in `pre_exec`: no tool needed).
//!
//! The runs are short and scaled (1 ms period), one stack at a time, and nothing here
//! asserts on timing. Not lockstep: there plant and controller run flat out, and at a
//! real-time priority two such stacks side by side keep both CPUs of a small machine busy,
//! so that the monitor (normal priority) may not even attach before the run is over.
//!
//! Binaries: as in `live_stack.rs`, from the target directory of this test executable
//! (`cargo test --workspace` builds them).

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard};

use hil_common::transport::alive_nodes;
use hil_tests::{StackDir, bin, workspace};
use serde_json::Value;

/// One stack at a time (see the module doc).
static ONE_STACK: Mutex<()> = Mutex::new(());

fn one_stack() -> MutexGuard<'static, ()> {
    ONE_STACK.lock().unwrap_or_else(|e| e.into_inner())
}

/// The time flags of every run: 300 times real time, 1 ms per tick.
const SCALED: [&str; 2] = ["--time-scale", "300"];

/// fig4 with `samples` ticks, written into the test's directory.
fn scenario(case: &StackDir, samples: u64) -> PathBuf {
    let main = workspace().join("scenarios/fig4.toml");
    let src = if main.is_file() {
        main
    } else {
        workspace().join("tests/data/fig4.toml")
    };
    let mut text = format!("samples = {samples}\n");
    for line in std::fs::read_to_string(src).unwrap().lines() {
        if !line.trim_start().starts_with("samples") {
            text.push_str(line);
            text.push('\n');
        }
    }
    let p = case.dir.join("short.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// How a child is started.
#[derive(Clone, Copy, PartialEq)]
enum Privilege {
    /// As this test runs (root: CAP_SYS_NICE).
    AsIs,
    /// Without CAP_SYS_NICE and with RLIMIT_RTPRIO = 0.
    NoRealtime,
}

/// CAP_SYS_NICE (linux/capability.h).
const CAP_SYS_NICE: u32 = 23;
/// _LINUX_CAPABILITY_VERSION_3.
const CAP_VERSION_3: u32 = 0x2008_0522;

#[repr(C)]
struct CapHeader {
    version: u32,
    pid: libc::c_int,
}

#[repr(C)]
#[derive(Clone, Copy)]
struct CapData {
    effective: u32,
    permitted: u32,
    inheritable: u32,
}

/// In the forked child, before exec: RLIMIT_RTPRIO = 0 and CAP_SYS_NICE gone from the
/// bounding, inheritable and ambient sets (root regains after exec exactly the bounding and
/// inheritable sets). Only system calls: async-signal-safe.
fn drop_realtime_privilege() -> std::io::Result<()> {
    let last = || Err(std::io::Error::last_os_error());
    let zero = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: `zero` is a valid rlimit that outlives the call.
    if unsafe { libc::setrlimit(libc::RLIMIT_RTPRIO, &zero) } != 0 {
        return last();
    }
    // SAFETY: PR_CAPBSET_DROP takes the capability number; the rest is unused.
    if unsafe {
        libc::prctl(
            libc::PR_CAPBSET_DROP,
            CAP_SYS_NICE as libc::c_ulong,
            0,
            0,
            0,
        )
    } != 0
    {
        return last();
    }
    let mut header = CapHeader {
        version: CAP_VERSION_3,
        pid: 0,
    };
    let mut data = [CapData {
        effective: 0,
        permitted: 0,
        inheritable: 0,
    }; 2];
    // SAFETY: capget writes two CapData (version 3) into `data`, which we own.
    if unsafe { libc::syscall(libc::SYS_capget, &mut header, data.as_mut_ptr()) } != 0 {
        return last();
    }
    data[0].inheritable &= !(1 << CAP_SYS_NICE);
    // SAFETY: capset reads the header and two CapData that we own.
    if unsafe { libc::syscall(libc::SYS_capset, &mut header, data.as_ptr()) } != 0 {
        return last();
    }
    // SAFETY: PR_CAP_AMBIENT_CLEAR_ALL takes no further argument.
    if unsafe {
        libc::prctl(
            libc::PR_CAP_AMBIENT,
            libc::PR_CAP_AMBIENT_CLEAR_ALL as libc::c_ulong,
            0,
            0,
            0,
        )
    } != 0
    {
        return last();
    }
    Ok(())
}

fn command(program: &Path, args: &[&str], privilege: Privilege) -> Command {
    let mut cmd = Command::new(program);
    cmd.args(args);
    if privilege == Privilege::NoRealtime {
        // SAFETY: the closure makes system calls only (no allocation, no lock).
        unsafe { cmd.pre_exec(drop_realtime_privilege) };
    }
    cmd
}

fn hil_run(case: &StackDir, extra: &[&str], privilege: Privilege) -> (Output, PathBuf) {
    let sc = scenario(case, 300);
    let out = case.dir.join("run");
    let mut args = vec![
        "run",
        sc.to_str().unwrap(),
        SCALED[0],
        SCALED[1],
        "--stack",
        case.stack(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let _one = one_stack();
    let output = command(&bin("hil"), &args, privilege)
        .output()
        .expect("hil runs");
    assert!(
        alive_nodes(&case.names)
            .unwrap()
            .iter()
            .all(|n| !n.is_loop()),
        "a process of the stack is still alive"
    );
    (output, out)
}

fn text(out: &Output) -> String {
    format!(
        "status {}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn report(dir: &Path) -> Value {
    let p = dir.join("report.json");
    let t = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap()
}

fn log(dir: &Path, process: &str) -> String {
    std::fs::read_to_string(dir.join(format!("{process}.log"))).unwrap_or_default()
}

/// `processes.<name>.rt` of the report.
fn rt_of(r: &Value, process: &str) -> Value {
    let rt = r["processes"][process]["rt"].clone();
    assert!(rt.is_object(), "processes.{process}.rt missing: {r}");
    rt
}

fn assert_policy(r: &Value, dir: &Path, process: &str, policy: &str, priority: u64) {
    let rt = rt_of(r, process);
    assert_eq!(
        (rt["policy"].as_str(), rt["priority"].as_u64()),
        (Some(policy), Some(priority)),
        "processes.{process}.rt = {rt}; {process}.log (a real-time priority needs root with \
         CAP_SYS_NICE, or RLIMIT_RTPRIO >= the priority):\n{}",
        log(dir, process)
    );
}

#[test]
fn rt_fifo_reaches_every_loop_process_and_the_report() {
    let case = StackDir::new("rt", "fifo");
    let (out, dir) = hil_run(&case, &["--rt", "fifo:10"], Privilege::AsIs);
    assert!(out.status.success(), "{}", text(&out));
    let r = report(&dir);
    assert_eq!(r["processes"]["plant"]["totals"]["iterations"], 300);
    assert_policy(&r, &dir, "plant", "fifo", 10);
    assert_policy(&r, &dir, "controller", "fifo", 10);
    // The monitor (and hil run) keep the normal policy.
    assert_policy(&r, &dir, "monitor", "other", 0);
    for p in ["plant", "controller", "monitor"] {
        let rt = rt_of(&r, p);
        for key in ["cpus", "memory_locked", "timer_slack_ns"] {
            assert!(!rt[key].is_null(), "processes.{p}.rt.{key}: {rt}");
        }
        assert!(
            log(&dir, p).contains(&format!("hil-{p}: rt: ")),
            "{p}.log does not say what it obtained:\n{}",
            log(&dir, p)
        );
    }
    // Real-time threads have no timer slack.
    assert_eq!(rt_of(&r, "plant")["timer_slack_ns"], 0);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("## Real-time settings"), "{md}");
    assert!(md.contains("| plant | fifo:10 |"), "{md}");
    // run.toml holds the merged settings and runs again the same way.
    let run_toml = std::fs::read_to_string(dir.join("run.toml")).unwrap();
    assert!(run_toml.contains("policy = \"fifo\""), "{run_toml}");
}

#[test]
fn a_launch_files_rt_tables_reach_their_processes() {
    let case = StackDir::new("rt", "launch");
    let sc = scenario(&case, 300);
    let launch = case.dir.join("launch.toml");
    std::fs::write(
        &launch,
        format!(
            "stack = \"{}\"\nscenario = \"{}\"\n[time]\nmode = \"scaled\"\nscale = 300\n\
             [rt]\npolicy = \"fifo\"\npriority = 10\n\
             [[process]]\nname = \"plant\"\n[process.rt]\npriority = 12\n\
             [[process]]\nname = \"monitor\"\n[process.rt]\ntimer_slack_ns = 20000\n",
            case.stack(),
            sc.display()
        ),
    )
    .unwrap();
    let dir = case.dir.join("run");
    let out = {
        let _one = one_stack();
        Command::new(bin("hil"))
            .args([
                "run",
                launch.to_str().unwrap(),
                "--out",
                dir.to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    assert!(out.status.success(), "{}", text(&out));
    let r = report(&dir);
    assert_policy(&r, &dir, "plant", "fifo", 12);
    assert_policy(&r, &dir, "controller", "fifo", 10);
    assert_policy(&r, &dir, "monitor", "other", 0);
    assert_eq!(rt_of(&r, "monitor")["timer_slack_ns"], 20_000);
}

#[test]
fn without_the_privilege_a_process_warns_and_runs_as_other() {
    let case = StackDir::new("rt", "noprivilege");
    let (out, dir) = hil_run(&case, &["--rt", "fifo:10"], Privilege::NoRealtime);
    assert!(out.status.success(), "{}", text(&out));
    for p in ["plant", "controller"] {
        let l = log(&dir, p);
        let warnings: Vec<&str> = l.lines().filter(|w| w.contains("warning")).collect();
        assert_eq!(warnings.len(), 1, "one warning line in {p}.log:\n{l}");
        let w = warnings[0];
        for needle in [
            &format!("hil-{p}: warning: rt.policy: asked fifo:10;"),
            "sched_setscheduler: EPERM",
            "RLIMIT_RTPRIO = 0",
            "no CAP_SYS_NICE",
            "runs with other instead",
        ] {
            assert!(w.contains(needle), "`{needle}` missing from {p}.log: {w}");
        }
    }
    let r = report(&dir);
    assert_eq!(
        r["processes"]["plant"]["totals"]["iterations"], 300,
        "the loop ran anyway"
    );
    assert_policy(&r, &dir, "plant", "other", 0);
    assert_policy(&r, &dir, "controller", "other", 0);
    // Under other a loop process gets the 1 ns timer slack.
    assert_eq!(rt_of(&r, "plant")["timer_slack_ns"], 1);
}

#[test]
fn with_rt_required_a_process_without_the_privilege_refuses_to_start() {
    let case = StackDir::new("rt", "required");
    // The process itself: exit code 2, the setting named, before any shared memory exists.
    let sc = scenario(&case, 300);
    let out = command(
        &bin("hil-plant"),
        &[
            "--scenario",
            sc.to_str().unwrap(),
            "--stack",
            case.stack(),
            SCALED[0],
            SCALED[1],
            "--rt",
            "fifo:10",
            "--rt-required",
        ],
        Privilege::NoRealtime,
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    for needle in [
        "refusing to start (required = true)",
        "rt.policy: asked fifo:10",
        "RLIMIT_RTPRIO = 0",
    ] {
        assert!(err.contains(needle), "`{needle}` missing: {err}");
    }
    // Through hil run: the first loop process refuses, the run fails and says where to look.
    let (out, dir) = hil_run(
        &case,
        &["--rt", "fifo:10", "--rt-required"],
        Privilege::NoRealtime,
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("controller ended (exit 2) before it was ready"),
        "{}",
        text(&out)
    );
    assert!(
        log(&dir, "controller")
            .contains("refusing to start (required = true): rt.policy: asked fifo:10"),
        "{}",
        log(&dir, "controller")
    );
}

#[test]
fn a_bad_value_is_refused_before_any_process_starts() {
    let case = StackDir::new("rt", "badvalue");
    for (extra, needles) in [
        (
            &["--cpus", "4096"][..],
            &["`--cpus` = [4096]", "CPU 4096"][..],
        ),
        (&["--rt", "fifo:0"][..], &["fifo:0", "1..=99"][..]),
        (&["--rt", "fifo:100"][..], &["fifo:100", "1..=99"][..]),
        (&["--rt", "other:3"][..], &["takes no priority"][..]),
        (&["--rt", "deadline:3"][..], &["unknown policy"][..]),
    ] {
        let (out, dir) = hil_run(&case, extra, Privilege::AsIs);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {}", text(&out));
        let err = String::from_utf8_lossy(&out.stderr);
        for n in needles {
            assert!(err.contains(n), "{extra:?}: `{n}` missing: {err}");
        }
        assert!(!dir.exists(), "{extra:?}: a run directory was created");
    }
    let sc = scenario(&case, 300);
    let launch = case.dir.join("bad-launch.toml");
    std::fs::write(
        &launch,
        format!(
            "stack = \"{}\"\nscenario = \"{}\"\n[rt]\npolicy = \"fifo\"\npriority = 10\n\
             [[process]]\nname = \"plant\"\n[process.rt]\ncpus = [4096]\n",
            case.stack(),
            sc.display()
        ),
    )
    .unwrap();
    let out = Command::new(bin("hil"))
        .args(["run", launch.to_str().unwrap(), "--out"])
        .arg(case.dir.join("never"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad-launch.toml")
            && err.contains("`process.plant.rt.cpus`")
            && err.contains("4096"),
        "{err}"
    );
    assert!(!case.dir.join("never").exists());
}

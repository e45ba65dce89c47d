//! `hil replay RECORD --controller-under-test SCENARIO --out DIR`: a controller
//! regression-tested against recorded plant data, open loop (`hil_launch::open_loop`).
//!
//! Starts `hil-controller --scenario SCENARIO --stack S` (next to `hil`, its output in
//! `DIR/controller.log`), or the program given after `--` with those arguments appended
//! (a bare program on PATH, run in the current directory), waits for it to be ready, sends it the record's sensor samples one
//! at a time (lockstep, or paced with `--speed`) with the record's live setpoints at the
//! ticks they were used, and puts each answer next to the recorded command:
//!
//! - `DIR/commands.csv`: per sample k, y, the recorded and new y_r and u, u_diff;
//! - `DIR/comparison.json`: the summary (max |u_diff| and its k, RMS, how many and the first
//!   k beyond `--tolerance`), what was replayed, how the controller ended;
//! - `DIR/controller.toml`: the scenario the controller ran.
//!
//! Exit 0 when every compared command is within the tolerance, 1 when one is not (as
//! `diff`), 2 on bad input or a failure (a record that breaks, a controller that does not
//! answer).

use std::cell::RefCell;
use std::io::BufWriter;
use std::path::Path;
use std::process::ExitCode;
use std::rc::Rc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use hil_common::Scenario;
use hil_common::clock::MonotonicClock;
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::{Transport, alive_nodes, missing_services};
use hil_controller::{Controller, phi_params};
use hil_launch::open_loop::stack::StackController;
use hil_launch::open_loop::{Comparison, Replayed, SetpointSchedule, Summary, open_loop};
use hil_monitor::record_file::RecordFile;

use crate::supervise::child::{ChildProc, Foreign};

/// How long the controller may take to be ready.
const READY_TIMEOUT: Duration = Duration::from_secs(30);
/// How long it may take to end by itself after the record's `END_OF_RUN` sample.
const END_TIMEOUT: Duration = Duration::from_secs(5);

/// What `hil replay --controller-under-test` was asked.
#[derive(Debug)]
pub struct UnderTest<'a> {
    /// The record.
    pub file: &'a RecordFile,
    /// The controller's scenario.
    pub scenario: &'a Path,
    /// Where the comparison goes.
    pub out: &'a Path,
    /// Stack to run it on.
    pub stack: &'a str,
    /// `None`: lockstep; else × the recorded pace.
    pub speed: Option<f64>,
    /// |u_diff| above this is a difference.
    pub tolerance: f64,
    /// How long each answer may take.
    pub answer_timeout: Duration,
    /// Also wait for a monitor on the stack (it records the controller under test's run).
    pub wait_monitor: Option<f64>,
    /// The controller as a program of the user's (`python3 pid.py`); empty: hil-controller.
    pub command: &'a [String],
}

/// Run it; see the module docs.
pub fn run(t: &UnderTest) -> anyhow::Result<ExitCode> {
    let what = format!("--controller-under-test {}", t.scenario.display());
    let sc = Scenario::from_file(t.scenario).with_context(|| what.clone())?;
    // Refused here with the design's own words, rather than in the controller's log.
    Controller::from_scenario(&sc).with_context(|| format!("{what}: design"))?;
    let phi = phi_params(&sc);
    let law = format!(
        "{} (Ny = {}, λ = {})",
        sc.controller.law.as_str(),
        phi.ny,
        phi.lambda
    );
    let record = t.file.path().display().to_string();
    let schedule = SetpointSchedule::from_records(t.file.records()?)
        .with_context(|| format!("{record} (reading its setpoints)"))?;
    let names = StackNames::new(t.stack)?;
    let busy: Vec<String> = alive_nodes(&names)?
        .into_iter()
        .filter(|n| matches!(n.name.as_str(), "controller" | "plant"))
        .map(|n| format!("{} (pid {})", n.name, n.pid))
        .collect();
    if !busy.is_empty() {
        bail!(
            "stack `{}` already runs {}: the controller under test needs a stack of its own (give another --stack)",
            t.stack,
            busy.join(", ")
        );
    }
    let foreign = (!t.command.is_empty()).then(|| hil_common::launchfile::Binary::Command {
        argv: t.command.to_vec(),
        dir: std::path::PathBuf::from("."),
    });
    let program = match &foreign {
        Some(b) => {
            let p = b.resolve(Path::new("."));
            if !p.is_file() {
                bail!(
                    "the controller under test `{}`: program `{}` {}",
                    t.command.join(" "),
                    t.command[0],
                    if t.command[0].contains('/') {
                        "does not exist"
                    } else {
                        "is not on PATH"
                    }
                );
            }
            p
        }
        None => {
            let p = std::env::current_exe()
                .context("cannot locate the running hil executable")?
                .with_file_name("hil-controller");
            if !p.is_file() {
                bail!(
                    "the controller binary {} does not exist (it is looked up next to hil; build it: `cargo build --release --bins`)",
                    p.display()
                );
            }
            p
        }
    };
    std::fs::create_dir_all(t.out)
        .with_context(|| format!("--out {}: cannot create it", t.out.display()))?;
    let scenario_copy = t.out.join("controller.toml");
    std::fs::copy(t.scenario, &scenario_copy).with_context(|| {
        format!(
            "cannot copy {} into {}",
            t.scenario.display(),
            t.out.display()
        )
    })?;

    let transport = Transport::open(&names, "replay")?;
    let mut args: Vec<String> = foreign
        .as_ref()
        .map(|b| b.leading_args().to_vec())
        .unwrap_or_default();
    args.extend([
        "--scenario".into(),
        scenario_copy.display().to_string(),
        "--stack".into(),
        t.stack.into(),
    ]);
    let log = t.out.join("controller.log");
    let spawned = match &foreign {
        Some(b) => ChildProc::spawn_foreign(
            "controller",
            &program,
            &args,
            &log,
            Foreign {
                dir: std::path::PathBuf::from("."),
                rt: hil_common::rt::PreExec::new(&hil_common::rt::RtSettings::default(), true),
                shown: b.shown(Path::new(".")),
            },
        )?,
        None => ChildProc::spawn("controller", &program, &args, &log)?,
    };
    let child = Rc::new(RefCell::new(spawned));
    let result = (|| {
        let c = child.clone();
        let gone = Box::new(move || {
            let mut c = c.borrow_mut();
            match c.poll() {
                Ok(Some(_)) => Some(c.describe()),
                Ok(None) => None,
                Err(e) => Some(format!("{e:#}")),
            }
        });
        let mut cut = StackController::open(&transport, t.answer_timeout, gone)?;
        wait_ready(&names, "controller", READY_TIMEOUT, &child)?;
        if let Some(w) = t.wait_monitor {
            super::wait_for_monitor(&names, t.stack, w)?;
        }
        let csv_path = t.out.join("commands.csv");
        let csv = std::fs::File::create(&csv_path)
            .with_context(|| format!("cannot create {}", csv_path.display()))?;
        let mut cmp = Comparison::new(BufWriter::new(csv), t.tolerance)?;
        let t0 = Instant::now();
        let done = open_loop(
            t.file.records()?,
            &schedule,
            &mut cut,
            &MonotonicClock,
            t.speed,
            &mut cmp,
        )
        .with_context(|| record.clone())?;
        let secs = t0.elapsed().as_secs_f64();
        let summary = cmp.finish()?;
        anyhow::Ok((done, summary, secs, cut.stray_commands))
    })();
    let ended = stop(&child)?;
    drop(transport);
    let (done, summary, secs, stray) = result.with_context(|| {
        format!(
            "the controller under test: see {}",
            t.out.join("controller.log").display()
        )
    })?;
    let json = serde_json::json!({
        "record": record,
        "controller_scenario": t.scenario.display().to_string(),
        "law": law,
        "stack": t.stack,
        "pace": match t.speed {
            None => "lockstep".to_string(),
            Some(n) => format!("×{n} the recorded pace"),
        },
        "replayed": done,
        "setpoints_not_applied_in_record": schedule.unapplied,
        "setpoints_rebuilt_from_commands": schedule.rebuilt,
        "stray_commands": stray,
        "controller_ended": ended,
        "seconds": secs,
        "commands": summary,
    });
    let json_path = t.out.join("comparison.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("cannot write {}", json_path.display()))?;
    print_summary(t, &law, &done, &summary, secs);
    Ok(if summary.within_tolerance() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Wait until `role`'s readiness mark is up while its process runs.
fn wait_ready(
    names: &StackNames,
    role: &str,
    timeout: Duration,
    child: &Rc<RefCell<ChildProc>>,
) -> anyhow::Result<()> {
    let until = Instant::now() + timeout;
    let mark = [ServiceId::Ready(role.into())];
    while !missing_services(names, &mark)?.is_empty() {
        let mut c = child.borrow_mut();
        if c.poll()?.is_some() {
            bail!(
                "the controller under test, {}, ended ({}) before it was ready: {}",
                c.label(),
                c.describe(),
                c.output().tail().join(" | ")
            );
        }
        if Instant::now() >= until {
            bail!(
                "the controller under test was not ready after {} s",
                timeout.as_secs()
            );
        }
        drop(c);
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}

/// The controller ends by itself after an `END_OF_RUN` sample; otherwise (a record without
/// one, or a failure) it gets SIGTERM, then SIGKILL. Returns how it ended.
fn stop(child: &Rc<RefCell<ChildProc>>) -> anyhow::Result<String> {
    let mut c = child.borrow_mut();
    let until = Instant::now() + END_TIMEOUT;
    while c.is_running()? && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(10));
    }
    if c.is_running()? {
        c.signal(libc::SIGTERM)?;
        let until = Instant::now() + END_TIMEOUT;
        while c.is_running()? && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(10));
        }
        c.kill()?;
    }
    Ok(c.describe())
}

fn print_summary(t: &UnderTest, law: &str, done: &Replayed, s: &Summary, secs: f64) {
    println!(
        "hil replay: {} sensor samples of {} answered by the controller of {} ({law}) on stack `{}`, {}, in {secs:.1} s",
        done.sensor_samples,
        t.file.path().display(),
        t.scenario.display(),
        t.stack,
        match t.speed {
            None => "lockstep".to_string(),
            Some(n) => format!("×{n}"),
        },
    );
    let beyond = match s.first_k_beyond_tolerance {
        None => format!("none beyond the tolerance {}", s.tolerance),
        Some(k) => format!(
            "{} beyond the tolerance {}, the first at k = {k}",
            s.beyond_tolerance, s.tolerance
        ),
    };
    let at = s
        .max_abs_u_diff_k
        .map_or(String::new(), |k| format!(" at k = {k}"));
    println!(
        "commands: {} compared, {} identical; max |u_new − u_recorded| = {}{at}, RMS {}; {beyond}",
        s.compared,
        s.identical,
        du(s.max_abs_u_diff),
        du(s.rms_u_diff)
    );
    let mut notes = Vec::new();
    if s.y_r_differs > 0 {
        notes.push(format!(
            "y_r differs at {} samples from k = {} on",
            s.y_r_differs,
            s.first_k_y_r_differs.unwrap_or_default()
        ));
    }
    if done.sensor_gaps > 0 {
        notes.push(format!(
            "{} sensor samples missing from the record (the controller's memory differs after each gap)",
            done.sensor_gaps
        ));
    }
    if s.no_recorded_command > 0 {
        notes.push(format!(
            "{} samples without a recorded command",
            s.no_recorded_command
        ));
    }
    if s.not_replayed > 0 {
        notes.push(format!(
            "{} recorded commands without their sensor sample",
            s.not_replayed
        ));
    }
    if s.non_finite > 0 {
        notes.push(format!("{} with NaN on one side", s.non_finite));
    }
    if !notes.is_empty() {
        println!("note: {}", notes.join("; "));
    }
    println!(
        "written: {}, {}",
        t.out.join("commands.csv").display(),
        t.out.join("comparison.json").display()
    );
}

/// A difference of u for the summary: `0` exactly, else 4 significant digits.
fn du(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v:.3e}")
    }
}

//! Every path of the supervisor's decisions, driven on a manual clock with scripted
//! processes: no process is started and no time passes.

use std::convert::Infallible;

use hil_common::clock::{Clock, ManualClock, NS_PER_S};
use hil_common::launchfile::{RestartPolicy, Role};

use super::ready::{ReadyEnd, ReadyEvent, wait_ready};
use super::stop::{Stoppable, stop_within};
use super::supervision::{
    Action, ChildState, Notice, Observation, StackEdge, Supervisor, Timing, Verdict, supervise,
};

const MS: u64 = 1_000_000;
const S: u64 = NS_PER_S;
/// Where every test's clock starts (not 0, so that times are not taken as durations).
const T0: u64 = 1_000 * S;

fn timing() -> Timing {
    Timing {
        poll_ns: 50 * MS,
        idle_ns: 50 * MS,
        finish_grace_ns: 30 * S,
        bridge_max_restarts: 3,
        bridge_backoff_s: 0.25,
    }
}

const FAILED: ChildState = ChildState::Failed { lost_output: None };

fn restart(max: u32, backoff_s: f64) -> RestartPolicy {
    RestartPolicy {
        on_failure: true,
        max_restarts: max,
        backoff_s,
    }
}

/// One life of a scripted process: it ends `after_ns` after its start (never: `None`).
#[derive(Debug, Clone, Copy)]
struct Life {
    after_ns: Option<u64>,
    end: ChildState,
}

fn lives_forever() -> Life {
    Life {
        after_ns: None,
        end: ChildState::Running,
    }
}

fn ends(after_ns: u64, end: ChildState) -> Life {
    Life {
        after_ns: Some(after_ns),
        end,
    }
}

/// A scripted process: its lives, one per start.
#[derive(Debug, Clone)]
struct Script {
    lives: Vec<Life>,
    life: usize,
    started_ns: u64,
}

impl Script {
    fn new(lives: Vec<Life>) -> Self {
        Self {
            lives,
            life: 0,
            started_ns: T0,
        }
    }
    fn state(&self, now_ns: u64) -> ChildState {
        let l = self.lives[self.life.min(self.lives.len() - 1)];
        match l.after_ns {
            Some(d) if now_ns >= self.started_ns + d => l.end,
            _ => ChildState::Running,
        }
    }
    fn restart(&mut self, now_ns: u64) {
        self.life += 1;
        self.started_ns = now_ns;
    }
    /// When its current life ends, if that is after `now_ns` (SIGCHLD then).
    fn ends_after(&self, now_ns: u64) -> Option<u64> {
        let l = self.lives[self.life.min(self.lives.len() - 1)];
        l.after_ns
            .map(|d| self.started_ns + d)
            .filter(|&t| t > now_ns)
    }
}

/// The stack's edge over scripted processes: the time of every action is recorded.
struct FakeStack {
    clock: ManualClock,
    children: Vec<Script>,
    bridge: Option<Script>,
    /// Intervals [from, to) in which the remote marks are missing (`None`: nothing remote).
    remote_gone: Option<Vec<(u64, u64)>>,
    signal_at_ns: Option<u64>,
    /// Stall the supervisor's next sleep by this much once this time is reached.
    stall: Option<(u64, u64)>,
    acted: Vec<(u64, Action)>,
    /// Its waits end when a process ends (as the live edge's SIGCHLD pipe does).
    wakes_on_exit: bool,
    /// How many rounds it was observed in.
    rounds: usize,
}

impl FakeStack {
    fn new(clock: &ManualClock, children: Vec<Script>) -> Self {
        Self {
            clock: clock.clone(),
            children,
            bridge: None,
            remote_gone: None,
            signal_at_ns: None,
            stall: None,
            acted: Vec::new(),
            wakes_on_exit: false,
            rounds: 0,
        }
    }
    fn at(&self, action: &Action) -> Vec<u64> {
        self.acted
            .iter()
            .filter(|(_, a)| a == action)
            .map(|(t, _)| *t)
            .collect()
    }
    fn notices(&self) -> Vec<Notice> {
        self.acted
            .iter()
            .filter_map(|(_, a)| match a {
                Action::Say(n) => Some(*n),
                _ => None,
            })
            .collect()
    }
}

impl StackEdge for FakeStack {
    type Error = Infallible;
    fn observe(&mut self) -> Result<Observation, Infallible> {
        self.rounds += 1;
        let now = self.clock.now_ns();
        if let Some((from, stall)) = self.stall
            && now >= from
        {
            self.clock.stall_next_sleep(stall);
            self.stall = None;
        }
        Ok(Observation {
            signal: self.signal_at_ns.is_some_and(|t| now >= t),
            bridge_ended: self
                .bridge
                .as_ref()
                .map(|b| b.state(now) != ChildState::Running),
            remote_present: self
                .remote_gone
                .as_ref()
                .map(|gaps| !gaps.iter().any(|&(a, b)| now >= a && now < b)),
            children: self.children.iter().map(|c| c.state(now)).collect(),
        })
    }
    fn act(&mut self, action: &Action) -> Result<(), Infallible> {
        let now = self.clock.now_ns();
        match action {
            Action::Restart(i) => self.children[*i].restart(now),
            Action::RestartBridge => self.bridge.as_mut().unwrap().restart(now),
            _ => {}
        }
        self.acted.push((now, action.clone()));
        Ok(())
    }
    fn wait_until<C: Clock>(&mut self, clock: &C, until_ns: u64) -> Result<(), Infallible> {
        let now = clock.now_ns();
        let exit = self
            .wakes_on_exit
            .then(|| self.children.iter().filter_map(|c| c.ends_after(now)).min())
            .flatten();
        clock.sleep_until_ns(exit.map_or(until_ns, |t| t.min(until_ns)));
        Ok(())
    }
}

/// Monitor, controller and plant with these restart policies.
fn stack_of(policies: [RestartPolicy; 3], bridge: bool) -> Supervisor {
    let roles = [Role::Monitor, Role::Controller, Role::Plant];
    let children: Vec<(Role, RestartPolicy)> = roles.into_iter().zip(policies).collect();
    Supervisor::new(timing(), &children, bridge)
}

fn never() -> RestartPolicy {
    RestartPolicy::NEVER
}

fn run(machine: &mut Supervisor, stack: &mut FakeStack) -> (Verdict, u64) {
    let clock = stack.clock.clone();
    let v = supervise(machine, stack, &clock).unwrap();
    (v, stack.clock.now_ns())
}

// ---------------------------------------------------------------------------------------
// Start-up.

#[test]
fn a_child_that_exits_before_it_is_ready_fails_the_start() {
    let clock = ManualClock::new(T0);
    let c = clock.clone();
    let end = wait_ready(&clock, 10 * S, 5 * MS, || {
        Ok::<_, Infallible>(if c.now_ns() >= T0 + 22 * MS {
            ReadyEvent::Ended { success: false }
        } else {
            ReadyEvent::Running {
                missing: vec!["rig/sensor".into()],
            }
        })
    })
    .unwrap();
    assert_eq!(end, ReadyEnd::EndedEarly);
    assert_eq!(
        clock.now_ns(),
        T0 + 25 * MS,
        "seen at the first look after it ended"
    );
}

#[test]
fn a_child_is_ready_once_its_services_exist() {
    let clock = ManualClock::new(T0);
    let c = clock.clone();
    let mut looks = 0;
    let end = wait_ready(&clock, 10 * S, 5 * MS, || {
        looks += 1;
        let missing = if c.now_ns() >= T0 + 12 * MS {
            vec![]
        } else {
            vec!["rig/sensor".into()]
        };
        Ok::<_, Infallible>(ReadyEvent::Running { missing })
    })
    .unwrap();
    assert_eq!(end, ReadyEnd::Ready);
    assert_eq!((clock.now_ns(), looks), (T0 + 15 * MS, 4));
}

#[test]
fn sigint_during_start_up_ends_the_wait() {
    let clock = ManualClock::new(T0);
    let c = clock.clone();
    let end = wait_ready(&clock, 10 * S, 5 * MS, || {
        Ok::<_, Infallible>(if c.now_ns() >= T0 + 30 * MS {
            ReadyEvent::Interrupted
        } else {
            ReadyEvent::Running {
                missing: vec!["rig/sensor".into()],
            }
        })
    })
    .unwrap();
    assert_eq!(end, ReadyEnd::Interrupted);
    assert_eq!(clock.now_ns(), T0 + 30 * MS);
}

#[test]
fn a_start_up_stall_is_tolerated_when_the_child_did_its_job() {
    // The launcher was descheduled longer than the timeout and the whole (short) run: the
    // child ended with exit 0, so it was ready.
    let clock = ManualClock::new(T0);
    clock.stall_next_sleep(20 * S);
    let c = clock.clone();
    let end = wait_ready(&clock, S, 5 * MS, || {
        Ok::<_, Infallible>(if c.now_ns() >= T0 + 2 * S {
            ReadyEvent::Ended { success: true }
        } else {
            ReadyEvent::Running {
                missing: vec!["rig/sensor".into()],
            }
        })
    })
    .unwrap();
    assert_eq!(end, ReadyEnd::Ready);
}

#[test]
fn a_start_up_stall_is_not_tolerated_while_services_are_missing() {
    let clock = ManualClock::new(T0);
    let missing = || {
        Ok::<_, Infallible>(ReadyEvent::Running {
            missing: vec!["rig/sensor".into(), "ready/plant".into()],
        })
    };
    assert_eq!(
        wait_ready(&clock, S, 5 * MS, missing).unwrap(),
        ReadyEnd::TimedOut {
            missing: vec!["rig/sensor".into(), "ready/plant".into()]
        }
    );
    assert_eq!(
        clock.now_ns(),
        T0 + S + 5 * MS,
        "more than the timeout passed"
    );
    // A stall past the timeout: given up at the first look after it.
    let clock = ManualClock::new(T0);
    clock.stall_next_sleep(5 * S);
    let end = wait_ready(&clock, S, 5 * MS, missing).unwrap();
    assert!(matches!(end, ReadyEnd::TimedOut { .. }));
    assert_eq!(clock.now_ns(), T0 + 5 * S + 5 * MS);
}

// ---------------------------------------------------------------------------------------
// The running stack.

#[test]
fn a_run_completes_when_every_process_exited() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![ends(5 * S + 10 * MS, ChildState::Succeeded)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
        ],
    );
    let mut m = stack_of([never(), restart(3, 0.5), never()], false);
    assert_eq!(
        run(&mut m, &mut stack),
        (Verdict::Completed, T0 + 5050 * MS)
    );
    assert!(stack.acted.is_empty());
}

#[test]
fn a_child_restarts_three_times_with_a_doubling_backoff_then_fails() {
    let clock = ManualClock::new(T0);
    let fails_after_1s = ends(S, FAILED);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![lives_forever()]),
            Script::new(vec![fails_after_1s; 4]),
            Script::new(vec![lives_forever()]),
        ],
    );
    let mut m = stack_of([never(), restart(3, 0.5), never()], false);
    let (v, t) = run(&mut m, &mut stack);
    // Fails at 1 s, restarted at 1.5; fails at 2.5, restarted at 3.5; fails at 4.5,
    // restarted at 6.5; fails at 7.5: no restart left.
    assert_eq!(
        v,
        Verdict::ChildFailed {
            index: 1,
            restarts: 3
        }
    );
    assert_eq!(t, T0 + 7500 * MS);
    assert_eq!(
        stack.at(&Action::Restart(1)),
        vec![T0 + 1500 * MS, T0 + 3500 * MS, T0 + 6500 * MS]
    );
    let waits: Vec<(u32, u32, f64)> = stack
        .notices()
        .iter()
        .map(|n| match *n {
            Notice::Restarting {
                index: 1,
                attempt,
                of,
                wait_s,
            } => (attempt, of, wait_s),
            other => panic!("unexpected {other:?}"),
        })
        .collect();
    assert_eq!(waits, vec![(1, 3, 0.5), (2, 3, 1.0), (3, 3, 2.0)]);
}

/// A supervisor that waits [`Timing::idle_ns`] while nothing is pending.
fn idle_stack_of(policies: [RestartPolicy; 3]) -> Supervisor {
    let roles = [Role::Monitor, Role::Controller, Role::Plant];
    let children: Vec<(Role, RestartPolicy)> = roles.into_iter().zip(policies).collect();
    let timing = Timing {
        idle_ns: S,
        ..timing()
    };
    Supervisor::new(timing, &children, false)
}

#[test]
fn idle_rounds_see_exits_when_they_happen_and_restarts_when_they_are_due() {
    let clock = ManualClock::new(T0);
    let fails_after_1s = ends(S + 7 * MS, FAILED);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![lives_forever()]),
            Script::new(vec![fails_after_1s; 4]),
            Script::new(vec![lives_forever()]),
        ],
    );
    stack.wakes_on_exit = true;
    let mut m = idle_stack_of([never(), restart(3, 0.5), never()]);
    let (v, t) = run(&mut m, &mut stack);
    assert_eq!(
        v,
        Verdict::ChildFailed {
            index: 1,
            restarts: 3
        }
    );
    // Each failure seen the moment it happens (1.007 s into each life), each restart the
    // moment its backoff ends, not at the next idle round.
    assert_eq!(t, T0 + 7528 * MS);
    assert_eq!(
        stack.at(&Action::Restart(1)),
        vec![T0 + 1507 * MS, T0 + 3514 * MS, T0 + 6521 * MS]
    );
    // About one round a second, not one per 50 ms: 7.5 s of running in at most 7 idle rounds
    // between the eight that an exit or a due restart called.
    assert!(stack.rounds <= 16, "{} rounds", stack.rounds);
}

#[test]
fn idle_rounds_bound_how_late_an_unsignalled_exit_is_seen() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![ends(5 * S + 10 * MS, ChildState::Succeeded)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
        ],
    );
    let mut m = idle_stack_of([never(), restart(3, 0.5), never()]);
    // Seen at the idle round at 5 s; then the finish runs on the 50 ms poll.
    assert_eq!(
        run(&mut m, &mut stack),
        (Verdict::Completed, T0 + 5050 * MS)
    );
    assert_eq!(stack.rounds, 7, "0..5 s idle, then 5.05 s");
}

#[test]
fn a_child_without_restarts_fails_the_run_at_once() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![lives_forever()]),
            Script::new(vec![lives_forever()]),
            Script::new(vec![ends(2 * S, FAILED)]),
        ],
    );
    let mut m = stack_of([never(), restart(3, 0.5), never()], false);
    assert_eq!(
        run(&mut m, &mut stack),
        (
            Verdict::ChildFailed {
                index: 2,
                restarts: 0
            },
            T0 + 2 * S
        )
    );
}

#[test]
fn a_restart_pending_when_the_run_finishes_is_cancelled() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![lives_forever()]),
            Script::new(vec![ends(S, FAILED), lives_forever()]),
            Script::new(vec![ends(1200 * MS, ChildState::Succeeded)]),
        ],
    );
    let mut m = stack_of([never(), restart(3, 0.5), never()], false);
    let (v, t) = run(&mut m, &mut stack);
    assert_eq!(
        stack.notices()[1],
        Notice::RestartCancelled { index: 1 },
        "{:?}",
        stack.acted
    );
    assert!(stack.at(&Action::Restart(1)).is_empty());
    // The next round sees it failed with no restart to come.
    assert_eq!(
        (v, t),
        (
            Verdict::ChildFailed {
                index: 1,
                restarts: 0
            },
            T0 + 1250 * MS
        )
    );
}

#[test]
fn a_failed_monitor_leaves_the_loop_running_unobserved() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![ends(S, FAILED)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
        ],
    );
    let mut m = stack_of([never(), restart(3, 0.5), never()], false);
    assert_eq!(run(&mut m, &mut stack), (Verdict::Completed, T0 + 5 * S));
    assert_eq!(
        stack.notices(),
        vec![Notice::MonitorLost { index: 0 }],
        "said once"
    );
}

#[test]
fn a_monitor_that_lost_output_is_not_restarted() {
    let clock = ManualClock::new(T0);
    let lost = ChildState::Failed {
        lost_output: Some(hil_common::exit_code::OUT_OF_SPACE),
    };
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![ends(5 * S, lost)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
        ],
    );
    let mut m = stack_of([restart(1, 0.5), restart(3, 0.5), never()], false);
    assert_eq!(run(&mut m, &mut stack).0, Verdict::Completed);
    assert_eq!(
        stack.notices(),
        vec![Notice::MonitorLostOutput {
            index: 0,
            code: hil_common::exit_code::OUT_OF_SPACE
        }]
    );
}

#[test]
fn a_restarted_monitor_resumes_and_the_run_completes() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![ends(S, FAILED), ends(4 * S, ChildState::Succeeded)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
        ],
    );
    let mut m = stack_of([restart(1, 0.25), restart(3, 0.5), never()], false);
    assert_eq!(
        run(&mut m, &mut stack),
        (Verdict::Completed, T0 + 5250 * MS)
    );
    assert_eq!(stack.at(&Action::Restart(0)), vec![T0 + 1250 * MS]);
}

#[test]
fn the_monitor_missing_end_of_run_fails_the_run_after_the_finish_grace() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![lives_forever()]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
            Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
        ],
    );
    let mut m = stack_of([never(), restart(3, 0.5), never()], false);
    assert_eq!(
        run(&mut m, &mut stack),
        (
            Verdict::StillRunning { running: vec![0] },
            T0 + 35 * S + 50 * MS
        ),
        "the first round more than 30 s after the first exit"
    );
    // One that ends within the grace completes the run.
    let clock = ManualClock::new(T0);
    stack.clock = clock.clone();
    stack.children = vec![
        Script::new(vec![ends(34 * S, ChildState::Succeeded)]),
        Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
        Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
    ];
    let mut m = stack_of([never(), restart(3, 0.5), never()], false);
    assert_eq!(run(&mut m, &mut stack), (Verdict::Completed, T0 + 34 * S));
}

#[test]
fn a_supervisor_stall_is_tolerated_when_the_processes_ended_meanwhile() {
    // The launcher is descheduled for 40 s right after the plant finished: the monitor
    // exited meanwhile, so the run completed; one still running then is late.
    for (monitor_ends_after, verdict) in [
        (6 * S, Verdict::Completed),
        (60 * S, Verdict::StillRunning { running: vec![0] }),
    ] {
        let clock = ManualClock::new(T0);
        let mut stack = FakeStack::new(
            &clock,
            vec![
                Script::new(vec![ends(monitor_ends_after, ChildState::Succeeded)]),
                Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
                Script::new(vec![ends(5 * S, ChildState::Succeeded)]),
            ],
        );
        stack.stall = Some((T0 + 5 * S, 40 * S));
        let mut m = stack_of([never(), restart(3, 0.5), never()], false);
        assert_eq!(
            run(&mut m, &mut stack),
            (verdict, T0 + 45 * S + 50 * MS),
            "seen at the first round after the stall"
        );
    }
}

#[test]
fn the_loop_gone_on_the_other_hosts_ends_the_run_after_the_grace() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(&clock, vec![Script::new(vec![lives_forever()])]);
    stack.remote_gone = Some(vec![(T0 + 2 * S, u64::MAX)]);
    let mut m = Supervisor::new(timing(), &[(Role::Monitor, never())], false);
    assert_eq!(
        run(&mut m, &mut stack),
        (Verdict::RemoteGone, T0 + 32 * S + 50 * MS)
    );
}

#[test]
fn a_link_cut_shorter_than_the_grace_is_ridden_out() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![Script::new(vec![ends(60 * S, ChildState::Succeeded)])],
    );
    // Two cuts of 20 s: each alone is shorter than the grace.
    stack.remote_gone = Some(vec![(T0 + 2 * S, T0 + 22 * S), (T0 + 30 * S, T0 + 50 * S)]);
    let mut m = Supervisor::new(timing(), &[(Role::Monitor, never())], false);
    assert_eq!(run(&mut m, &mut stack), (Verdict::Completed, T0 + 60 * S));
}

#[test]
fn a_bridge_is_restarted_with_a_doubling_backoff_then_fails_the_run() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![lives_forever()]),
            Script::new(vec![lives_forever()]),
        ],
    );
    stack.bridge = Some(Script::new(vec![ends(S, FAILED); 4]));
    let mut m = Supervisor::new(
        timing(),
        &[(Role::Controller, never()), (Role::Plant, never())],
        true,
    );
    let (v, t) = run(&mut m, &mut stack);
    assert_eq!(v, Verdict::BridgeFailed { restarts: 3 });
    // Ends at 1, restarted at 1.25; ends at 2.25, restarted at 2.75; ends at 3.75,
    // restarted at 4.75; ends at 5.75 with no restart left.
    assert_eq!(
        stack.at(&Action::RestartBridge),
        vec![T0 + 1250 * MS, T0 + 2750 * MS, T0 + 4750 * MS]
    );
    assert_eq!(t, T0 + 5750 * MS);
    assert_eq!(
        stack.notices(),
        vec![
            Notice::BridgeRestarting {
                attempt: 1,
                wait_s: 0.25
            },
            Notice::BridgeRestarting {
                attempt: 2,
                wait_s: 0.5
            },
            Notice::BridgeRestarting {
                attempt: 3,
                wait_s: 1.0
            },
        ]
    );
}

#[test]
fn a_bridge_that_ends_while_the_run_finishes_is_not_restarted() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![lives_forever()]),
            Script::new(vec![ends(S, ChildState::Succeeded)]),
        ],
    );
    stack.bridge = Some(Script::new(vec![ends(2 * S, ChildState::Succeeded)]));
    let mut m = Supervisor::new(
        timing(),
        &[(Role::Controller, never()), (Role::Plant, never())],
        true,
    );
    assert_eq!(
        run(&mut m, &mut stack),
        (Verdict::BridgeFailed { restarts: 0 }, T0 + 2 * S)
    );
}

#[test]
fn sigint_during_the_run_ends_the_supervision_first() {
    let clock = ManualClock::new(T0);
    let mut stack = FakeStack::new(
        &clock,
        vec![
            Script::new(vec![lives_forever()]),
            Script::new(vec![ends(2 * S, FAILED)]),
        ],
    );
    stack.signal_at_ns = Some(T0 + 2 * S);
    let mut m = Supervisor::new(
        timing(),
        &[(Role::Monitor, never()), (Role::Controller, never())],
        false,
    );
    assert_eq!(run(&mut m, &mut stack), (Verdict::Interrupted, T0 + 2 * S));
}

// ---------------------------------------------------------------------------------------
// The stop.

/// A process that exits `exits_after_ns` after it got a signal (never: `None`).
struct Stopping {
    clock: ManualClock,
    exits_after_ns: Option<u64>,
    signalled: Option<(i32, u64)>,
}

impl Stoppable for Stopping {
    type Error = Infallible;
    fn signal(&mut self, signal: i32) -> Result<(), Infallible> {
        self.signalled = Some((signal, self.clock.now_ns()));
        Ok(())
    }
    fn is_running(&mut self) -> Result<bool, Infallible> {
        Ok(match (self.signalled, self.exits_after_ns) {
            (Some((_, t)), Some(d)) => self.clock.now_ns() < t + d,
            _ => true,
        })
    }
}

fn stopping(clock: &ManualClock, exits: &[Option<u64>]) -> Vec<Stopping> {
    exits
        .iter()
        .map(|&e| Stopping {
            clock: clock.clone(),
            exits_after_ns: e,
            signalled: None,
        })
        .collect()
}

#[test]
fn the_stop_forwards_sigint_then_kills_after_the_grace() {
    let clock = ManualClock::new(T0);
    let mut procs = stopping(&clock, &[Some(S), None, Some(2 * S)]);
    let late = stop_within(&clock, &mut procs, libc::SIGINT, 3 * S, 5 * MS).unwrap();
    assert_eq!(late, vec![1], "only the one that ignores SIGINT is killed");
    assert_eq!(clock.now_ns(), T0 + 3 * S, "and only after the whole grace");
    for p in &procs {
        assert_eq!(p.signalled, Some((libc::SIGINT, T0)));
    }
}

#[test]
fn the_stop_ends_as_soon_as_every_process_exited() {
    let clock = ManualClock::new(T0);
    let mut procs = stopping(&clock, &[Some(100 * MS), Some(12 * MS)]);
    let late = stop_within(&clock, &mut procs, libc::SIGTERM, 3 * S, 5 * MS).unwrap();
    assert!(late.is_empty());
    assert_eq!(clock.now_ns(), T0 + 100 * MS);
}

#[test]
fn a_round_says_how_long_to_wait_and_keeps_its_order() {
    // One round with a restart scheduled and another due: the notices come before the
    // restart, the wait is one poll interval from now.
    let mut m = stack_of([never(), restart(3, 0.5), restart(3, 0.0)], false);
    let obs = Observation {
        signal: false,
        bridge_ended: None,
        remote_present: None,
        children: vec![ChildState::Running, FAILED, FAILED],
    };
    let actions = m.round(&obs, T0);
    assert_eq!(
        actions,
        vec![
            Action::Say(Notice::Restarting {
                index: 1,
                attempt: 1,
                of: 3,
                wait_s: 0.5
            }),
            Action::Say(Notice::Restarting {
                index: 2,
                attempt: 1,
                of: 3,
                wait_s: 0.0
            }),
            Action::Restart(2),
            Action::Wait {
                until_ns: T0 + 50 * MS
            },
        ]
    );
}

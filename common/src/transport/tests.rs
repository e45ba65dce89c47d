//! Two or more transports of one stack, in one process or two.

use super::*;
use std::time::Duration;

use crate::clock::now_ns;

/// A stack name unique to this test process and test.
fn stack(test: &str) -> StackNames {
    StackNames::new(&format!("t{}_{test}", std::process::id())).unwrap()
}

fn sensor(k: u64, y: f64) -> SensorSample {
    SensorSample {
        k,
        y,
        t_pub_ns: now_ns(),
        ..Default::default()
    }
}

#[test]
fn samples_round_trip_and_wake_the_waiter() {
    let n = stack("roundtrip");
    {
        let plant = Transport::open(&n, "plant").unwrap();
        let ctl = Transport::open(&n, "controller").unwrap();
        let rx = ctl.sensor_receiver().unwrap();
        let mut tx = plant.sensor_sender().unwrap();
        let waiter = ctl.waiter().unwrap();
        let l = rx.listener().unwrap();
        // Nothing sent: the wait times out.
        assert_eq!(
            waiter.wait(&[l], Duration::from_millis(5)).unwrap(),
            Wake::Timeout
        );
        for k in 0..3 {
            assert_eq!(tx.send(sensor(k, k as f64 * 0.5)).unwrap(), k);
        }
        assert_eq!(
            waiter.wait(&[l], Duration::from_secs(1)).unwrap(),
            Wake::Events(1)
        );
        let mut got = Vec::new();
        assert_eq!(rx.drain_into(&mut got).unwrap(), 3);
        let seqs: Vec<u64> = got.iter().map(|s| s.seq).collect();
        assert_eq!(seqs, vec![0, 1, 2]);
        assert_eq!(got[2].y, 1.0);
        // The next wait consumes the notification and returns at once, so that the caller
        // looks at its queue again; nothing new came, and the wait after it sleeps.
        assert_eq!(
            waiter.wait(&[l], Duration::from_secs(1)).unwrap(),
            Wake::Events(1)
        );
        assert_eq!(rx.drain_into(&mut got).unwrap(), 0);
        assert_eq!(
            waiter.wait(&[l], Duration::from_millis(5)).unwrap(),
            Wake::Timeout
        );
        // A sample sent between the wake-up and the next wait is not missed: the notifier
        // found the listener still notified and sent nothing, but the wait returns at once
        // and the queue holds it.
        tx.send(sensor(3, 1.5)).unwrap();
        assert_eq!(
            waiter.wait(&[l], Duration::from_secs(1)).unwrap(),
            Wake::Events(1)
        );
        tx.send(sensor(4, 2.0)).unwrap();
        assert_eq!(
            waiter.wait(&[l], Duration::from_secs(1)).unwrap(),
            Wake::Events(1),
            "the pending notification is consumed"
        );
        got.clear();
        assert_eq!(rx.drain_into(&mut got).unwrap(), 2);
        assert_eq!(
            waiter.wait(&[l], Duration::from_millis(5)).unwrap(),
            Wake::Timeout
        );
        // The same with the listener's own wait.
        tx.send(sensor(5, 2.5)).unwrap();
        assert_eq!(l.timed_wait(Duration::from_secs(1)).unwrap(), 1);
        assert!(l.timed_wait(Duration::from_secs(1)).unwrap() >= 1);
        assert_eq!(l.timed_wait(Duration::from_millis(5)).unwrap(), 0);
    }
    remove_domain(&n);
}

#[test]
fn a_second_controller_is_refused() {
    let n = stack("onepub");
    {
        let a = Transport::open(&n, "controller").unwrap();
        let b = Transport::open(&n, "controller2").unwrap();
        let _first = a.command_sender().unwrap();
        let e = b.command_sender().unwrap_err();
        assert!(
            matches!(e, TransportError::PublisherLimit { max: 1, .. }),
            "{e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(&n.command()) && msg.contains("admits 1"),
            "{msg}"
        );
        // Setpoints admit several publishers.
        let _s1 = a.setpoint_sender().unwrap();
        let _s2 = b.setpoint_sender().unwrap();
    }
    remove_domain(&n);
}

#[test]
fn watchers_fill_the_subscriber_slots_and_the_next_is_refused_by_name() {
    use crate::services::WATCHED_SUBSCRIBERS;
    let n = stack("slots");
    {
        let ctl = Transport::open(&n, "controller").unwrap();
        let mon = Transport::open(&n, "monitor").unwrap();
        let _loop_own = (
            ctl.sensor_receiver().unwrap(),
            mon.sensor_receiver().unwrap(),
        );
        // Every slot the loop leaves is a watcher's: six `hil top`s with the loop's two.
        let tops: Vec<Transport> = (0..WATCHED_SUBSCRIBERS - 2)
            .map(|i| Transport::open(&n, &format!("top-{i}")).unwrap())
            .collect();
        let _watching: Vec<_> = tops
            .iter()
            .map(|t| (t.sensor_observer().unwrap(), t.command_observer().unwrap()))
            .collect();
        let late = Transport::open(&n, "top-late").unwrap();
        let e = late.sensor_observer().unwrap_err();
        assert!(
            matches!(
                e,
                TransportError::SubscriberLimit {
                    max: WATCHED_SUBSCRIBERS,
                    ..
                }
            ),
            "{e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(&n.sensor())
                && msg.contains("admits 8 subscribers")
                && msg.contains("close a watcher"),
            "{msg}"
        );
        // `command` is counted apart: the six, the late one and the monitor fill it.
        let _c = (
            late.command_observer().unwrap(),
            mon.command_receiver().unwrap(),
        );
        assert!(matches!(
            Transport::open(&n, "top-later").unwrap().command_observer(),
            Err(TransportError::SubscriberLimit { .. })
        ));
    }
    remove_domain(&n);
}

#[test]
fn stacks_do_not_see_each_other() {
    let n1 = stack("iso1");
    let n2 = stack("iso2");
    {
        let a = Transport::open(&n1, "plant").unwrap();
        let b = Transport::open(&n2, "controller").unwrap();
        let _tx = a.sensor_sender().unwrap();
        assert!(
            missing_services(&n1, &[ServiceId::Sensor])
                .unwrap()
                .is_empty()
        );
        assert_eq!(
            missing_services(&n2, &[ServiceId::Sensor]).unwrap(),
            vec![n2.sensor()]
        );
        let names: Vec<String> = alive_nodes(&n2)
            .unwrap()
            .into_iter()
            .map(|i| i.name)
            .collect();
        assert_eq!(names, vec!["controller".to_string()]);
        drop(b);
    }
    remove_domain(&n1);
    remove_domain(&n2);
}

#[test]
fn readiness_marks_live_as_long_as_held() {
    let n = stack("ready");
    let ready = [ServiceId::Ready("plant".into())];
    {
        let t = Transport::open(&n, "plant").unwrap();
        assert_eq!(
            missing_services(&n, &ready).unwrap(),
            vec![format!("hil/{}/ready/plant", n.stack())]
        );
        let mark = t.announce_ready().unwrap();
        assert!(missing_services(&n, &ready).unwrap().is_empty());
        drop(mark);
        assert_eq!(missing_services(&n, &ready).unwrap().len(), 1);
    }
    remove_domain(&n);
}

/// Child half of [`stale_resources_of_a_killed_process_are_removed`]: holds the command
/// publisher of the stack named in `HIL_TEST_STACK` until it is killed.
#[test]
#[ignore = "helper process, started by stale_resources_of_a_killed_process_are_removed"]
fn child_holds_the_command_publisher() {
    let n = StackNames::new(&std::env::var("HIL_TEST_STACK").unwrap()).unwrap();
    let t = Transport::open(&n, "controller").unwrap();
    let _tx = t.command_sender().unwrap();
    let _mark = t.announce_ready().unwrap();
    std::thread::sleep(Duration::from_secs(60));
}

#[test]
fn stale_resources_of_a_killed_process_are_removed() {
    let n = stack("stale");
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--include-ignored",
            "--exact",
            "transport::tests::child_holds_the_command_publisher",
        ])
        .env("HIL_TEST_STACK", n.stack())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let ready = [ServiceId::Ready("controller".into())];
    let t0 = now_ns();
    while !missing_services(&n, &ready).unwrap().is_empty() {
        assert!(now_ns() - t0 < 10_000_000_000, "child never became ready");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(alive_nodes(&n).unwrap().len(), 1);
    child.kill().unwrap(); // SIGKILL: no destructor runs
    child.wait().unwrap();
    assert!(alive_nodes(&n).unwrap().is_empty());
    let report = remove_stale_nodes(&n).unwrap();
    assert_eq!(report.failed, vec![]);
    assert_eq!(
        report.removed,
        vec![NodeInfo {
            name: "controller".into(),
            pid: child.id() as i32
        }]
    );
    assert!(remove_stale_nodes(&n).unwrap().removed.is_empty());
    {
        // The command service admits a new controller again.
        let t = Transport::open(&n, "controller").unwrap();
        let _tx = t.command_sender().unwrap();
    }
    remove_domain(&n);
}

#[test]
fn errors_keep_iceoryx2s_error_as_their_source() {
    use iceoryx2::node::NodeListFailure;
    use iceoryx2::port::notifier::NotifierNotifyError;
    use std::error::Error;

    let e = TransportError::Send {
        service: "hil/s/sensor".into(),
        step: Some("notify".into()),
        source: NotifierNotifyError::MissedDeadline.into(),
    };
    assert_eq!(
        e.to_string(),
        "cannot send on `hil/s/sensor`: notify: MissedDeadline"
    );
    let source = e.source().expect("a source");
    assert_eq!(
        source.downcast_ref::<NotifierNotifyError>(),
        Some(&NotifierNotifyError::MissedDeadline)
    );
    let e = TransportError::Nodes {
        stack: "s".into(),
        source: NodeListFailure::Interrupt,
    };
    assert_eq!(
        e.to_string(),
        "cannot list the iceoryx2 nodes of stack `s`: Interrupt"
    );
    assert!(e.source().unwrap().is::<NodeListFailure>());
}

#[test]
fn a_threadsafe_sender_publishes_from_another_thread_to_an_ipc_receiver() {
    let n = stack("threadsafe");
    {
        let ctl = Transport::open(&n, "controller").unwrap();
        let rx = ctl.sensor_receiver().unwrap();
        let waiter = ctl.waiter().unwrap();
        let bridge = Transport::open_threadsafe(&n, "bridge-in").unwrap();
        let tx = std::sync::Mutex::new(bridge.sensor_sender().unwrap());
        // The same services: the command service's one publisher slot is shared by both
        // variants.
        let _cmd = bridge.command_sender().unwrap();
        assert!(matches!(
            ctl.command_sender(),
            Err(TransportError::PublisherLimit { max: 1, .. })
        ));
        std::thread::scope(|s| {
            s.spawn(|| {
                let mut tx = tx.lock().unwrap();
                for k in 0..2 {
                    tx.forward(SensorSample {
                        seq: 7 + k,
                        ..sensor(k, 1.5)
                    })
                    .unwrap();
                }
            });
        });
        let l = rx.listener().unwrap();
        assert_eq!(
            waiter.wait(&[l], Duration::from_secs(1)).unwrap(),
            Wake::Events(1)
        );
        let mut got = Vec::new();
        assert_eq!(rx.drain_into(&mut got).unwrap(), 2);
        assert_eq!(got.iter().map(|s| s.seq).collect::<Vec<_>>(), vec![7, 8]);
        assert_eq!(tx.lock().unwrap().next_seq(), 9);
    }
    remove_domain(&n);
}

#[test]
fn a_signal_interrupting_a_listeners_wait_is_a_wake_up_not_an_error() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Instant;
    // A handler that does nothing, like the effect of SIGSTOP + SIGCONT on Linux: the
    // wait fails with EINTR although the process's own flags are not raised.
    let _ = signal_hook::flag::register(libc::SIGUSR1, Arc::new(AtomicBool::new(false)));
    let n = stack("eintr");
    let done = Arc::new(AtomicBool::new(false));
    let (tx, rx) = std::sync::mpsc::channel();
    let waiter = {
        let (n, done) = (n.clone(), Arc::clone(&done));
        std::thread::spawn(move || {
            let ctl = Transport::open(&n, "controller").unwrap();
            let sensor = ctl.sensor_receiver().unwrap();
            // SAFETY: pthread_self has no preconditions.
            tx.send(unsafe { libc::pthread_self() }).unwrap();
            let t0 = Instant::now();
            let got = sensor
                .listener()
                .unwrap()
                .timed_wait(Duration::from_secs(20));
            done.store(true, Ordering::SeqCst);
            (got.map_err(|e| e.to_string()), t0.elapsed())
        })
    };
    let thread = rx.recv().unwrap();
    // Signal until the wait returns: a signal sent before the wait began is not missed.
    while !done.load(Ordering::SeqCst) {
        // SAFETY: the thread is alive until `done` is set, and is joined below.
        unsafe { libc::pthread_kill(thread, libc::SIGUSR1) };
        std::thread::sleep(Duration::from_millis(50));
    }
    let (got, waited) = waiter.join().unwrap();
    assert_eq!(got, Ok(0), "an interrupted wait counts no notification");
    assert!(
        waited < Duration::from_secs(20),
        "the signal ended the wait early ({waited:?})"
    );
    remove_domain(&n);
}

/// Run by [`a_stop_request_ends_a_long_wait_whichever_thread_the_signal_hits`] in a process
/// of its own: it installs the process's stop flag and raises it with a real SIGTERM, which
/// would interrupt the waits of the other tests of this binary.
#[test]
#[ignore = "helper process, started by a_stop_request_ends_a_long_wait_whichever_thread_the_signal_hits"]
fn child_is_stopped_while_it_waits() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Instant;
    let flag = ShutdownFlag::install().unwrap();
    let n = StackNames::new(&std::env::var("HIL_TEST_STACK").unwrap()).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let waiter = {
        let n = n.clone();
        std::thread::spawn(move || {
            let ctl = Transport::open(&n, "controller").unwrap();
            let sensor = ctl.sensor_receiver().unwrap();
            let w = ctl.waiter().unwrap();
            tx.send(()).unwrap();
            let t0 = Instant::now();
            let got = w.wait(&[sensor.listener().unwrap()], Duration::from_secs(30));
            (got.map_err(|e| e.to_string()), t0.elapsed())
        })
    };
    // The signal lands on a bystander thread: only the flag's pipe can end the wait.
    let stop = Arc::new(AtomicBool::new(false));
    let (ptx, prx) = std::sync::mpsc::channel();
    let bystander = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            // SAFETY: pthread_self has no preconditions.
            ptx.send(unsafe { libc::pthread_self() }).unwrap();
            while !stop.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(10));
            }
        })
    };
    let thread = prx.recv().unwrap();
    rx.recv().unwrap();
    std::thread::sleep(Duration::from_millis(200));
    // SAFETY: the bystander runs until `stop` is set, and is joined below.
    unsafe { libc::pthread_kill(thread, libc::SIGTERM) };
    let (got, waited) = waiter.join().unwrap();
    stop.store(true, Ordering::SeqCst);
    bystander.join().unwrap();
    assert!(flag.is_raised());
    assert_eq!(flag.signal(), libc::SIGTERM);
    assert_eq!(got, Ok(Wake::Interrupted));
    assert!(
        waited < Duration::from_secs(20),
        "the stop request ended the 30 s wait ({waited:?})"
    );
    remove_domain(&n);
}

#[test]
fn a_stop_request_ends_a_long_wait_whichever_thread_the_signal_hits() {
    let n = stack("stopwake");
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--include-ignored",
            "--exact",
            "transport::tests::child_is_stopped_while_it_waits",
        ])
        .env("HIL_TEST_STACK", n.stack())
        .output()
        .unwrap();
    remove_domain(&n);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("1 passed"),
        "{}\n{}",
        text,
        String::from_utf8_lossy(&out.stderr)
    );
}

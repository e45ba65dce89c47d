//! Nothing of a stack stays behind: after a run, and after a killed run and the next run of
//! the same stack, no file with the stack's iceoryx2 prefix is in /dev/shm and its root
//! path is gone; a leftover planted under the stack's prefix is removed before the stack
//! starts, not attached to.

use hil_tests::{StackDir, bin, find_pid};
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The stack's files in /dev/shm and its root path, if it exists.
fn leftovers(sd: &StackDir) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| sd.names.owns_shm_file(&e.file_name().to_string_lossy()))
        .map(|e| e.path())
        .collect();
    let root = PathBuf::from(sd.names.iox_root_path());
    if root.exists() {
        v.push(root);
    }
    v
}

fn run(sd: &StackDir, samples: u64) -> std::process::Child {
    let scenario = sd.fig4_scenario(samples, "");
    Command::new(bin("hil"))
        .args(["run", scenario.to_str().unwrap(), "--time-scale", "300"])
        .args(["--stack", sd.stack(), "--out"])
        .arg(sd.dir.join(format!("run{samples}")))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn finish(child: std::process::Child) -> Output {
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn kill(pid: i32) {
    // SAFETY: kill(2) on a process of the test's own stack.
    unsafe { libc::kill(pid, libc::SIGKILL) };
}

#[test]
fn a_run_leaves_nothing_and_a_planted_leftover_is_removed_first() {
    let sd = StackDir::new("n", "clean");
    let planted = PathBuf::from(format!(
        "/dev/shm/{}planted.global_mgmt",
        sd.names.iox_prefix()
    ));
    std::fs::write(&planted, [0u8; 16]).unwrap();
    finish(run(&sd, 200));
    assert_eq!(leftovers(&sd), Vec::<PathBuf>::new());
}

#[test]
fn a_killed_run_is_cleaned_up_by_the_next_run_of_the_stack() {
    let sd = StackDir::new("n", "killed");
    let child = run(&sd, 20_000);
    let t0 = Instant::now();
    while find_pid("hil-plant", sd.stack()).is_none() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the stack never started"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(300));
    // kill -9 of every process, then of the launcher (before it restarts anything): nobody
    // cleans up, and the nodes die with their resources.
    let pids: Vec<i32> = ["hil-plant", "hil-controller", "hil-monitor"]
        .iter()
        .filter_map(|n| find_pid(n, sd.stack()))
        .collect();
    for p in pids {
        kill(p);
    }
    kill(child.id() as i32);
    for name in ["hil-plant", "hil-controller", "hil-monitor"] {
        while let Some(p) = find_pid(name, sd.stack()) {
            kill(p);
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let _ = child.wait_with_output();
    assert!(
        !leftovers(&sd).is_empty(),
        "a killed stack leaves its resources (else this test shows nothing)"
    );
    let o = finish(run(&sd, 200));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("removed the stale resources"), "{stdout}");
    assert_eq!(leftovers(&sd), Vec::<PathBuf>::new());
}

/// Wait until `path` exists (a process's domain), at most 20 s.
fn wait_for(path: &std::path::Path, what: &str) {
    let t0 = Instant::now();
    while !path.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "{what} never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_process_started_by_hand_and_a_tool_leave_nothing_when_they_end() {
    // A monitor started by hand, stopped with SIGINT: the last node of its stack, it
    // removes the domain as it goes.
    let sd = StackDir::new("n", "byhand");
    let scenario = sd.fig4_scenario(200, "");
    let child = Command::new(bin("hil-monitor"))
        .args([
            "--scenario",
            scenario.to_str().unwrap(),
            "--stack",
            sd.stack(),
        ])
        .args(["--time-scale", "300", "--out"])
        .arg(sd.dir.join("mon"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let ready = PathBuf::from(sd.names.iox_root_path());
    wait_for(&ready, "the monitor");
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: kill(2) on the test's own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.code().is_some(),
        "the monitor died of a signal: {o:?}"
    );
    assert_eq!(leftovers(&sd), Vec::<PathBuf>::new(), "hil-monitor");

    // hil replay of a record onto a stack where nobody listens: it warns, exits 1, and
    // leaves nothing of that stack.
    let rec = StackDir::new("n", "recorded");
    finish(run(&rec, 100));
    let target = StackDir::new("n", "replayed");
    let o = Command::new(bin("hil"))
        .arg("replay")
        .arg(rec.dir.join("run100/samples.bin"))
        .args(["--speed", "100", "--stack", target.stack()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    assert_eq!(leftovers(&target), Vec::<PathBuf>::new(), "hil replay");
    assert_eq!(leftovers(&rec), Vec::<PathBuf>::new(), "hil run");

    // What a process killed by a signal (or an older build) leaves, files without a node:
    // hil ls shows it stale with the command that removes it, which does.
    let left = StackDir::new("n", "leftover");
    std::fs::create_dir_all(left.names.iox_root_path()).unwrap();
    let planted = PathBuf::from(format!(
        "/dev/shm/{}planted.global_mgmt",
        left.names.iox_prefix()
    ));
    std::fs::write(&planted, [0u8; 16]).unwrap();
    let o = Command::new(bin("hil")).arg("ls").output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.starts_with(&format!("{}  ", left.stack())))
        .unwrap_or_else(|| panic!("hil ls does not list the leftovers:\n{out}"));
    assert!(
        line.contains("stale")
            && line.contains("2 files left")
            && line.contains(&format!("hil ls --clean {}", left.stack())),
        "{line}"
    );
    let o = Command::new(bin("hil"))
        .args(["ls", "--clean", left.stack()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    assert_eq!(leftovers(&left), Vec::<PathBuf>::new(), "hil ls --clean");
}

//! A stack split across hosts, on one machine: each host's part in its own iceoryx2 domain
//! (`<stack>@<host>`), so nothing passes through shared memory between them and the loop
//! closes over the bridges' Zenoh link on loopback only.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::support::reentry;

use hil_common::services::StackNames;
use hil_tests::device::free_port;
use hil_tests::{StackDir, bin, find_pid_with};

/// A two- or three-host rig of one test: the launch file, the run directories, and the
/// cleanup of every host's domain.
struct Rig {
    case: StackDir,
    launch: PathBuf,
    hosts: Vec<String>,
    /// The network namespace each host runs in (none: this one).
    netns: std::collections::HashMap<String, String>,
}

impl Rig {
    /// `placement`: (process, host) for monitor, controller and plant.
    fn new(test: &str, placement: [(&str, &str); 3], samples: u64, peer_timeout_s: f64) -> Self {
        Self::with(test, placement, samples, peer_timeout_s, "", &mut |_| {
            format!("tcp/127.0.0.1:{}", free_port())
        })
    }

    /// As [`Rig::new`], with `extra` appended to the scenario and each host's listen
    /// endpoint from `listen`.
    fn with(
        test: &str,
        placement: [(&str, &str); 3],
        samples: u64,
        peer_timeout_s: f64,
        extra: &str,
        listen: &mut dyn FnMut(&str) -> String,
    ) -> Self {
        let case = StackDir::new("mh", test);
        let sc = case.fig4_scenario(samples, extra);
        let mut hosts: Vec<String> = placement.iter().map(|(_, h)| h.to_string()).collect();
        hosts.sort();
        hosts.dedup();
        let mut text = format!(
            "stack = \"{}\"\nscenario = \"{}\"\npeer_timeout_s = {peer_timeout_s}\n",
            case.stack(),
            sc.display()
        );
        for h in &hosts {
            text.push_str(&format!("[hosts.{h}]\nlisten = [\"{}\"]\n", listen(h)));
        }
        for (p, h) in placement {
            text.push_str(&format!("[[process]]\nname = \"{p}\"\nhost = \"{h}\"\n"));
        }
        let launch = case.dir.join("rig.toml");
        std::fs::write(&launch, text).unwrap();
        Self {
            case,
            launch,
            hosts,
            netns: Default::default(),
        }
    }

    fn out(&self, host: &str) -> PathBuf {
        self.case.dir.join(format!("run-{host}"))
    }

    /// `hil run rig.toml --host HOST` with `extra` flags, output in `<dir>/<host>.out`.
    fn start(&self, host: &str, extra: &[&str]) -> Child {
        let log = std::fs::File::create(self.case.dir.join(format!("{host}.out"))).unwrap();
        let mut cmd = match self.netns.get(host) {
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(bin("hil"));
                c
            }
            None => Command::new(bin("hil")),
        };
        cmd.arg("run")
            .arg(&self.launch)
            .args(["--host", host, "--out"])
            .arg(self.out(host))
            .args(extra)
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap()
    }

    fn output_of(&self, host: &str) -> String {
        std::fs::read_to_string(self.case.dir.join(format!("{host}.out"))).unwrap_or_default()
    }

    /// Run `hosts` in lockstep (in that order, 200 ms apart), wait for them, and check
    /// that the trajectory the monitor on `monitor_host` wrote equals `hil simulate`'s as
    /// text.
    fn lockstep_equals_the_simulation(&self, hosts: &[&str], monitor_host: &str) {
        let mut kids = Vec::new();
        for h in hosts {
            kids.push((h.to_string(), self.start(h, &["--lockstep"])));
            std::thread::sleep(Duration::from_millis(200));
        }
        self.wait_all(kids, Duration::from_secs(90));
        let sim = self.simulate();
        let live = std::fs::read_to_string(self.out(monitor_host).join("trajectory.csv")).unwrap();
        let offline = std::fs::read_to_string(sim.join("trajectory.csv")).unwrap();
        assert!(
            live == offline,
            "trajectory.csv differs from hil simulate's"
        );
    }

    /// Wait for every host's run, at most `limit`; each must exit 0.
    /// `hil simulate` of the rig's scenario; returns its output directory.
    fn simulate(&self) -> PathBuf {
        let sim = self.case.dir.join("sim");
        let o = hil(&[
            "simulate",
            self.case.dir.join("scenario.toml").to_str().unwrap(),
            "--out",
            sim.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        sim
    }

    fn wait_all(&self, children: Vec<(String, Child)>, limit: Duration) {
        let t0 = Instant::now();
        for (host, mut c) in children {
            let st = loop {
                if let Some(st) = c.try_wait().unwrap() {
                    break st;
                }
                if t0.elapsed() > limit {
                    let _ = c.kill();
                    panic!(
                        "host {host} still running after {limit:?}:\n{}",
                        self.output_of(&host)
                    );
                }
                std::thread::sleep(Duration::from_millis(50));
            };
            assert!(st.success(), "host {host}: {st}\n{}", self.output_of(&host));
        }
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        for h in &self.hosts {
            if let Ok(n) = StackNames::on_host(self.case.stack(), h) {
                hil_common::transport::remove_domain(&n);
            }
        }
    }
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

fn u(v: &serde_json::Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"))
}

fn hil(args: &[&str]) -> Output {
    Command::new(bin("hil")).args(args).output().unwrap()
}

#[test]
fn a_stack_split_over_two_hosts_closes_its_loop_over_zenoh_and_accounts_every_sample() {
    let n = 200;
    let rig = Rig::new(
        "two",
        [
            ("monitor", "simpc"),
            ("controller", "target"),
            ("plant", "simpc"),
        ],
        n,
        30.0,
    );
    // The controller's host first, as an operator would; its run waits for the other.
    let target = rig.start("target", &["--time-scale", "10"]);
    std::thread::sleep(Duration::from_millis(300));
    let simpc = rig.start("simpc", &["--time-scale", "10"]);
    rig.wait_all(
        vec![("target".into(), target), ("simpc".into(), simpc)],
        Duration::from_secs(90),
    );

    let r = json(&rig.out("simpc").join("report.json"));
    assert_eq!(u(&r["lost_samples"]), 0, "{r:#}");
    // Every command the controller sent crossed, and the monitor's host measured each hop.
    let hop = &r["latency"]["network_hop_us"]["command"];
    assert!(u(&hop["count"]) >= n - 1, "{hop}");
    let peer = &r["network"]["peers"]["target"];
    assert!(u(&peer["clock_exchanges"]) > 0, "{peer}");
    // One machine, one clock: the true offset is 0, so the estimate must be within its
    // stated uncertainty of it.
    let off = peer["clock_offset_ns"].as_i64().unwrap();
    let unc = u(&peer["clock_uncertainty_ns"]);
    assert!(
        off.unsigned_abs() <= unc,
        "offset {off} ns, uncertainty {unc} ns"
    );
    assert_eq!(u(&r["network"]["received"]["command"]["malformed"]), 0);
    // The controller's host received every sensor sample (the END_OF_RUN one included).
    let b = json(&rig.out("target").join("bridge.json"));
    assert!(u(&b["received"]["sensor"]["forwarded"]) >= n, "{b:#}");
    assert_eq!(u(&b["received"]["sensor"]["publish_errors"]), 0, "{b:#}");
    assert_eq!(u(&b["received"]["sensor"]["repeated"]), 0, "{b:#}");
    assert_eq!(u(&b["sent"]["command"]["dropped_queue_full"]), 0, "{b:#}");
    assert!(u(&b["sent"]["command"]["forwarded"]) >= n - 1, "{b:#}");
    // The loop tracked its reference as on one host: the same indices as the offline
    // simulation unless the host's misses held the actuator (counted, then looser).
    let sim = rig.simulate();
    let live_ise = r["indices"]["ise"].as_f64().unwrap_or(f64::NAN);
    let sim_ise = json(&sim.join("indices.json"))["ise"]
        .as_f64()
        .unwrap_or(f64::NAN);
    let misses = u(&r["deadline_misses"]);
    let tol = if misses == 0 { 1e-6 } else { 0.25 };
    assert!(
        (live_ise - sim_ise).abs() <= tol * sim_ise.abs().max(1e-9),
        "ISE live {live_ise} vs offline {sim_ise} with {misses} misses"
    );
    let md = std::fs::read_to_string(rig.out("simpc").join("report.md")).unwrap();
    assert!(md.contains("## Across hosts"), "{md}");
}

/// A two-host rig at ×30 (1500 ticks, 15 s; at ×100 a loaded 2-core host missed one tick in
/// six and once lost the plant after the outage) with the plant's watchdog at 10 periods
/// (100 ms: the outage of a kill and restart is 0.2 s and more, a host's stall far less)
/// and safe value 0.2, in which `victim` (the executable, with the arguments that `args` gives for the
/// stack's name and single it out) is killed with SIGKILL 2 s after it started. Returns the
/// rig once both hosts' runs ended with exit 0.
fn kill_mid_run(
    test: &str,
    victim: &str,
    args: &dyn Fn(&str) -> Vec<(&'static str, String)>,
) -> Rig {
    let rig = Rig::with(
        test,
        [
            ("monitor", "simpc"),
            ("controller", "target"),
            ("plant", "simpc"),
        ],
        1500,
        30.0,
        "[plant.watchdog]\nperiods = 10\nsafe_value = 0.2\n",
        &mut |_| format!("tcp/127.0.0.1:{}", free_port()),
    );
    let target = rig.start("target", &["--time-scale", "30"]);
    std::thread::sleep(Duration::from_millis(300));
    let simpc = rig.start("simpc", &["--time-scale", "30"]);
    let args = args(rig.case.stack());
    let args: Vec<(&str, &str)> = args.iter().map(|(f, v)| (*f, v.as_str())).collect();
    let t0 = Instant::now();
    let pid = loop {
        if let Some(p) = find_pid_with(victim, &args) {
            break p;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no {victim} started:\n{}\n{}",
            rig.output_of("target"),
            rig.output_of("simpc")
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    // Two seconds after its start, the loop is running (the run lasts 15 s at ×30).
    std::thread::sleep(Duration::from_secs(2));
    let report = rig.out("simpc").join("report.json");
    assert!(!report.exists(), "the run ended before the kill");
    // SAFETY: kill(2) on the pid just found; at worst it has already exited.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    rig.wait_all(
        vec![("target".into(), target), ("simpc".into(), simpc)],
        Duration::from_secs(120),
    );
    rig
}

/// The loop of the run in `dir` recovered from its outage: after the first run of samples
/// in the safe state, commands flowed again and the plant was under control for at least
/// 100 ticks (a loaded host may trip the watchdog again for a tick or two, so they need
/// not be consecutive), and y ends near y_r = 5 (the step to 5 is at 400 s, 50 s before
/// the end). How close depends on when the host let the kill land and on the misses of a
/// loaded host (y wobbled by up to ±0.5 around 5 at ×100 with two rigs on 2 cores), so
/// this is no settling time.
fn recovered(dir: &Path) {
    let sensors = reentry::sensors(dir);
    let safe = |s: &hil_common::samples::SensorSample| {
        s.flags & hil_common::samples::sensor_flags::SAFE_STATE != 0
    };
    let first_safe = sensors
        .iter()
        .position(safe)
        .expect("samples in the safe state");
    let back = first_safe
        + sensors[first_safe..]
            .iter()
            .position(|s| !safe(s))
            .expect("the plant left the safe state");
    let controlled = sensors[back..].iter().filter(|s| !safe(s)).count();
    assert!(
        controlled >= 100,
        "only {controlled} ticks under control after the outage (ticks {first_safe}..{back} safe)"
    );
    let last = sensors[sensors.len() - 1].y;
    assert!((last - 5.0).abs() < 0.75, "y = {last} at the end");
}

#[test]
fn a_remote_controller_killed_with_sigkill_is_restarted_by_its_host_and_re_enters_bumplessly() {
    // The processes of a host part run in the domain `<stack>@<host>`.
    let rig = kill_mid_run("kill9", "hil-controller", &|stack| {
        vec![("--stack", format!("{stack}@target"))]
    });
    let out = rig.output_of("target");
    assert!(out.contains("restarting it (1 of 3)"), "{out}");
    let r = json(&rig.out("simpc").join("report.json"));
    assert_eq!(
        r["services"]["command"]["restarts"].as_u64(),
        Some(1),
        "the command publisher restarted once, seen across the bridge: {}",
        r["services"]
    );
    let plant = &r["processes"]["plant"]["totals"];
    assert!(u(&plant["watchdog_trips"]) >= 1, "watchdog: {plant}");
    assert!(u(&plant["safe_periods"]) >= 1, "{plant}");
    assert_eq!(u(&r["network"]["received"]["command"]["malformed"]), 0);
    reentry::check(&rig.out("simpc"), &rig.case.dir.join("scenario.toml"), 0.2);
    recovered(&rig.out("simpc"));
}

#[test]
fn a_bridge_killed_with_sigkill_is_restarted_and_the_loop_recovers() {
    // The plant's host's bridge: the plant loses its commands while it is gone.
    let rig = kill_mid_run("bridge9", "hil-bridge", &|stack| {
        vec![("--stack", stack.to_string()), ("--host", "simpc".into())]
    });
    let out = rig.output_of("simpc");
    assert!(
        out.contains("the bridge (pid") && out.contains("restarting it (1 of 3)"),
        "{out}"
    );
    assert!(out.contains("hil run: bridge restarted (pid"), "{out}");
    let r = json(&rig.out("simpc").join("report.json"));
    // Without commands the watchdog held the safe value; with them back the plant left it.
    let plant = &r["processes"]["plant"]["totals"];
    assert!(u(&plant["watchdog_trips"]) >= 1, "watchdog: {plant}");
    assert!(u(&plant["safe_periods"]) >= 1, "{plant}");
    // The restarted bridge wrote its report; the peer saw the outage and its end.
    assert!(rig.out("simpc").join("bridge.json").is_file());
    let b = json(&rig.out("target").join("bridge.json"));
    let outages = b["peers"]["simpc"]["outages"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert!(!outages.is_empty(), "the peer's outage: {b:#}");
    assert_eq!(u(&b["received"]["sensor"]["malformed"]), 0);
    recovered(&rig.out("simpc"));
}

#[test]
fn lockstep_across_three_hosts_equals_the_offline_simulation_as_text() {
    let rig = Rig::new(
        "lock3",
        [
            ("monitor", "laptop"),
            ("controller", "target"),
            ("plant", "simpc"),
        ],
        120,
        30.0,
    );
    rig.lockstep_equals_the_simulation(&["target", "laptop", "simpc"], "laptop");
    let r = json(&rig.out("laptop").join("report.json"));
    assert_eq!(u(&r["lost_samples"]), 0);
    // The monitor alone on its host received all three kinds, and both peers' clocks.
    for k in ["sensor", "command", "stats"] {
        assert!(
            u(&r["network"]["received"][k]["forwarded"]) > 0,
            "{k}: {:#}",
            r["network"]
        );
    }
    for h in ["simpc", "target"] {
        assert!(u(&r["network"]["peers"][h]["clock_exchanges"]) > 0, "{h}");
    }
    // Plant and controller on two hosts: the sensor-to-command figure is the corrected one.
    assert!(
        r["latency"]["sensor_to_command_clock_uncertainty_us"]
            .as_f64()
            .is_some(),
        "{:#}",
        r["latency"]
    );
}

#[test]
fn an_fmu_plant_on_the_plant_host_runs_in_lockstep_as_hil_simulate_does() {
    // The CSTR FMU, packed before the rig exists (its scenario names the file).
    let fmus = std::env::temp_dir().join(format!("hil-test-mhfmu{}", std::process::id()));
    std::fs::create_dir_all(&fmus).unwrap();
    let fmu = fmus.join("cstr.fmu");
    let o = hil(&["fmu", "pack-cstr", "--out", fmu.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let extra = format!(
        "[plant]\nkind = \"fmu\"\n[plant.fmu]\nfile = {:?}\ninput = \"u\"\noutput = \"y\"\n",
        fmu.display().to_string()
    );
    let rig = Rig::with(
        "fmu2",
        [
            ("monitor", "desk"),
            ("controller", "desk"),
            ("plant", "simpc"),
        ],
        120,
        30.0,
        &extra,
        &mut |_| format!("tcp/127.0.0.1:{}", free_port()),
    );
    rig.lockstep_equals_the_simulation(&["desk", "simpc"], "desk");
    // The FMU ran on the plant's host: its account is there.
    let f = json(&rig.out("simpc").join("fmu.json"));
    assert_eq!(f["model_identifier"], "hil_cstr");
    assert_eq!(u(&f["plant_step_us"]["count"]), 119);
    let _ = std::fs::remove_dir_all(&fmus);
}

#[test]
fn a_python_controller_on_the_controller_host_closes_the_loop_through_the_bridge_in_lockstep() {
    let rig = Rig::new(
        "pyctl",
        [
            ("monitor", "simpc"),
            ("controller", "target"),
            ("plant", "simpc"),
        ],
        120,
        30.0,
    );
    // The controller is the Python RST law (examples/python/rst.py), run by the target
    // host's `hil run` in that host's domain: the stack's services reach it through the bridge.
    let command = format!(
        "command = [{:?}, {:?}]\n",
        hil_tests::python::venv_python().display().to_string(),
        hil_tests::workspace()
            .join("examples/python/rst.py")
            .display()
            .to_string()
    );
    let text = std::fs::read_to_string(&rig.launch).unwrap().replace(
        "name = \"controller\"\nhost = \"target\"\n",
        &format!("name = \"controller\"\nhost = \"target\"\n{command}"),
    );
    assert!(text.contains("rst.py"), "{text}");
    std::fs::write(&rig.launch, text).unwrap();
    rig.lockstep_equals_the_simulation(&["target", "simpc"], "simpc");
    let log = std::fs::read_to_string(rig.out("target").join("controller.log")).unwrap();
    assert!(log.contains("hil-controller (python)"), "{log}");
    let r = json(&rig.out("simpc").join("report.json"));
    assert_eq!(u(&r["lost_samples"]), 0);
}

#[test]
fn busy_bridges_close_the_loop_as_event_driven_ones_do() {
    let rig = Rig::new(
        "busy",
        [
            ("monitor", "simpc"),
            ("controller", "target"),
            ("plant", "simpc"),
        ],
        120,
        30.0,
    );
    let text = std::fs::read_to_string(&rig.launch)
        .unwrap()
        .replace("\nlisten = [", "\nbridge_wake = \"busy\"\nlisten = [");
    std::fs::write(&rig.launch, text).unwrap();
    rig.lockstep_equals_the_simulation(&["target", "simpc"], "simpc");
    for h in ["target", "simpc"] {
        let log = std::fs::read_to_string(rig.out(h).join("bridge.log")).unwrap_or_default();
        assert!(log.contains("(busy: spins on the queues)"), "{h}: {log}");
    }
    let b = json(&rig.out("target").join("bridge.json"));
    assert_eq!(u(&b["sent"]["command"]["dropped_queue_full"]), 0, "{b:#}");
    assert!(u(&b["sent"]["command"]["forwarded"]) >= 119, "{b:#}");
}

#[test]
fn a_peer_that_never_appears_is_named_with_its_locator_after_the_timeout() {
    let rig = Rig::new(
        "nopeer",
        [
            ("monitor", "simpc"),
            ("controller", "target"),
            ("plant", "simpc"),
        ],
        50,
        2.0,
    );
    let t0 = Instant::now();
    let out = Command::new(bin("hil"))
        .arg("run")
        .arg(&rig.launch)
        .args(["--host", "target", "--time-scale", "10", "--out"])
        .arg(rig.out("target"))
        .output()
        .unwrap();
    let err =
        String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(t0.elapsed() < Duration::from_secs(30), "{:?}", t0.elapsed());
    let text = std::fs::read_to_string(&rig.launch).unwrap();
    let simpc_ep = text.lines().find(|l| l.contains("tcp/127.0.0.1")).unwrap();
    let ep = simpc_ep.split('"').nth(1).unwrap();
    assert!(
        err.contains("simpc") && err.contains(ep) && err.contains("did not appear"),
        "{err}"
    );
}

#[test]
fn a_second_bridge_for_the_same_commands_is_refused() {
    let case = StackDir::new("mh", "second");
    let host = "simpc";
    let names = StackNames::on_host(case.stack(), host).unwrap();
    let bridge = |port: u16| {
        Command::new(bin("hil-bridge"))
            .args([
                "--stack",
                case.stack(),
                "--host",
                host,
                "--here",
                "plant,monitor",
                "--peer-timeout-s",
                "20",
            ])
            .args(["--listen", &format!("tcp/127.0.0.1:{port}")])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let mut first = bridge(free_port());
    // The first holds the local command publisher once its services exist.
    let t0 = Instant::now();
    while hil_common::transport::service_names(&names)
        .map(|s| !s.iter().any(|n| n.ends_with("/command")))
        .unwrap_or(true)
    {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the first bridge never opened its services"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let second = bridge(free_port()).wait_with_output().unwrap();
    let _ = first.kill();
    let _ = first.wait();
    hil_common::transport::remove_domain(&names);
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(1), "{err}");
    assert!(
        err.contains("command") && err.contains("publisher"),
        "{err}"
    );
}

/// Two network namespaces joined by a veth pair, `198.18.<n>.1/30` and `.2/30` (the
/// benchmarking range, on the two veth ends only, no default route); removed on drop.
struct NetnsPair {
    ns: [String; 2],
    dev: [String; 2],
    addr: [String; 2],
}

impl NetnsPair {
    /// `None` (with the reason) where this machine does not let the test create them.
    fn create() -> Result<Self, String> {
        let pid = std::process::id();
        let n = pid % 250 + 1;
        let pair = Self {
            ns: [format!("hil{pid}a"), format!("hil{pid}b")],
            dev: [format!("hv{pid}a"), format!("hv{pid}b")],
            addr: [format!("198.18.{n}.1"), format!("198.18.{n}.2")],
        };
        let ip = |args: &[&str]| -> Result<(), String> {
            let o = Command::new("ip")
                .args(args)
                .output()
                .map_err(|e| format!("ip: {e}"))?;
            if o.status.success() {
                Ok(())
            } else {
                Err(format!(
                    "ip {}: {}",
                    args.join(" "),
                    String::from_utf8_lossy(&o.stderr).trim()
                ))
            }
        };
        for ns in &pair.ns {
            ip(&["netns", "add", ns])?;
        }
        // From here on, Drop removes what was made.
        ip(&[
            "link",
            "add",
            &pair.dev[0],
            "type",
            "veth",
            "peer",
            "name",
            &pair.dev[1],
        ])?;
        for i in 0..2 {
            ip(&["link", "set", &pair.dev[i], "netns", &pair.ns[i]])?;
            ip(&[
                "-n",
                &pair.ns[i],
                "addr",
                "add",
                &format!("{}/30", pair.addr[i]),
                "dev",
                &pair.dev[i],
            ])?;
            ip(&["-n", &pair.ns[i], "link", "set", &pair.dev[i], "up"])?;
            ip(&["-n", &pair.ns[i], "link", "set", "lo", "up"])?;
        }
        Ok(pair)
    }

    /// Bring side `i`'s veth end down or up.
    fn set_link(&self, i: usize, up: bool) {
        let st = Command::new("ip")
            .args([
                "-n",
                &self.ns[i],
                "link",
                "set",
                &self.dev[i],
                if up { "up" } else { "down" },
            ])
            .status()
            .unwrap();
        assert!(st.success(), "ip link set {}", self.dev[i]);
    }
}

impl Drop for NetnsPair {
    fn drop(&mut self) {
        for ns in &self.ns {
            // Deleting a namespace deletes the veth end in it, and so the pair.
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
        let _ = Command::new("ip")
            .args(["link", "del", &self.dev[0]])
            .stderr(Stdio::null())
            .status();
    }
}

/// The controller in one namespace, plant and monitor in the other: the loop closes over
/// Zenoh TCP across the veth pair only (each side its own iceoryx2 domain). The link is cut
/// for two seconds mid-run: the plant falls back to its watchdog's safe state, the loop
/// recovers when commands flow again, and the report counts it all.
#[test]
fn across_two_network_namespaces_the_loop_survives_a_link_cut() {
    let pair = match NetnsPair::create() {
        Ok(p) => p,
        Err(why) => {
            eprintln!("SKIPPED: cannot create network namespaces here ({why})");
            return;
        }
    };
    let n = 1000; // 10 s at ×30
    let addr = pair.addr.clone();
    let mut rig = Rig::with(
        "netns",
        [
            ("monitor", "simpc"),
            ("controller", "target"),
            ("plant", "simpc"),
        ],
        n,
        30.0,
        "",
        &mut |h| {
            format!(
                "tcp/{}:7447",
                if h == "target" { &addr[0] } else { &addr[1] }
            )
        },
    );
    rig.netns.insert("target".into(), pair.ns[0].clone());
    rig.netns.insert("simpc".into(), pair.ns[1].clone());
    let target = rig.start("target", &["--time-scale", "30"]);
    std::thread::sleep(Duration::from_millis(300));
    let simpc = rig.start("simpc", &["--time-scale", "30"]);
    // Cut the link once the loop runs (the plant's ready mark on its host), 3 s in.
    let plant_ready = hil_common::services::ServiceId::Ready("plant".into());
    let names = StackNames::on_host(rig.case.stack(), "simpc").unwrap();
    let t0 = Instant::now();
    while hil_common::transport::missing_services(&names, std::slice::from_ref(&plant_ready))
        .map(|m| !m.is_empty())
        .unwrap_or(true)
    {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the plant never started:\n{}",
            rig.output_of("simpc")
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_secs(3));
    pair.set_link(0, false);
    std::thread::sleep(Duration::from_secs(2));
    pair.set_link(0, true);
    rig.wait_all(
        vec![("target".into(), target), ("simpc".into(), simpc)],
        Duration::from_secs(120),
    );

    let r = json(&rig.out("simpc").join("report.json"));
    // The plant's watchdog tripped during the cut, and applied its safe value; the trip is
    // the link's (from the bridge's outage record), not a controller stall.
    let w = &r["watchdog_trips_by_cause"];
    assert!(u(&w["trips"]) >= 1, "{r:#}");
    assert!(u(&w["link"]) >= 1, "{w:#}");
    assert_eq!(u(&w["controller_stall"]), 0, "{w:#}");
    assert!(r["safe_value_applied"].as_f64().is_some(), "{r:#}");
    assert!(
        u(&r["loop_counts"]["safe_state_samples"]) >= 10,
        "{:#}",
        r["loop_counts"]
    );
    // Every tick of the plant (same host as the monitor) is in the record.
    assert!(
        u(&r["samples"]) + u(&r["loop_counts"]["incomplete_ticks"]) >= n - 1,
        "{r:#}"
    );
    // Commands lost on the way are counted by sequence, and the loop recovered: the
    // command stream went on after the cut to the run's end.
    let hop = &r["latency"]["network_hop_us"]["command"];
    assert!(u(&hop["count"]) >= n / 2, "{hop}");
    // The monitor's host saw the controller's bridge go and come back.
    let outages = r["network"]["peers"]["target"]["outages"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert!(!outages.is_empty(), "{:#}", r["network"]);
    assert!(
        outages.iter().any(|o| o["back_ns"].as_u64().is_some()),
        "{outages:?}"
    );
    // The other host's end of the run is not an outage.
    assert!(
        outages.iter().all(|o| o["back_ns"].as_u64().is_some()),
        "{outages:?}"
    );
    let md = std::fs::read_to_string(rig.out("simpc").join("report.md")).unwrap();
    assert!(md.contains("## Across hosts"), "{md}");
    drop(rig);
    drop(pair);
}

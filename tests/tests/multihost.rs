//! A stack split across hosts, on one machine: each host's part in its own iceoryx2 domain
//! (`<stack>@<host>`), so nothing passes through shared memory between them and the loop
//! closes over the bridges' Zenoh link on loopback only.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use hil_common::services::StackNames;
use hil_tests::device::free_port;
use hil_tests::{StackDir, bin};

/// A two- or three-host rig of one test: the launch file, the run directories, and the
/// cleanup of every host's domain.
struct Rig {
    case: StackDir,
    launch: PathBuf,
    hosts: Vec<String>,
}

impl Rig {
    /// `placement`: (process, host) for monitor, controller and plant.
    fn new(test: &str, placement: [(&str, &str); 3], samples: u64, peer_timeout_s: f64) -> Self {
        let case = StackDir::new("mh", test);
        let sc = case.fig4_scenario(samples, "");
        let mut hosts: Vec<String> = placement.iter().map(|(_, h)| h.to_string()).collect();
        hosts.sort();
        hosts.dedup();
        let mut text = format!(
            "stack = \"{}\"\nscenario = \"{}\"\npeer_timeout_s = {peer_timeout_s}\n",
            case.stack(),
            sc.display()
        );
        for h in &hosts {
            text.push_str(&format!(
                "[hosts.{h}]\nlisten = [\"tcp/127.0.0.1:{}\"]\n",
                free_port()
            ));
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
        }
    }

    fn out(&self, host: &str) -> PathBuf {
        self.case.dir.join(format!("run-{host}"))
    }

    /// `hil run rig.toml --host HOST` with `extra` flags, output in `<dir>/<host>.out`.
    fn start(&self, host: &str, extra: &[&str]) -> Child {
        let log = std::fs::File::create(self.case.dir.join(format!("{host}.out"))).unwrap();
        Command::new(bin("hil"))
            .arg("run")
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

    /// Wait for every host's run, at most `limit`; each must exit 0.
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
    assert_eq!(u(&b["received"]["sensor"]["dropped_queue_full"]), 0);
    assert!(u(&b["sent"]["command"]["forwarded"]) >= n - 1, "{b:#}");
    // The loop tracked its reference as on one host: the same indices as the offline
    // simulation unless the host's misses held the actuator (counted, then looser).
    let sim = rig.case.dir.join("sim");
    let o = hil(&[
        "simulate",
        rig.case.dir.join("scenario.toml").to_str().unwrap(),
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let live_ise = r["indices"]["ise"].as_f64().unwrap_or(f64::NAN);
    let sim_ise = json(&sim.join("indices.json"))["indices"]["ise"]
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
    let mut kids = Vec::new();
    for h in ["target", "laptop", "simpc"] {
        kids.push((h.to_string(), rig.start(h, &["--lockstep"])));
        std::thread::sleep(Duration::from_millis(200));
    }
    rig.wait_all(kids, Duration::from_secs(90));
    let sim = rig.case.dir.join("sim");
    let o = hil(&[
        "simulate",
        rig.case.dir.join("scenario.toml").to_str().unwrap(),
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let live = std::fs::read_to_string(rig.out("laptop").join("trajectory.csv")).unwrap();
    let offline = std::fs::read_to_string(sim.join("trajectory.csv")).unwrap();
    assert!(
        live == offline,
        "trajectory.csv differs from hil simulate's"
    );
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

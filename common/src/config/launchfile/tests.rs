//! Reading, writing back and real-time merging of launch files.

use super::*;
use crate::rt::RtPolicy;

fn parse(text: &str) -> Result<LaunchFile, ConfigError> {
    LaunchFile::from_toml_str(text, "l.toml", Path::new("/base"))
}

#[test]
fn minimal_launch_takes_the_standard_processes() {
    let l = parse("stack = \"demo\"\nscenario = \"sc/fig4.toml\"\n").unwrap();
    assert_eq!(l.stack, "demo");
    assert_eq!(l.scenario, PathBuf::from("/base/sc/fig4.toml"));
    assert_eq!(l.time, TimeMode::Realtime);
    let roles: Vec<Role> = l.processes.iter().map(|p| p.role).collect();
    assert_eq!(roles, Role::ALL.to_vec());
    assert_eq!(
        l.process(Role::Plant).binary,
        Binary::BesideHil("hil-plant".into())
    );
    assert_eq!(
        l.process(Role::Controller).ready_services,
        vec![ServiceId::Ready("controller".into())]
    );
}

#[test]
fn processes_time_and_paths_are_read() {
    let l = parse(
        r#"
stack = "s1"
scenario = "/abs/x.toml"
ready_timeout_s = 3
[time]
mode = "scaled"
scale = 300
[[process]]
name = "plant"
binary = "./bin/my-plant"
args = ["--guard-us", "100"]
ready_services = ["sensor"]
[[process]]
name = "controller"
args = ["--wake", "busy"]
"#,
    )
    .unwrap();
    assert_eq!(l.scenario, PathBuf::from("/abs/x.toml"));
    assert_eq!(l.time, TimeMode::Scaled(300.0));
    assert_eq!(l.time.flags(), vec!["--time-scale", "300"]);
    assert_eq!(l.ready_timeout_s, 3.0);
    // Start order is fixed whatever the file order.
    assert_eq!(l.processes[2].role, Role::Plant);
    assert_eq!(
        l.processes[2].binary,
        Binary::Path(PathBuf::from("/base/./bin/my-plant"))
    );
    assert_eq!(l.processes[2].ready_services, vec![ServiceId::Sensor]);
    assert_eq!(l.processes[1].args, vec!["--wake", "busy"]);
    assert_eq!(l.processes[0], ProcessSpec::standard(Role::Monitor));
}

#[test]
fn errors_name_file_field_and_value() {
    let cases = [
        ("stack = \"a b\"\nscenario = \"x\"\n", "stack", "a b"),
        (
            "stack = \"a\"\nscenario = \"x\"\n[time]\nmode = \"fast\"\n",
            "time.mode",
            "fast",
        ),
        (
            "stack = \"a\"\nscenario = \"x\"\n[time]\nmode = \"scaled\"\nscale = -2\n",
            "time.scale",
            "-2",
        ),
        (
            "stack = \"a\"\nscenario = \"x\"\n[[process]]\nname = \"logger\"\n",
            "process[0].name",
            "logger",
        ),
        (
            "stack = \"a\"\nscenario = \"x\"\n[[process]]\nname = \"plant\"\n[[process]]\nname = \"plant\"\n",
            "process[1].name",
            "plant",
        ),
        (
            "stack = \"a\"\nscenario = \"x\"\n[[process]]\nname = \"plant\"\nready_services = [\"sensorz\"]\n",
            "process[0].ready_services[0]",
            "sensorz",
        ),
    ];
    for (text, field, value) in cases {
        let e = parse(text).unwrap_err().to_string();
        assert!(
            e.contains("l.toml") && e.contains(field) && e.contains(value),
            "{e}"
        );
    }
    let e = parse("stack = \"a\"\nscenario = \"x\"\ntypo = 1\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("typo"), "{e}");
}

#[test]
fn written_launch_reads_back() {
    let l = parse(
        "stack = \"w\"\nscenario = \"a.toml\"\n[time]\nmode = \"scaled\"\nscale = 2.5\n\
         [[process]]\nname = \"plant\"\nbinary = \"/opt/p\"\nargs = [\"--guard-us\", \"7\"]\n",
    )
    .unwrap();
    let text = l.to_toml("/base/a.toml");
    let back = parse(&text).unwrap();
    assert_eq!(back, l, "{text}");
    let l = parse("stack = \"w\"\nscenario = \"a.toml\"\n[time]\nmode = \"lockstep\"\n").unwrap();
    assert_eq!(parse(&l.to_toml("a.toml")).unwrap(), l);
}

#[test]
fn rt_tables_are_read_merged_and_written_back() {
    let cpu = crate::rt::allowed_cpus()[0];
    let l = parse(&format!(
        r#"
stack = "r"
scenario = "a.toml"
[rt]
policy = "fifo"
priority = 50
lock_memory = true
[[process]]
name = "plant"
[process.rt]
priority = 60
cpus = [{cpu}]
[[process]]
name = "monitor"
[process.rt]
timer_slack_ns = 50000
"#
    ))
    .unwrap();
    let none = RtTable::default();
    let plant = l.rt_settings(Role::Plant, &none).unwrap();
    assert_eq!(
        (
            plant.policy,
            plant.priority,
            plant.cpus.clone(),
            plant.lock_memory
        ),
        (RtPolicy::Fifo, Some(60), Some(vec![cpu]), true)
    );
    let controller = l.rt_settings(Role::Controller, &none).unwrap();
    assert_eq!(
        (controller.priority, controller.cpus.clone()),
        (Some(50), None)
    );
    // The stack's [rt] is not the monitor's.
    let monitor = l.rt_settings(Role::Monitor, &none).unwrap();
    assert_eq!(
        monitor,
        RtSettings {
            timer_slack_ns: Some(50_000),
            ..Default::default()
        }
    );
    // Command-line flags win over both tables, for the loop processes only.
    let cli = RtTable {
        policy: Some("rr".into()),
        priority: Some(10),
        ..Default::default()
    };
    let p = l.rt_settings(Role::Plant, &cli).unwrap();
    assert_eq!(
        (p.policy, p.priority, p.lock_memory),
        (RtPolicy::Rr, Some(10), true)
    );
    assert_eq!(l.rt_settings(Role::Monitor, &cli).unwrap(), monitor);
    // Written back, read again: the same launch; resolved, the same settings.
    let back = parse(&l.to_toml("/base/a.toml")).unwrap();
    assert_eq!(back, l);
    let mut resolved = l.clone();
    resolved.resolve_rt(&cli).unwrap();
    assert!(resolved.rt.is_empty());
    let again = parse(&resolved.to_toml("/base/a.toml")).unwrap();
    for role in Role::ALL {
        assert_eq!(
            again.rt_settings(role, &none).unwrap(),
            l.rt_settings(role, &cli).unwrap(),
            "{role:?}"
        );
    }
}

#[test]
fn rt_errors_name_the_file_and_the_table() {
    let cases = [
        (
            "[rt]\npolicy = \"fifo\"\npriority = 0\n",
            "rt.priority",
            "0",
        ),
        (
            "[rt]\npolicy = \"fifo\"\npriority = 100\n",
            "rt.priority",
            "100",
        ),
        (
            "[rt]\npolicy = \"other\"\npriority = 5\n",
            "rt.priority",
            "5",
        ),
        ("[rt]\npolicy = \"batch\"\n", "rt.policy", "batch"),
        ("[rt]\ntimer_slack_ns = 0\n", "rt.timer_slack_ns", "0"),
        (
            "[[process]]\nname = \"plant\"\n[process.rt]\ncpus = [4096]\n",
            "process.plant.rt.cpus",
            "4096",
        ),
        (
            "[rt]\npolicy = \"fifo\"\npriority = 5\n[[process]]\nname = \"controller\"\n\
             [process.rt]\npriority = 100\n",
            "process.controller.rt.priority",
            "100",
        ),
    ];
    for (rt, field, value) in cases {
        let text = format!("stack = \"a\"\nscenario = \"x\"\n{rt}");
        let e = parse(&text).unwrap_err().to_string();
        assert!(
            e.contains("l.toml") && e.contains(&format!("`{field}`")) && e.contains(value),
            "{text}\n{e}"
        );
    }
    let e = parse("stack = \"a\"\nscenario = \"x\"\n[rt]\nprio = 5\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("prio"), "{e}");
}

#[test]
fn launch_files_and_scenarios_are_told_apart() {
    assert!(looks_like_launch_file("stack = \"a\"\nscenario = \"x\"\n"));
    assert!(!looks_like_launch_file("[controller]\nlaw = \"uhpc\"\n"));
    assert!(!looks_like_launch_file("not toml ["));
    // Without its `stack` a launch file is still one (and refused as one, naming `stack`).
    let text = "scenario = \"fig4.toml\"\n[time]\nmode = \"lockstep\"\n";
    assert!(looks_like_launch_file(text));
    let e = LaunchFile::from_toml_str(text, "l.toml", Path::new("/base")).unwrap_err();
    assert!(e.to_string().contains("missing field `stack`"), "{e}");
}

#[test]
fn a_standard_argument_in_args_is_refused_naming_it() {
    let text = "stack = \"a\"\nscenario = \"x.toml\"\n[[process]]\nname = \"plant\"\nargs = [\"--out\", \"runs/hw\"]\n";
    let e = LaunchFile::from_toml_str(text, "l.toml", Path::new("/base"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("field `process[0].args[0]` = \"--out\"") && e.contains("run directory"),
        "{e}"
    );
}

#[test]
fn waits_beyond_an_hour_are_refused_naming_the_limit() {
    // ready_timeout_s = 1e300 was accepted and made `hil run` panic in
    // Duration::from_secs_f64; a backoff is doubled up to 2^16 times.
    for (text, field) in [
        ("ready_timeout_s = 1e300\n", "`ready_timeout_s` = 1000000"),
        ("ready_timeout_s = 3601\n", "`ready_timeout_s` = 3601"),
        (
            "[[process]]\nname = \"controller\"\nrestart_backoff_s = 1e300\n",
            "`process[0].restart_backoff_s` = 1000000",
        ),
        (
            "[[process]]\nname = \"monitor\"\nrestart = \"on-failure\"\nrestart_backoff_s = 3601\n",
            "`process[0].restart_backoff_s` = 3601",
        ),
    ] {
        let text = format!("stack = \"a\"\nscenario = \"x.toml\"\n{text}");
        let e = parse(&text).unwrap_err().to_string();
        assert!(
            e.contains(field) && e.contains("3600] (MAX_LAUNCH_WAIT_S)"),
            "{text}: {e}"
        );
    }
    let ok = parse(
        "stack = \"a\"\nscenario = \"x.toml\"\nready_timeout_s = 3600\n[[process]]\nname = \"controller\"\nrestart_backoff_s = 3600\n",
    )
    .unwrap();
    assert_eq!(ok.ready_timeout_s, MAX_LAUNCH_WAIT_S);
}

const TWO_HOSTS: &str = r#"
stack = "rig"
scenario = "fig4.toml"
peer_timeout_s = 12
[hosts.sim-pc]
listen = ["tcp/198.18.0.1:7447"]
[hosts.target]
listen = ["tls/198.18.0.2:7447"]
tls = { root_ca = "ca.pem", cert = "target.pem", key = "target.key" }
[[process]]
name = "plant"
host = "sim-pc"
[[process]]
name = "monitor"
host = "sim-pc"
[[process]]
name = "controller"
host = "target"
"#;

#[test]
fn a_stack_split_across_hosts_places_each_process() {
    let l = parse(TWO_HOSTS).unwrap();
    let hosts: Vec<&str> = l.hosts.iter().map(|h| h.name.as_str()).collect();
    assert_eq!(hosts, ["sim-pc", "target"]);
    assert_eq!(l.peer_timeout_s, 12.0);
    assert_eq!(l.roles_on(Some("sim-pc")), vec![Role::Monitor, Role::Plant]);
    assert_eq!(l.roles_on(Some("target")), vec![Role::Controller]);
    let tls = l.host("target").unwrap().tls.clone().unwrap();
    assert_eq!(tls.root_ca, PathBuf::from("/base/ca.pem"));
    assert_eq!(tls.key, Some(PathBuf::from("/base/target.key")));
    assert_eq!(l.host("target").unwrap().bridge_wake, BridgeWake::Event);
    // Written back and read again: the same launch.
    let again = parse(&l.to_toml("fig4.toml")).unwrap();
    assert_eq!(again.hosts, l.hosts);
    // A busy bridge on one host, kept through the round trip.
    let busy = parse(&TWO_HOSTS.replace(
        "[hosts.target]\n",
        "[hosts.target]\nbridge_wake = \"busy\"\n",
    ))
    .unwrap();
    assert_eq!(busy.host("target").unwrap().bridge_wake, BridgeWake::Busy);
    assert_eq!(busy.host("sim-pc").unwrap().bridge_wake, BridgeWake::Event);
    let again = parse(&busy.to_toml("fig4.toml")).unwrap();
    assert_eq!(again.hosts, busy.hosts);
    assert_eq!(again.roles_on(Some("target")), vec![Role::Controller]);
    assert!(looks_like_launch_file(
        "stack = \"a\"\n[hosts.x]\nlisten = []\n"
    ));
}

#[test]
fn a_bad_placement_names_the_field_and_the_hosts() {
    let cases = [
        (
            TWO_HOSTS.replace("host = \"target\"", "host = \"laptop\""),
            "process[2].host",
            "laptop",
        ),
        (
            TWO_HOSTS.replace("host = \"target\"", ""),
            "process[2].host",
            "sim-pc, target",
        ),
        (
            TWO_HOSTS.replace("host = \"target\"", "host = \"sim-pc\""),
            "hosts",
            "nothing to bridge",
        ),
        (
            TWO_HOSTS.replace("tcp/198.18.0.1:7447", "tcp/198.18.0.1"),
            "hosts.sim-pc.listen[0]",
            "HOST:PORT",
        ),
        (
            TWO_HOSTS.replace("tcp/198.18.0.1:7447", "http/198.18.0.1:80"),
            "hosts.sim-pc.listen[0]",
            "tcp/HOST:PORT",
        ),
        (
            TWO_HOSTS.replace("listen = [\"tcp/198.18.0.1:7447\"]", "listen = []"),
            "hosts.sim-pc.listen",
            "at least one",
        ),
        (
            TWO_HOSTS.replace(", cert = \"target.pem\", key = \"target.key\"", ""),
            "hosts.target.tls",
            "needs tls",
        ),
        (
            TWO_HOSTS.replace(
                "[hosts.target]\n",
                "[hosts.target]\nbridge_wake = \"spin\"\n",
            ),
            "hosts.target.bridge_wake",
            "expected \"event\" (the default) or \"busy\"",
        ),
        (
            TWO_HOSTS.replace("peer_timeout_s = 12", "peer_timeout_s = 0"),
            "peer_timeout_s",
            "(0, 3600]",
        ),
        (
            TWO_HOSTS.replace("[[process]]\nname = \"monitor\"\nhost = \"sim-pc\"\n", ""),
            "process",
            "no monitor",
        ),
        (
            TWO_HOSTS.replace(
                "host = \"target\"",
                "host = \"target\"\nargs = [\"--wake\", \"predictive\"]",
            ),
            "process[2].args",
            "use --wake event",
        ),
    ];
    for (text, field, says) in cases {
        let e = parse(&text).unwrap_err().to_string();
        assert!(e.contains(field) && e.contains(says), "{field}: {e}");
    }
    let e = parse(
        "stack = \"a\"\nscenario = \"f.toml\"\n[[process]]\nname = \"plant\"\nhost = \"x\"\n",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("process[0].host") && e.contains("[hosts]"),
        "{e}"
    );
    // The predictive wake is fine where the controller shares the plant's host (and clock).
    let same = TWO_HOSTS
        .replace(
            "name = \"controller\"\nhost = \"target\"",
            "name = \"controller\"\nhost = \"sim-pc\"\nargs = [\"--wake=predictive\"]",
        )
        .replace(
            "name = \"monitor\"\nhost = \"sim-pc\"",
            "name = \"monitor\"\nhost = \"target\"",
        );
    parse(&same).unwrap();
}

#[test]
fn a_command_process_is_read_resolved_and_written_back() {
    let l = parse(
        "stack = \"py\"\nscenario = \"a.toml\"\n[[process]]\nname = \"controller\"\n\
         command = [\"python3\", \"examples/python/pid.py\", \"--gain\", \"2\"]\n",
    )
    .unwrap();
    let b = &l.process(Role::Controller).binary;
    assert_eq!(
        *b,
        Binary::Command {
            argv: vec![
                "python3".into(),
                "examples/python/pid.py".into(),
                "--gain".into(),
                "2".into()
            ],
            dir: PathBuf::from("/base"),
        }
    );
    assert!(!b.is_hil());
    assert_eq!(b.leading_args(), ["examples/python/pid.py", "--gain", "2"]);
    assert_eq!(b.work_dir(), Some(Path::new("/base")));
    assert_eq!(
        b.shown(Path::new("/x")),
        "python3 examples/python/pid.py --gain 2"
    );
    // A bare program is looked up on PATH, one with a `/` in the launch file's directory.
    let sh = Binary::Command {
        argv: vec!["sh".into()],
        dir: PathBuf::from("/base"),
    };
    assert!(
        sh.resolve(Path::new("/x")).is_file(),
        "{:?}",
        sh.resolve(Path::new("/x"))
    );
    let rel = Binary::Command {
        argv: vec!["./ctl.py".into()],
        dir: PathBuf::from("/base"),
    };
    assert_eq!(
        rel.resolve(Path::new("/x")),
        PathBuf::from("/base/./ctl.py")
    );
    let text = l.to_toml("/base/a.toml");
    assert_eq!(parse(&text).unwrap(), l, "{text}");
}

#[test]
fn a_bad_command_is_refused_naming_the_field() {
    let cases = [
        (
            "command = []",
            "field `process[0].command` = []",
            "must name a program",
        ),
        (
            "command = [\" \"]",
            "field `process[0].command[0]`",
            "must name a program",
        ),
        (
            "command = [\"python3\"]\nbinary = \"hil-controller\"",
            "field `process[0].binary`",
            "not both",
        ),
        (
            "command = [\"python3\"]\nargs = [\"-v\"]",
            "field `process[0].args`",
            "in the command list itself",
        ),
        (
            "command = [\"python3\", \"x.py\", \"--stack=a\"]",
            "field `process[0].command[2]` = \"--stack=a\"",
            "appends --scenario",
        ),
    ];
    for (table, field, why) in cases {
        let text = format!(
            "stack = \"a\"\nscenario = \"x.toml\"\n[[process]]\nname = \"controller\"\n{table}\n"
        );
        let e = parse(&text).unwrap_err().to_string();
        assert!(e.contains(field) && e.contains(why), "{table}: {e}");
    }
}

#[test]
fn the_kind_note_says_what_the_file_lacks_and_nothing_about_what_it_has() {
    let note = |text: &str| kind_note(looks_like_launch_file(text), text);
    // A launch file with both keys (a bad [time] mode, say): no word of what it needs.
    let n = note("stack = \"a\"\nscenario = \"x.toml\"\n[time]\nmode = \"warp\"\n");
    assert_eq!(
        n,
        "(read as a launch file: it has `stack`, `scenario`, [time] and no [controller] table)"
    );
    let n = note("scenario = \"x.toml\"\n[[process]]\nname = \"plant\"\n");
    assert!(
        n.contains("it has `scenario`, [[process]]")
            && n.ends_with("needs `stack` and `scenario`, and this one has no `stack`)"),
        "{n}"
    );
    let n = note("[rt]\npolicy = \"fifo\"\n");
    assert!(n.ends_with("has no `stack` and no `scenario`)"), "{n}");
    // A scenario with its [controller] (a typo elsewhere): not told it needs one.
    let n = note("samples = 10\nhorizn = 3\n[controller]\nlaw = \"uhpc\"\n");
    assert!(
        n.contains("it has a [controller] table") && !n.contains("needs"),
        "{n}"
    );
    let n = note("samples = 10\n");
    assert!(n.ends_with("a scenario needs a [controller] table)"), "{n}");
    assert!(note("not toml [").contains("not valid TOML"));
}

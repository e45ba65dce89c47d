//! The README under test: every example that shows output is compared with it, every other
//! command block is run and must succeed, so that a changed output or a removed flag fails
//! here instead of misleading a reader.
//!
//! - ```` ```console ```` blocks (`$ hil …` and the expected output, `...` and `[..]` for what
//!   varies) run through `trycmd` from the repository root, with `hil` the workspace's
//!   binary. The probe example (`console,ignore` for trycmd: it needs the device) is run by
//!   [`a_modbus_device_walkthrough_runs_on_the_shipped_files`] against the device, on a free
//!   port, and compared the same way (snapbox).
//! - ```` ```sh ```` blocks run line by line as written, with what keeps them short and
//!   apart: a run without a time flag gets `--lockstep`, `--duration` becomes 3 s, every
//!   stack name becomes the test's own, `--out`/`--log`/`--state` paths and `runs/…` inputs
//!   go to the test's directory, the device's port 5020 becomes a free one (in the shipped
//!   `scenarios/hw/` files too, copied, and in a quoted `--chaos-device` command), and
//!   `scenarios/fmu/…` is a copy of the shipped directory's scenarios in the test's
//!   directory, where the FMU the block packs goes too. The identification through a
//!   launch file runs from the test's directory instead, with its relative `runs/…` and
//!   `scenarios/hw/…` paths as written (the copies are in its `scenarios/hw/`). `hil run`,
//!   `hil soak` and a live `hil identify` that name no stack get the test's. A line in
//!   parentheses is a shell
//!   line (`(cat A; echo B; cat C) > D`), run by `sh -c` with the same paths rewritten. A
//!   line ending in `&` (and the monitor and controller
//!   of "Each process by hand", three terminals) runs in the background until it is ready;
//!   each must exit 0 by the end of the block. `cargo` lines (and the test command, which
//!   starts with its `export RUSTC_WORKSPACE_WRAPPER=`) are not run here: they build and
//!   run this very suite, or install into the user's `~/.cargo`.
//! - [`every_sh_block_is_under_test`] fails when a block is added, removed or changed in its
//!   first line without its test.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hil_common::services::ServiceId;
use hil_common::transport::missing_services;
use hil_tests::device::{Device, free_port};
use hil_tests::{StackDir, bin, workspace};

/// The README's text.
fn readme() -> String {
    std::fs::read_to_string(workspace().join("README.md")).expect("README.md")
}

/// The code blocks of `lang` (the info string exactly), as lines.
fn blocks(lang: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut cur: Option<Vec<String>> = None;
    for line in readme().lines() {
        match (&mut cur, line.strip_prefix("```")) {
            (None, Some(info)) if info == lang => cur = Some(Vec::new()),
            (Some(_), Some("")) => out.extend(cur.take()),
            (Some(b), _) => b.push(line.to_string()),
            (None, _) => {}
        }
    }
    out
}

/// The words of a command line, a double-quoted one as one word (without its quotes).
fn shell_words(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line.trim();
    while !rest.is_empty() {
        let (word, tail) = match rest.strip_prefix('"') {
            Some(q) => q.split_once('"').unwrap_or((q, "")),
            None => rest.split_once(char::is_whitespace).unwrap_or((rest, "")),
        };
        out.push(word.to_string());
        rest = tail.trim_start();
    }
    out
}

/// The commands of a sh block: comments and blank lines dropped.
fn commands(block: &[String]) -> Vec<String> {
    block
        .iter()
        .map(|l| l.split(" #").next().unwrap_or("").trim().to_string())
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect()
}

/// The first line of every sh block, in order: one test below each.
const SH_BLOCKS: [&str; 19] = [
    "cargo build --release --bins && target/release/hil run scenarios/demo.toml --time-scale 100 --out runs/demo",
    "cargo install --locked --path launch && cargo install --locked --path controller && cargo install --locked --path plant && cargo install --locked --path monitor && cargo install --locked --path bridge",
    "hil paper --out runs/paper",
    "hil run scenarios/fig4.toml",
    "hil run scenarios/fig4.toml --time-scale 100 --stack demo --out runs/setpoint &",
    "hil export runs/demo --mcap runs/demo/samples.mcap",
    "hil-monitor --scenario runs/demo/scenario.toml --stack again --out runs/again --time-scale 100 &",
    "hil replay runs/demo --controller-under-test runs/demo/scenario.toml --stack cut --out runs/cut",
    "target/release/hil-monitor    --scenario scenarios/fig4.toml --stack demo --out runs/manual --time-scale 300",
    "hil ls",
    "python3 tools/cstr_device.py 5020 --period 0.03 --substeps 10 --log u.log --state dev.json &",
    "hil fmu pack-cstr --out scenarios/fmu/cstr.fmu",
    "hil identify scenarios/fmu/identify.toml --live --time-scale 100 --na 1 --nb 0 --nc 1 --out runs/fmu-ident",
    "hil run examples/python/pid-launch.toml --out runs/py-pid",
    "hil run scenarios/launch/two-hosts.toml --host target --time-scale 100 --out runs/target &",
    "hil soak scenarios/demo.toml --duration 2h --time-scale 300 --out runs/soak-2h",
    "hil soak scenarios/demo.toml --duration 30m --time-scale 300 --chaos 7 --out runs/chaos",
    "hil identify scenarios/identify.toml --out runs/ident",
    "python3 tools/cstr_device.py 5020 --period 0.03 --substeps 10 &",
];

#[test]
fn every_sh_block_is_under_test() {
    let firsts: Vec<String> = blocks("sh")
        .iter()
        .map(|b| commands(b).first().cloned().unwrap_or_default())
        .collect();
    assert_eq!(
        firsts, SH_BLOCKS,
        "a README sh block changed: update its test"
    );
}

#[test]
fn console_examples_print_what_the_readme_shows() {
    // trycmd runs the commands of `X.md` in the directory `X.in` next to it if there is one,
    // else in the current directory; the README's run from the repository root. Not by
    // changing this process's current directory: the other modules' tests of the binary run
    // at the same time. A copy of the README with `README.in` a link to the root instead.
    let case = StackDir::new("rd", "console");
    let md = case.dir.join("README.md");
    std::fs::copy(workspace().join("README.md"), &md).expect("copy README.md");
    std::os::unix::fs::symlink(workspace(), case.dir.join("README.in")).expect("README.in");
    let t = trycmd::TestCases::new();
    t.register_bin("hil", bin("hil"));
    t.case(&md);
    t.run();
}

/// One sh block, run as described in the module docs.
struct BlockRun {
    case: StackDir,
    /// Run the block's `hil` lines from the test's directory with their `runs/…` and
    /// `scenarios/hw/…` paths as written, relative (the copies of `scenarios/hw/` are
    /// there), instead of made absolute.
    as_written: bool,
    port: Option<u16>,
    device: Option<Device>,
    background: Vec<(String, Child)>,
    /// A directory put first on the commands' `PATH` (the tests' Python environment, for
    /// a launch file whose `command` is `python3`).
    path_first: Option<PathBuf>,
}

impl BlockRun {
    fn new(test: &str) -> Self {
        Self {
            case: StackDir::new("rd", test),
            as_written: false,
            port: None,
            device: None,
            background: Vec::new(),
            path_first: None,
        }
    }

    /// A path of the block in the test's directory.
    fn tmp(&self, p: &str) -> String {
        self.case.dir.join(p).display().to_string()
    }

    /// `scenarios/hw/<file>` with the device's port: a copy in the test's directory (its
    /// `scenarios/hw/`); as written, the relative path to it from there.
    fn hw_file(&self, token: &str) -> String {
        let Some(port) = self.port else {
            return token.to_string();
        };
        let dir = self.case.dir.join("scenarios/hw");
        std::fs::create_dir_all(&dir).unwrap();
        for e in std::fs::read_dir(workspace().join("scenarios/hw")).unwrap() {
            let p = e.unwrap().path();
            let text = std::fs::read_to_string(&p).unwrap();
            let text = text.replace("port = 5020", &format!("port = {port}"));
            std::fs::write(dir.join(p.file_name().unwrap()), text).unwrap();
        }
        if self.as_written {
            return token.to_string();
        }
        dir.join(Path::new(token).file_name().unwrap())
            .display()
            .to_string()
    }

    /// A `runs/…` path of the block: in the test's directory, relative to it as written.
    fn run_path(&self, token: &str) -> String {
        if self.as_written {
            token.to_string()
        } else {
            self.tmp(token)
        }
    }

    /// Where the block's commands run: the repository root, or the test's directory as
    /// written.
    fn cwd(&self) -> PathBuf {
        if self.as_written {
            self.case.dir.clone()
        } else {
            workspace()
        }
    }

    /// `scenarios/fmu/<file>`: in the test's own copy of the directory, made on first use
    /// with the shipped scenarios (not the FMU: the block packs it there).
    fn fmu_file(&self, token: &str) -> String {
        let dir = self.case.dir.join("scenarios/fmu");
        if !dir.is_dir() {
            std::fs::create_dir_all(&dir).unwrap();
            for e in std::fs::read_dir(workspace().join("scenarios/fmu")).unwrap() {
                let p = e.unwrap().path();
                if p.extension().is_some_and(|x| x == "toml") {
                    std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
                }
            }
        }
        dir.join(Path::new(token).file_name().unwrap())
            .display()
            .to_string()
    }

    /// A path of a block's line as this test uses it: `runs/…` and `scenarios/fmu/…` in the
    /// test's directory, anything else as written.
    fn path(&self, token: &str) -> String {
        if token.starts_with("runs/") {
            self.tmp(token)
        } else if token.starts_with("scenarios/fmu/") {
            self.fmu_file(token)
        } else {
            token.to_string()
        }
    }

    /// A shell line of the block (`(cat A; echo B; cat C) > D`): its paths rewritten as
    /// [`Self::path`] does, then run by `sh -c` from the repository root.
    fn run_shell(&self, line: &str) {
        let words: Vec<String> = line
            .split(' ')
            .map(|w| {
                let core = w.trim_start_matches('(').trim_end_matches([')', ';']);
                w.replacen(core, &self.path(core), 1)
            })
            .collect();
        let script = words.join(" ");
        let out = Command::new("sh")
            .args(["-c", &script])
            .current_dir(workspace())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "README: `{line}`, run as `{script}`, failed ({}):\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// A launch file across hosts: a copy in the test's directory whose hosts listen on
    /// free loopback ports (made once per block) and whose scenario path is absolute.
    fn hosts_file(&self, token: &str) -> String {
        let copy = self.case.dir.join(Path::new(token).file_name().unwrap());
        if !copy.is_file() {
            let src = workspace().join(token);
            let text = std::fs::read_to_string(&src).unwrap();
            let scenarios = src.parent().unwrap().join("..").canonicalize().unwrap();
            let text = text
                .replace("\"../", &format!("\"{}/", scenarios.display()))
                .replace("127.0.0.1:17447", &format!("127.0.0.1:{}", free_port()))
                .replace("127.0.0.1:17448", &format!("127.0.0.1:{}", free_port()));
            std::fs::write(&copy, text).unwrap();
        }
        copy.display().to_string()
    }

    /// The command line as this test runs it.
    fn rewrite(&self, line: &str) -> (PathBuf, Vec<String>) {
        let owned = shell_words(line);
        let words: Vec<&str> = owned.iter().map(String::as_str).collect();
        let program = match words[0] {
            "hil" => bin("hil"),
            p @ ("hil-monitor" | "hil-controller" | "hil-plant") => bin(p),
            p if p.starts_with("target/release/") => bin(p.trim_start_matches("target/release/")),
            other => panic!("README line `{line}`: no rule for `{other}`"),
        };
        let verb = words.get(1).copied().unwrap_or("");
        let mut args = Vec::new();
        let mut it = words[1..].iter().peekable();
        while let Some(&w) = it.next() {
            let takes_value = matches!(w, "--out" | "--stack" | "--duration" | "--chaos-device");
            let value = if takes_value {
                it.next().copied()
            } else {
                None
            };
            match (w, value) {
                ("--out", Some(v)) if v.starts_with("scenarios/fmu/") => {
                    args.extend(["--out".into(), self.fmu_file(v)]);
                }
                ("--out", Some(v)) => args.extend(["--out".into(), self.run_path(v)]),
                ("--stack", Some(_)) => args.extend(["--stack".into(), self.case.stack().into()]),
                ("--duration", Some(_)) => args.extend(["--duration".into(), "3s".into()]),
                ("--chaos-device", Some(cmd)) => {
                    // The device command the soak runs: its port and files are the test's.
                    let port = self.port.expect("a chaos device gets a port").to_string();
                    let cmd: Vec<String> = cmd
                        .split_whitespace()
                        .map(|w| match w {
                            "5020" => port.clone(),
                            w if w.starts_with("runs/") => self.tmp(w),
                            w => w.to_string(),
                        })
                        .collect();
                    args.extend(["--chaos-device".into(), cmd.join(" ")]);
                }
                (w, _) if w.starts_with("runs/") => args.push(self.run_path(w)),
                (w, _) if w.starts_with("scenarios/hw/") => args.push(self.hw_file(w)),
                (w, _) if w.starts_with("scenarios/fmu/") => args.push(self.fmu_file(w)),
                (w, _) if w == "scenarios/launch/two-hosts.toml" => args.push(self.hosts_file(w)),
                (w, _) if w.contains(":5020") => {
                    let port = self.port.expect("a block that probes starts the device");
                    args.push(w.replace(":5020", &format!(":{port}")));
                }
                (w, _) => args.push(w.to_string()),
            }
        }
        let has = |args: &[String], f: &str| args.iter().any(|a| a == f);
        // A live identification at ×300 (1 ms) can be driven off its range by the misses a
        // host this busy (the suite's own tests run beside it) causes; ×100 (3 ms) keeps the
        // block's meaning with room for them. And it stops before the step to 5, where the
        // README says the dithered loop is near its margin (tests/tests/it/identify_live.rs).
        if verb == "identify"
            && has(&args, "--live")
            && let Some(i) = args.iter().position(|a| a == "--time-scale")
        {
            args[i + 1] = "100".into();
            args.extend(["--samples".into(), "900".into()]);
        }
        // `hil identify` takes a stack for a live experiment only (--live, a launch file).
        let live_identify = verb == "identify"
            && (has(&args, "--live")
                || args.get(1).is_some_and(|f| {
                    std::fs::read_to_string(self.cwd().join(f))
                        .is_ok_and(|t| hil_common::launchfile::looks_like_launch_file(&t))
                }));
        if (matches!(verb, "run" | "soak") || live_identify) && !has(&args, "--stack") {
            args.extend(["--stack".into(), self.case.stack().into()]);
        }
        if matches!(verb, "run" | "soak" | "identify") && !has(&args, "--out") {
            let out = self.tmp(&format!("out-{}", args.len()));
            args.extend(["--out".into(), out]);
        }
        if verb == "run" && !has(&args, "--time-scale") && !has(&args, "--lockstep") {
            let file = std::fs::read_to_string(workspace().join(&args[1])).unwrap_or_default();
            if !file.contains("[time]") {
                args.push("--lockstep".into()); // a real-time run: as fast as possible
            }
        }
        (program, args)
    }

    /// The device line: started on a free port with the README's flags.
    fn start_device(&mut self, line: &str) {
        let port = free_port();
        let words: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(
            &words[..3],
            ["python3", "tools/cstr_device.py", "5020"],
            "{line}"
        );
        let mut args = Vec::new();
        let mut it = words[3..].iter();
        while let Some(&w) = it.next() {
            args.push(w.to_string());
            if matches!(w, "--log" | "--state") {
                args.push(self.tmp(it.next().expect("a file")));
            }
        }
        self.port = Some(port);
        self.device = Some(Device::start_with(&self.case.dir, port, args));
    }

    /// Wait until the services `ready` of this block's stack exist, while `child` runs.
    fn wait_ready(&mut self, what: &str, ready: &[ServiceId]) {
        let t0 = Instant::now();
        while missing_services(&self.case.names, ready)
            .map(|m| !m.is_empty())
            .unwrap_or(true)
        {
            let (_, child) = self.background.last_mut().unwrap();
            if let Some(st) = child.try_wait().unwrap() {
                panic!("`{what}` exited before it was ready: {st}");
            }
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "`{what}` never became ready"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Run every command of sh block `index`.
    fn run_block(&mut self, index: usize) {
        let block = blocks("sh").into_iter().nth(index).expect("the block");
        for line in commands(&block) {
            for part in line.split(" && ") {
                self.run_line(part.trim());
            }
        }
        for (what, mut child) in self.background.drain(..) {
            let st = child.wait().unwrap();
            assert!(st.success(), "`{what}` (in the background) failed: {st}");
        }
    }

    fn run_line(&mut self, line: &str) {
        if line.starts_with("cargo ") || line.starts_with("export RUSTC_WORKSPACE_WRAPPER=") {
            return; // builds or runs this suite, or installs into ~/.cargo (see the docs)
        }
        let (line, background) = match line.strip_suffix('&') {
            Some(l) => (l.trim(), true),
            None => (line, false),
        };
        if line.starts_with("python3 tools/cstr_device.py") {
            return self.start_device(line);
        }
        if line.starts_with('(') {
            return self.run_shell(line);
        }
        if line.contains("--chaos-device") && self.port.is_none() {
            hil_tests::device::ensure_pymodbus();
            self.port = Some(free_port());
        }
        let (program, args) = self.rewrite(line);
        let mut cmd = Command::new(&program);
        cmd.args(&args).current_dir(self.cwd());
        if let Some(dir) = &self.path_first {
            let path = std::env::var("PATH").unwrap_or_default();
            cmd.env("PATH", format!("{}:{path}", dir.display()));
        }
        let name = program.file_name().unwrap().to_string_lossy().to_string();
        let ready = match name.as_str() {
            "hil-monitor" => Some(vec![
                ServiceId::Sensor,
                ServiceId::Command,
                ServiceId::Stats,
            ]),
            "hil-controller" => Some(vec![ServiceId::Ready("controller".into())]),
            // One host's part of a stack across hosts waits for the others: started, not waited for.
            "hil" if background && args.iter().any(|a| a == "--host") => {
                let log = std::fs::File::create(self.tmp("host.log")).unwrap();
                let child = cmd
                    .stdout(log.try_clone().unwrap())
                    .stderr(log)
                    .stdin(Stdio::null())
                    .spawn()
                    .unwrap();
                self.background.push((line.to_string(), child));
                return;
            }
            "hil" if background => Some(vec![ServiceId::Ready("plant".into())]),
            _ => None,
        };
        if let Some(ready) = ready {
            let log = std::fs::File::create(self.tmp(&format!("{name}.log"))).unwrap();
            let child = cmd
                .stdout(log.try_clone().unwrap())
                .stderr(log)
                .stdin(Stdio::null())
                .spawn()
                .unwrap();
            self.background.push((line.to_string(), child));
            return self.wait_ready(line, &ready);
        }
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "README: `{line}`, run as {} {args:?}, failed ({}):\n{}{}",
            program.display(),
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

impl Drop for BlockRun {
    fn drop(&mut self) {
        for (_, c) in &mut self.background {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

#[test]
fn the_quick_start_runs_the_demo() {
    let mut b = BlockRun::new("quick");
    b.run_block(0);
    assert!(b.case.dir.join("runs/demo/report.md").is_file());
    // Twice in a row: the second run clears the first's files from runs/demo.
    b.run_block(0);
    assert!(b.case.dir.join("runs/demo/report.md").is_file());
}

#[test]
fn installing_names_the_binaries_hil_runs() {
    // Not run here (it would install into ~/.cargo); what it says must stay true: the four
    // packages exist, and they hold the binaries `hil run` starts next to `hil`.
    let b = &blocks("sh")[1];
    let line = commands(b).join(" ");
    for (package, binary) in [
        ("launch", "hil"),
        ("controller", "hil-controller"),
        ("plant", "hil-plant"),
        ("monitor", "hil-monitor"),
        ("bridge", "hil-bridge"),
    ] {
        assert!(line.contains(&format!("--path {package}")), "{line}");
        let manifest =
            std::fs::read_to_string(workspace().join(package).join("Cargo.toml")).unwrap();
        let src = workspace()
            .join(package)
            .join("src/bin")
            .join(format!("{binary}.rs"));
        assert!(
            manifest.contains(&format!("name = \"{binary}\"")) || src.is_file(),
            "{package} has no binary {binary}"
        );
    }
}

#[test]
fn one_command_runs_a_scenario_and_a_launch_file() {
    let mut b = BlockRun::new("run");
    b.run_block(3);
    let today = b.case.dir.join("runs/today");
    let md = std::fs::read_to_string(today.join("report.md")).unwrap();
    assert!(md.contains("scaled ×300 (1 ms period)"), "{md}");
}

#[test]
fn a_live_setpoint_holds_until_the_next_step_and_with_hold_for_good() {
    let mut b = BlockRun::new("setpoint");
    b.run_block(4);
    let out = b.case.dir.join("runs/setpoint");
    let sp = &json(&out.join("report.json"))["setpoints"];
    assert_eq!(sp[0]["hold"], "until_next_step", "{sp}");
    assert_eq!(sp[1]["hold"], "for_good", "{sp}");
    let rows = hil_common::trajectory::read_csv(
        &std::fs::read_to_string(out.join("trajectory.csv")).unwrap(),
    )
    .unwrap();
    // `--hold`: 4 to the end, over the 400 s step.
    assert_eq!(rows.last().unwrap().y_r, 4.0);
}

#[test]
fn each_process_by_hand_runs_a_stack() {
    let mut b = BlockRun::new("manual");
    b.run_block(8);
    assert!(b.case.dir.join("runs/manual/report.json").is_file());
}

#[test]
fn a_modbus_device_walkthrough_runs_on_the_shipped_files() {
    let mut b = BlockRun::new("hw");
    b.run_block(10);
    let out = b.case.dir.join("runs/hw");
    let r = json(&out.join("report.json"));
    // Every tick accounted for: published, or skipped after a host stall (`skip`, the
    // Modbus default); every read good, failed or out of range.
    let n = |v: &serde_json::Value| v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"));
    assert_eq!(r["end_reason"], "end-of-run", "{r}");
    assert_eq!(n(&r["samples"]) + n(&r["skipped_ticks"]), 700, "{r}");
    let m = json(&out.join("modbus.json"));
    let c = &m["counters"];
    assert_eq!(
        n(&c["good_reads"]) + n(&c["failed_reads"]) + n(&c["out_of_range_reads"]),
        n(&c["ticks"]),
        "{m}"
    );
    let rows = hil_common::trajectory::read_csv(
        &std::fs::read_to_string(out.join("trajectory.csv")).unwrap(),
    )
    .unwrap();
    let last = rows.last().unwrap();
    assert_eq!(last.y_r, 3.0);
    assert!((last.y - 3.0).abs() < 0.05, "y = {} at the end", last.y);
    // The probe example, against the same device.
    let probe = blocks("console,ignore")
        .into_iter()
        .find(|b| b[0].starts_with("$ hil probe"))
        .expect("the probe example");
    let line = probe[0].trim_start_matches("$ ");
    let (program, args) = b.rewrite(line);
    let o = Command::new(program)
        .args(&args)
        .current_dir(workspace())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let port = b.port.unwrap().to_string();
    let expected = probe[1..].join("\n").trim_end().replace("5020", &port) + "\n";
    snapbox::assert_data_eq!(String::from_utf8(o.stdout).unwrap(), expected);
}

/// Run the `console,ignore` example of the README whose command starts with `$ START` the
/// way the block's lines are run, and compare its output with the README's (`[..]`, `...`
/// for what varies); the test directory's prefix of the paths it prints is cut off.
fn console_example_prints_what_the_readme_shows(b: &BlockRun, start: &str) {
    let example = blocks("console,ignore")
        .into_iter()
        .find(|e| e[0].starts_with(&format!("$ {start}")))
        .unwrap_or_else(|| panic!("the README has no `$ {start}` example"));
    let line = example[0].trim_start_matches("$ ");
    let (program, args) = b.rewrite(line);
    let o = Command::new(program)
        .args(&args)
        .current_dir(workspace())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "`{line}`: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let prefix = format!("{}/", b.case.dir.display());
    let got = String::from_utf8(o.stdout).unwrap().replace(&prefix, "");
    let expected = example[1..].join("\n").trim_end().to_string() + "\n";
    snapbox::assert_data_eq!(got, expected);
}

#[test]
fn an_fmu_is_packed_inspected_checked_and_run() {
    let mut b = BlockRun::new("fmu");
    b.run_block(11);
    for start in ["hil fmu inspect", "hil fmu check"] {
        console_example_prints_what_the_readme_shows(&b, start);
    }
    let run = b.case.dir.join("runs/fmu");
    let r = json(&run.join("report.json"));
    assert_eq!(r["plant"]["kind"], "fmu", "{r}");
    assert_eq!(r["plant"]["model_identifier"], "hil_cstr");
    assert_eq!(r["samples"], r["expected_samples"], "{r}");
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(md.contains("## Plant: FMU"), "{md}");
    // cstr.toml records x1: a header and one row per tick.
    let csv = std::fs::read_to_string(run.join("fmu_outputs.csv")).unwrap();
    assert_eq!(
        csv.lines().count() as u64,
        1 + r["samples"].as_u64().unwrap()
    );
}

#[test]
fn a_law_designed_from_a_model_identified_on_an_fmu_tracks_and_soaks() {
    let mut b = BlockRun::new("fmuflow");
    // The FMU, packed by the previous block's first line.
    let pack = commands(&blocks("sh")[11]).remove(0);
    b.run_line(&pack);
    b.run_block(12);
    let ident = b.case.dir.join("runs/fmu-ident");
    let rep = json(&ident.join("identify.json"));
    // The live identification test's bound (tests/tests/it/identify_live.rs); 0.99 measured.
    assert!(rep["r2_prediction"].as_f64().unwrap() >= 0.95, "{rep}");
    for run in rep["runs"].as_array().expect("two live runs") {
        assert_eq!(run["expected_samples"], 900, "{run}");
        assert_eq!(run["lost_samples"], 0, "{run}");
    }
    // The design from it is stable.
    let design = commands(&blocks("sh")[12])
        .into_iter()
        .find(|l| l.starts_with("hil design"))
        .expect("the design line");
    let (program, mut args) = b.rewrite(&design);
    args.push("--json".into());
    let o = Command::new(program).args(&args).output().unwrap();
    let d: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(d["stable"], true, "{d}");
    // The tracking run's law was designed from the identified model ...
    let track = b.case.dir.join("runs/fmu-track");
    let sc = hil_common::Scenario::from_file(&track.join("scenario.toml")).unwrap();
    let coefficients = |key: &str| -> Vec<f64> {
        let v = rep[key]
            .as_array()
            .unwrap_or_else(|| panic!("{key}: {rep}"));
        v.iter().map(|c| c.as_f64().unwrap()).collect()
    };
    assert_eq!(sc.model.a, coefficients("a"));
    assert_eq!(sc.model.b, coefficients("b"));
    assert_eq!(sc.model.c, coefficients("c"));
    assert_eq!(Some(sc.model.d as u64), rep["d"].as_u64());
    // ... and it tracks: the last 30 s within 1 % of the reference, 3.
    let r = json(&track.join("report.json"));
    assert_eq!(r["plant"]["kind"], "fmu", "{r}");
    let rows = hil_common::trajectory::read_csv(
        &std::fs::read_to_string(track.join("trajectory.csv")).unwrap(),
    )
    .unwrap();
    assert_eq!(rows.len(), 600);
    for row in &rows[500..] {
        assert_eq!(row.y_r, 3.0);
        assert!((row.y - 3.0).abs() < 0.03, "y = {} at t = {}", row.y, row.t);
    }
    // The soak (3 s here): every sample accounted for, none lost, on the FMU.
    let soak = b.case.dir.join("runs/fmu-soak");
    let s = json(&soak.join("soak.json"));
    let timing = &s["timing"];
    assert_eq!(timing["samples"], s["samples"], "{s}");
    assert_eq!(timing["expected_samples"], s["samples"], "{s}");
    assert_eq!(timing["lost_samples"], 0, "{s}");
    assert!(timing["divergence"].is_null(), "{s}");
    assert_eq!(json(&soak.join("report.json"))["plant"]["kind"], "fmu");
}

#[test]
fn a_stack_across_two_hosts_is_rehearsed_on_one_machine() {
    /// Each host's iceoryx2 domain, removed also when the test fails.
    struct Domains(String);
    impl Drop for Domains {
        fn drop(&mut self) {
            for h in ["sim-pc", "target"] {
                if let Ok(n) = hil_common::services::StackNames::on_host(&self.0, h) {
                    hil_common::transport::remove_domain(&n);
                }
            }
        }
    }
    let _domains: Domains; // declared first: dropped after the block's processes
    let mut b = BlockRun::new("hosts");
    _domains = Domains(b.case.stack().to_string());
    b.run_block(14);
    let runs = b.case.dir.join("runs");
    let r = json(&runs.join("sim-pc/report.json"));
    assert_eq!(r["lost_samples"].as_u64(), Some(0), "{r:#}");
    assert!(
        r["latency"]["network_hop_us"]["command"]["count"]
            .as_u64()
            .unwrap_or(0)
            > 0,
        "{:#}",
        r["latency"]
    );
    for host in ["sim-pc", "target"] {
        assert!(runs.join(host).join("bridge.json").is_file(), "{host}");
    }
    let md = std::fs::read_to_string(runs.join("sim-pc/report.md")).unwrap();
    assert!(md.contains("## Across hosts"), "{md}");
}

#[test]
fn a_python_controller_runs_from_its_launch_file() {
    // `python3` of the launch file's command is the tests' environment, where the `hil`
    // package is installed as the README's `pip install ./python` installs it.
    let mut b = BlockRun::new("pyctl");
    let py = hil_tests::python::venv_python();
    b.path_first = Some(py.parent().unwrap().to_path_buf());
    b.run_block(13);
    let run = b.case.dir.join("runs/py-pid");
    let log = std::fs::read_to_string(run.join("controller.log")).unwrap();
    assert!(log.contains("hil-controller (python)"), "{log}");
    let r = json(&run.join("report.json"));
    assert_eq!(r["samples"].as_u64(), Some(600), "{r}");
    assert_eq!(r["lost_samples"].as_u64(), Some(0), "{r}");
}

#[test]
fn a_soak_runs_shortened() {
    let mut b = BlockRun::new("soak");
    b.run_block(15);
    let d = b.case.dir.join("runs/soak-2h");
    for f in ["soak.md", "soak.json", "soak.svg", "report.json"] {
        assert!(d.join(f).is_file(), "{f}");
    }
}

#[test]
fn identification_offline_live_and_from_records_feeds_the_design() {
    let mut b = BlockRun::new("ident");
    b.run_block(17);
    assert!(b.case.dir.join("runs/ident-rec/model.toml").is_file());
    // The record of the live experiment, validated on its validation run: the live
    // identification test's bound (0.9926 measured at ×300 with the whole scenario).
    let rec = json(&b.case.dir.join("runs/ident-rec/identify.json"));
    assert!(rec["r2_prediction"].as_f64().unwrap() >= 0.95, "{rec}");
    // The offline model passes one step ahead and is flagged for its free run (−7.2057).
    let offline = json(&b.case.dir.join("runs/ident/identify.json"));
    assert_eq!(
        offline["failed_validations"],
        serde_json::json!(["free_run"])
    );
}

#[test]
fn identification_through_a_launch_file_runs_on_the_device() {
    // As written: `--out runs/ident-hw` relative, from the test's directory (a relative
    // OUT once made the generated launch files name OUT/OUT/estimation-scenario.toml).
    let mut b = BlockRun::new("identhw");
    b.as_written = true;
    b.run_block(18);
    let rep = json(&b.case.dir.join("runs/ident-hw/identify.json"));
    assert_eq!(rep["runs"].as_array().map(Vec::len), Some(2), "{rep}");
    // Its runs are on the test's stack (the launch file's `hw`, overridden), not `identify`.
    let log =
        std::fs::read_to_string(b.case.dir.join("runs/ident-hw/estimation/plant.log")).unwrap();
    assert!(
        log.contains(&format!("stack `{}`", b.case.stack())),
        "{log}"
    );
}

#[test]
fn the_paper_is_regenerated() {
    let mut b = BlockRun::new("paper");
    b.run_block(2);
    let d = b.case.dir.join("runs/paper");
    for f in [
        "paper.md",
        "paper.html",
        "fig4-uhpc.svg",
        "fig6-ny18.svg",
        "fig9.svg",
        "static-curve.svg",
        "identification.svg",
    ] {
        assert!(d.join(f).is_file(), "{f}");
    }
}

/// The quick start's run, and a copy of it cut short (`runs/killed`), for the record blocks.
fn with_a_recorded_demo(b: &mut BlockRun) {
    b.run_block(0);
    let demo = b.case.dir.join("runs/demo");
    let killed = b.case.dir.join("runs/killed");
    std::fs::create_dir_all(&killed).unwrap();
    let bin = std::fs::read(demo.join("samples.bin")).unwrap();
    std::fs::write(killed.join("samples.bin"), &bin[..bin.len() - 7]).unwrap();
}

#[test]
fn a_run_exports_to_mcap_and_a_cut_one_is_salvaged() {
    let mut b = BlockRun::new("export");
    with_a_recorded_demo(&mut b);
    b.run_block(5);
    assert!(b.case.dir.join("runs/demo/samples.mcap").is_file());
    assert!(b.case.dir.join("runs/part.mcap").is_file());
}

#[test]
fn a_replayed_run_is_recorded_again() {
    let mut b = BlockRun::new("replay");
    with_a_recorded_demo(&mut b);
    b.run_block(6);
    let a = std::fs::read_to_string(b.case.dir.join("runs/demo/trajectory.csv")).unwrap();
    let again = std::fs::read_to_string(b.case.dir.join("runs/again/trajectory.csv")).unwrap();
    assert!(a == again, "the replayed trajectory differs");
}

#[test]
fn a_controller_under_test_answers_the_recorded_demo_identically() {
    let mut b = BlockRun::new("cut");
    with_a_recorded_demo(&mut b);
    b.run_block(7);
    let j = json(&b.case.dir.join("runs/cut/comparison.json"));
    assert_eq!(
        j["commands"]["compared"], j["replayed"]["sensor_samples"],
        "{j}"
    );
    assert_eq!(j["commands"]["beyond_tolerance"], 0, "{j}");
    assert_eq!(j["commands"]["max_abs_u_diff"], 0.0, "{j}");
}

#[test]
fn the_watchers_list_and_snapshot_a_running_stack() {
    // The block's commands against a stack of the test's own, started in the background;
    // `hil top` without `--once` is interactive (tests/tests/it/watch.rs drives it in tmux).
    // At ×30 the run lasts 20 s, longer than the block however loaded the host (each
    // `hil ls` may wait 1.5 s for the stacks of other tests; at ×100 the 6 s run could end
    // before `hil top --once` looked); it is interrupted once the block is done.
    let mut b = BlockRun::new("watch");
    b.run_line("hil run scenarios/fig4.toml --time-scale 30 --stack demo --out runs/watched &");
    let block = blocks("sh").into_iter().nth(9).expect("the block");
    for line in commands(&block) {
        if line.starts_with("hil top") && !line.contains("--once") {
            continue;
        }
        b.run_line(&line);
    }
    for (what, mut child) in b.background.drain(..) {
        // SAFETY: kill(2) on our own child, not yet waited for.
        unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
        let st = child.wait().unwrap();
        assert!(
            st.success() || st.code() == Some(128 + libc::SIGINT),
            "`{what}` (in the background) failed: {st}"
        );
    }
}

#[test]
fn a_chaos_soak_runs_shortened() {
    let mut b = BlockRun::new("chaos");
    b.run_block(16);
    let d = b.case.dir.join("runs/chaos");
    assert!(json(&d.join("soak.json"))["chaos"].is_object());
    // The Modbus line: the soak ran the device itself.
    let hw = json(&b.case.dir.join("runs/chaos-hw/soak.json"));
    assert!(
        hw["chaos"]["link"]["device_starts"].as_u64() >= Some(1),
        "{hw}"
    );
}

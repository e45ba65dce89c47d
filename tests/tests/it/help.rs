//! What `--help` and the errors tell a new user (issue #26), against the README: the
//! bridge's peer timeout, the laws of `hil design`, the default stack of `hil run`, the
//! five binaries a missing one asks to install.

use std::process::Command;

use hil_tests::{StackDir, bin, workspace};

fn stdout_of(name: &str, args: &[&str]) -> String {
    let o = Command::new(bin(name)).args(args).output().unwrap();
    assert!(o.status.success(), "{name} {args:?}: {}", o.status);
    String::from_utf8(o.stdout).unwrap()
}

fn readme() -> String {
    std::fs::read_to_string(workspace().join("README.md")).unwrap()
}

/// The `[default: …]` of `flag` in a clap help text.
fn default_of(help: &str, flag: &str) -> String {
    let at = help
        .find(&format!("{flag} "))
        .unwrap_or_else(|| panic!("no {flag} in\n{help}"));
    let rest = &help[at..];
    let d = rest.find("[default: ").expect("a default") + "[default: ".len();
    rest[d..d + rest[d..].find(']').unwrap()].to_string()
}

#[test]
fn the_bridge_help_and_the_readme_give_one_peer_timeout() {
    let help = stdout_of("hil-bridge", &["--help"]);
    let flag: f64 = default_of(&help, "--peer-timeout-s").parse().unwrap();
    let text = readme();
    let key = "`peer_timeout_s` (default ";
    let at = text.find(key).expect("the README names the default") + key.len();
    let readme_s: f64 = text[at..].split(' ').next().unwrap().parse().unwrap();
    assert_eq!(flag, readme_s, "hil-bridge --help against the README");
    assert_eq!(flag, hil_common::launchfile::DEFAULT_PEER_TIMEOUT_S);
}

#[test]
fn design_help_lists_the_laws_and_the_flags_each_takes() {
    for args in [&["design", "--help"][..], &["design", "-h"][..]] {
        let help = stdout_of("hil", args);
        for law in [
            "uhpc --ny N --lambda X",
            "gpc --ny N [--nu N] --lambda X",
            "gmv --lambda X",
            "mv",
            "pid [--kp --ki --kd --tf --lambda]",
        ] {
            assert!(
                help.contains(law),
                "{args:?} does not list `{law}`:\n{help}"
            );
        }
    }
}

#[test]
fn run_help_names_the_default_stack() {
    let help = stdout_of("hil", &["run", "--help"]);
    let at = help.find("--stack <STACK>").expect("--stack");
    let line = &help[at..at + help[at..].find("\n\n").unwrap_or(help.len() - at)];
    assert!(line.contains("default") && line.contains("`hil`"), "{line}");
}

#[test]
fn a_missing_binary_asks_for_the_five_the_readme_installs() {
    // `hil` alone in a directory, as `cargo install --path launch` alone leaves it.
    let case = StackDir::new("hp", "alone");
    let lone = case.dir.join("hil");
    std::fs::copy(bin("hil"), &lone).unwrap();
    let o = Command::new(&lone)
        .args([
            "run",
            "scenarios/fig4.toml",
            "--lockstep",
            "--stack",
            case.stack(),
            "--out",
        ])
        .arg(case.dir.join("run"))
        .current_dir(workspace())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("does not exist"), "{err}");
    assert!(
        err.contains("install all five") && err.contains("monitor and bridge"),
        "{err}"
    );
    let text = readme();
    for krate in ["launch", "controller", "plant", "monitor", "bridge"] {
        assert!(
            text.contains(&format!("cargo install --locked --path {krate}")),
            "the README installs {krate}"
        );
    }
    assert!(!case.dir.join("run").exists(), "nothing started");
}

//! A run directory that fills up, vanishes or is read-only: the loop runs to the end, the
//! monitor records on in memory, writes what fits (the report first) and exits with the
//! documented code (3 out of space, 4 not writable); `hil run` says which file failed with
//! the OS error, prints the monitor's last stderr lines and exits with the same code.
//!
//! The full-disk and read-only cases mount a tmpfs (root only); they are skipped with a
//! message where `mount` is not permitted.

use hil_common::exit_code::{OUT_OF_SPACE, OUTPUT_UNWRITABLE};
use hil_tests::{StackDir, bin};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A tmpfs mounted on a directory for the test; unmounted on drop (also after a failure).
struct Tmpfs(PathBuf);

impl Tmpfs {
    /// Mount a tmpfs of `size` (`200k`) with `opts` on `dir`; `None` where mount is refused.
    fn mount(dir: &Path, size: &str, opts: &str) -> Option<Self> {
        std::fs::create_dir_all(dir).unwrap();
        let o = format!("size={size}{opts}");
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &o, "tmpfs", dir.to_str().unwrap()])
            .output()
            .ok()?;
        if !out.status.success() {
            eprintln!(
                "skipped: cannot mount a tmpfs on {} ({}): this test needs root",
                dir.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            );
            return None;
        }
        Some(Self(dir.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let ok = Command::new("umount")
            .arg(&self.0)
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            // A process of the test may still hold a file: detach it now, freed when closed.
            let _ = Command::new("umount").arg("-l").arg(&self.0).status();
        }
    }
}

fn hil_run(sd: &StackDir, scenario: &Path, out: &Path) -> std::process::Child {
    Command::new(bin("hil"))
        .args(["run", scenario.to_str().unwrap(), "--time-scale", "100"])
        .args(["--stack", sd.stack(), "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait(child: std::process::Child, limit: Duration) -> Output {
    let t0 = Instant::now();
    let mut child = child;
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("hil run did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn no_panic(stderr: &str) {
    assert!(!stderr.contains("panicked"), "a panic: {stderr}");
}

#[test]
fn a_full_disk_keeps_the_report_and_exits_out_of_space() {
    let sd = StackDir::new("o", "full");
    let scenario = sd.fig4_scenario(2000, "");
    let Some(mnt) = Tmpfs::mount(&sd.dir.join("mnt"), "200k", "") else {
        return;
    };
    let out = mnt.0.join("run");
    let o = wait(hil_run(&sd, &scenario, &out), Duration::from_secs(120));
    let (stdout, stderr) = (text(&o.stdout), text(&o.stderr));
    no_panic(&stderr);
    assert_eq!(
        o.status.code(),
        Some(i32::from(OUT_OF_SPACE)),
        "{stdout}\n{stderr}"
    );
    // hil run names the file and the OS error, and shows the monitor's own words.
    let bin_path = out.join("samples.bin");
    assert!(
        stderr.contains(&format!(
            "cannot write {}: No space left on device",
            bin_path.display()
        )),
        "{stderr}"
    );
    assert!(stderr.contains("of monitor's stderr"), "{stderr}");
    assert!(stderr.contains("output lost (exit 3)"), "{stderr}");

    // The report was written, and is complete: every record received was written or is
    // counted as not written, and so is every row.
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert!(out.join("report.md").is_file());
    assert!(!out.join(".report-reserve").exists());
    assert_eq!(report["end_reason"], "end-of-run", "{report}");
    let errors = report["output_errors"].as_array().unwrap();
    let of = |file: &str| {
        errors
            .iter()
            .find(|e| e["file"] == file)
            .unwrap_or_else(|| panic!("no output error for {file}: {errors:?}"))
    };
    let received: u64 = report["services"]
        .as_object()
        .unwrap()
        .values()
        .map(|s| s["received"].as_u64().unwrap())
        .sum();
    let bin_err = of("samples.bin");
    assert_eq!(bin_err["out_of_space"], true);
    let (before, after) = (
        bin_err["items_before"].as_u64().unwrap(),
        bin_err["items_not_written"].as_u64().unwrap(),
    );
    assert!(before > 0 && after > 0, "{bin_err}");
    assert_eq!(before + after, received, "{bin_err}");
    let csv_err = of("trajectory.csv");
    assert_eq!(
        csv_err["items_before"].as_u64().unwrap() + csv_err["items_not_written"].as_u64().unwrap(),
        report["samples"].as_u64().unwrap(),
        "{csv_err}"
    );
    // What was written reads back up to the cut.
    let recs: Vec<_> = hil_monitor::record::RecordReader::open(&bin_path)
        .unwrap()
        .take_while(Result::is_ok)
        .collect();
    assert!(
        !recs.is_empty() && (recs.len() as u64) < before,
        "{}",
        recs.len()
    );
    // The loop itself ran the whole scenario.
    assert!(
        stdout.contains("controller (pid") && stdout.contains("plant (pid"),
        "{stdout}"
    );
    assert!(stdout.contains(": exit 0, log"), "{stdout}");
}

#[test]
fn a_run_directory_removed_mid_run_exits_unwritable() {
    let sd = StackDir::new("o", "gone");
    let scenario = sd.fig4_scenario(2000, "");
    let out = sd.dir.join("run");
    let child = hil_run(&sd, &scenario, &out);
    // The run lasts 6 s (2000 ticks of 3 ms); remove the directory while it goes.
    let t0 = Instant::now();
    while !out.join("samples.bin").is_file() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(500));
    std::fs::remove_dir_all(&out).unwrap();
    let o = wait(child, Duration::from_secs(120));
    let stderr = text(&o.stderr);
    no_panic(&stderr);
    assert_eq!(
        o.status.code(),
        Some(i32::from(OUTPUT_UNWRITABLE)),
        "{}\n{stderr}",
        text(&o.stdout)
    );
    let report = out.join("report.json");
    assert!(
        stderr.contains(&format!(
            "cannot write {}: No such file or directory",
            report.display()
        )),
        "{stderr}"
    );
    // The monitor's summary (all ticks counted in memory) reached hil run's tail.
    assert!(stderr.contains("of monitor's stderr"), "{stderr}");
}

#[test]
fn a_read_only_run_directory_is_refused_by_the_monitor_with_exit_4() {
    let sd = StackDir::new("o", "ro");
    let scenario = sd.fig4_scenario(10, "");
    let Some(mnt) = Tmpfs::mount(&sd.dir.join("ro"), "64k", ",ro") else {
        return;
    };
    let out = mnt.0.join("run");
    let o = Command::new(bin("hil-monitor"))
        .args([
            "--scenario",
            scenario.to_str().unwrap(),
            "--stack",
            sd.stack(),
        ])
        .args(["--out", out.to_str().unwrap(), "--time-scale", "100"])
        .output()
        .unwrap();
    let stderr = text(&o.stderr);
    no_panic(&stderr);
    assert_eq!(
        o.status.code(),
        Some(i32::from(OUTPUT_UNWRITABLE)),
        "{stderr}"
    );
    assert!(
        stderr.contains(&out.display().to_string()) && stderr.contains("Read-only file system"),
        "{stderr}"
    );
}

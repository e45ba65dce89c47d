//! The outcome of a run, read back from its `report.json` once every process has ended: the
//! one summary line `hil run` ends with (and `hil soak`, through [`summary_line`]), the
//! progress line's last state, which shows the same figures, and the check that fails a run
//! whose ticks had too few good sensor samples (`failed_check`, see
//! `hil_monitor::good_samples`).
//!
//! ```text
//! hil run: 700/700 samples · lost 0 · misses 3 (1 plant late, 2 command late) · watchdog trips 0 · not diverged · ISE 87.6444 · report runs/demo/report.md
//! ```

use std::path::{Path, PathBuf};

use serde_json::Value;

/// What a finished run's report says, as the summary shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Complete rows (ticks with both sensor sample and command), samples.
    pub samples: u64,
    /// Samples the scenario asked for.
    pub expected: u64,
    /// Samples lost in sequence gaps, all services.
    pub lost: u64,
    /// Deadline misses, all causes.
    pub misses: u64,
    /// Misses because the plant was late.
    pub plant_late: u64,
    /// Misses because no valid command had been sent by the deadline.
    pub command_late: u64,
    /// Watchdog trips seen in the record.
    pub trips: u64,
    /// Sensor samples with a quality bit set (a failed read, out of range, diverged).
    pub bad_quality: u64,
    /// Time of the first diverged sample, s (`None`: the plant stayed in range).
    pub diverged_at_s: Option<f64>,
    /// Σ e(k)² over the complete rows, e = y_r − y (eq 33; units of y²).
    pub ise: f64,
    /// Why the run fails although it ended (`report.json` `failed_check`).
    pub failed_check: Option<String>,
    /// The plant's own account of its field link, for a Modbus plant (`report.json`
    /// `plant`, merged from `modbus.json`): device, reads and the last error, one line.
    pub field_link: Option<String>,
    /// `report.md` of the run.
    pub report: PathBuf,
}

fn count(v: &Value, path: &str) -> u64 {
    path.split('.').fold(v, |x, p| &x[p]).as_u64().unwrap_or(0)
}

impl Outcome {
    /// From `report.json` (`report` names the report: the run directory's `report.md`);
    /// `None` when it is not a report.
    pub fn from_json(v: &Value, report: PathBuf) -> Option<Self> {
        v.get("expected_samples")?.as_u64()?;
        let plant = &v["plant"];
        let field_link = (plant["kind"] == "modbus").then(|| {
            format!(
                "the plant is the Modbus device {}: {} good reads, {} failed, {} out of range in {} ticks; {} connects, {} failed connects, {} timeouts; last error: {}",
                plant["device"].as_str().unwrap_or("?"),
                count(plant, "counters.good_reads"),
                count(plant, "counters.failed_reads"),
                count(plant, "counters.out_of_range_reads"),
                count(plant, "counters.ticks"),
                count(plant, "link.connects"),
                count(plant, "link.failed_connects"),
                count(plant, "link.timeouts"),
                plant["counters"]["last_error"].as_str().unwrap_or("none"),
            )
        });
        Some(Self {
            samples: count(v, "samples"),
            expected: count(v, "expected_samples"),
            lost: count(v, "lost_samples"),
            misses: count(v, "deadline_misses"),
            plant_late: count(v, "deadline_misses_by_cause.plant_late"),
            command_late: count(v, "deadline_misses_by_cause.command_late"),
            trips: count(v, "watchdog_trips_by_cause.trips"),
            bad_quality: count(v, "bad_quality_samples"),
            diverged_at_s: v["diverged_at_s"].as_f64(),
            ise: v["indices"]["ise"].as_f64().unwrap_or(f64::NAN),
            failed_check: v["failed_check"].as_str().map(str::to_string),
            field_link,
            report,
        })
    }

    /// The outcome of the run in `dir` (its `report.json`); `None` without a readable one.
    pub fn read(dir: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(dir.join("report.json")).ok()?;
        let v: Value = serde_json::from_str(&text).ok()?;
        Self::from_json(&v, dir.join("report.md"))
    }

    /// The figures after the sample count, as both the summary and the progress line's last
    /// state show them: `lost 0 · misses 3 (1 plant late, 2 command late) · watchdog trips
    /// 0 · not diverged · ISE 87.6444` (and the bad-quality samples when there were any).
    pub fn figures(&self) -> String {
        let bad = if self.bad_quality > 0 {
            format!(" · bad-quality samples {}", self.bad_quality)
        } else {
            String::new()
        };
        format!(
            "lost {} · misses {} ({} plant late, {} command late) · watchdog trips {}{bad} · {} · ISE {:.4}",
            self.lost,
            self.misses,
            self.plant_late,
            self.command_late,
            self.trips,
            match self.diverged_at_s {
                Some(t) => format!("diverged at {t} s"),
                None => "not diverged".into(),
            },
            self.ise
        )
    }

    /// The summary line of `verb` (`hil run`, `hil soak`): samples of expected, the
    /// [`Self::figures`], the report's path.
    pub fn line(&self, verb: &str) -> String {
        format!(
            "{verb}: {}/{} samples · {} · report {}",
            self.samples,
            self.expected,
            self.figures(),
            self.report.display()
        )
    }

    /// Why the run fails although it ended, one line: the report's `failed_check`, and for
    /// a Modbus plant what its field link did. `None` when it passed.
    pub fn failure(&self) -> Option<String> {
        let why = self.failed_check.as_ref()?;
        Some(match &self.field_link {
            Some(link) => format!("the run fails: {why}; {link}"),
            None => format!("the run fails: {why}"),
        })
    }
}

/// The summary line of `verb` for the run directory `dir`: [`Outcome::line`], or, without
/// a report, a line that says so and where to look. `hil soak` ends with it.
pub fn summary_line(verb: &str, dir: &Path) -> String {
    match Outcome::read(dir) {
        Some(o) => o.line(verb),
        None => format!(
            "{verb}: no report was written, so the outcome is unknown (see {})",
            dir.join("monitor.log").display()
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(extra: Value) -> Value {
        let mut v = serde_json::json!({
            "samples": 698, "expected_samples": 700, "lost_samples": 2,
            "deadline_misses": 3,
            "deadline_misses_by_cause": {"plant_late": 1, "command_late": 2},
            "watchdog_trips_by_cause": {"trips": 1},
            "bad_quality_samples": 0, "diverged_at_s": null,
            "indices": {"ise": 87.64441},
            "failed_check": null,
        });
        for (k, x) in extra.as_object().unwrap() {
            v[k] = x.clone();
        }
        v
    }

    #[test]
    fn the_summary_names_every_figure_and_the_report() {
        let o = Outcome::from_json(&report(serde_json::json!({})), "runs/demo/report.md".into())
            .unwrap();
        assert_eq!(
            o.line("hil run"),
            "hil run: 698/700 samples · lost 2 · misses 3 (1 plant late, 2 command late) · watchdog trips 1 · not diverged · ISE 87.6444 · report runs/demo/report.md"
        );
        assert_eq!(o.failure(), None);
        let d = Outcome::from_json(
            &report(serde_json::json!({"diverged_at_s": 123.3, "bad_quality_samples": 4})),
            "r.md".into(),
        )
        .unwrap();
        assert!(
            d.figures().ends_with(
                "watchdog trips 1 · bad-quality samples 4 · diverged at 123.3 s · ISE 87.6444"
            ),
            "{}",
            d.figures()
        );
        assert!(Outcome::from_json(&serde_json::json!({"x": 1}), "r.md".into()).is_none());
    }

    #[test]
    fn a_failed_check_is_one_line_with_the_field_link() {
        let v = report(serde_json::json!({
            "failed_check": "only 0 of 700 ticks (0.0 %) had a good sensor sample",
            "plant": {"kind": "modbus", "device": "127.0.0.1:5020",
                "counters": {"ticks": 700, "good_reads": 0, "failed_reads": 700, "out_of_range_reads": 0,
                             "last_error": "k = 699: connection refused"},
                "link": {"connects": 0, "failed_connects": 12, "timeouts": 0}},
        }));
        let o = Outcome::from_json(&v, "r.md".into()).unwrap();
        let why = o.failure().unwrap();
        assert_eq!(
            why,
            "the run fails: only 0 of 700 ticks (0.0 %) had a good sensor sample; the plant is the Modbus device 127.0.0.1:5020: 0 good reads, 700 failed, 0 out of range in 700 ticks; 0 connects, 12 failed connects, 0 timeouts; last error: k = 699: connection refused"
        );
        assert!(!why.contains('\n'));
    }

    #[test]
    fn without_a_report_the_line_says_where_to_look() {
        let d = std::env::temp_dir().join(format!("hil-outcome-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let line = summary_line("hil soak", &d);
        assert!(
            line.starts_with("hil soak: no report was written") && line.contains("monitor.log"),
            "{line}"
        );
        std::fs::write(
            d.join("report.json"),
            report(serde_json::json!({})).to_string(),
        )
        .unwrap();
        assert!(summary_line("hil soak", &d).starts_with("hil soak: 698/700 samples · lost 2"));
        std::fs::remove_dir_all(&d).unwrap();
    }
}

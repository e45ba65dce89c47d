//! `hil top --once` without `--json`: one snapshot as plain text, the sections of the live
//! view in the same order and with the same column headers (header line, processes, loop
//! counters, what the view received, latency percentiles), columns aligned, no chart.
//! Pure: the text is the only output.

use super::render::{
    LATENCY_HEADER, PROCESS_HEADER, counter_lines, header, latency_rows, process_cells,
};
use super::state::Snapshot;

/// `rows` as columns separated by two spaces, each as wide as its widest cell (widths in
/// characters), trailing blanks trimmed.
fn columns(rows: &[Vec<String>]) -> String {
    let n = rows.iter().map(Vec::len).max().unwrap_or(0);
    let width: Vec<usize> = (0..n)
        .map(|i| {
            rows.iter()
                .filter_map(|r| r.get(i))
                .map(|c| c.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for r in rows {
        let line: Vec<String> = r
            .iter()
            .zip(&width)
            .map(|(c, w)| format!("{c:<w$}"))
            .collect();
        out.push_str(line.join("  ").trim_end());
        out.push('\n');
    }
    out
}

/// The snapshot as text, ending with a newline.
pub fn snapshot_text(s: &Snapshot) -> String {
    let mut out = header(s, false);
    out.push_str("\n\nprocesses\n");
    let mut procs = vec![PROCESS_HEADER.iter().map(|h| h.to_string()).collect()];
    procs.extend(s.processes.iter().map(process_cells));
    if s.processes.is_empty() {
        procs.push(vec!["(no process of the loop seen)".to_string()]);
    }
    out.push_str(&columns(&procs));
    out.push('\n');
    for l in counter_lines(s) {
        out.push_str(&l);
        out.push('\n');
    }
    out.push_str(&format!(
        "\nlatency: last {} s | since start\n",
        s.latency_us.window_s
    ));
    let mut lat = vec![LATENCY_HEADER.iter().map(|h| h.to_string()).collect()];
    lat.extend(latency_rows(s));
    out.push_str(&columns(&lat));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::watch::procfs::ProcReading;
    use crate::watch::state::{NodeSeen, ProcState, StackMeta, StackView};

    #[test]
    fn the_text_has_every_section_with_its_headers() {
        let meta = StackMeta {
            stack: "demo".into(),
            time_mode: "scaled".into(),
            time_scale: Some(30.0),
            period_s: Some(0.01),
            law: Some("uhpc".into()),
            ticks_expected: Some(2000),
            ..StackMeta::default()
        };
        let mut v = StackView::new(meta, 10);
        let node = |role: &str, pid| NodeSeen {
            role: role.into(),
            pid,
            state: ProcState::Alive,
        };
        let none: Option<ProcReading> = None;
        v.update_processes(
            &[
                (node("plant", 17903), none),
                (node("monitor", 17900), none),
                (node("controller", 17901), none),
            ],
            1_000_000_000,
        );
        let text = snapshot_text(&v.snapshot(2_000_000_000));
        let lines: Vec<&str> = text.lines().collect();
        assert!(
            lines[0]
                .starts_with("stack demo · scaled ×30 (10.0 ms period) · law uhpc · tick 0/2000"),
            "{text}"
        );
        let at = |head: &str| {
            lines
                .iter()
                .position(|l| l.starts_with(head))
                .unwrap_or_else(|| panic!("no line `{head}…`:\n{text}"))
        };
        // The process table: its header, then the loop's processes in the view's order.
        let p = at("process ");
        for h in PROCESS_HEADER {
            assert!(lines[p].contains(h), "{h}: {}", lines[p]);
        }
        assert!(lines[p + 1].starts_with("monitor ") && lines[p + 1].contains("17900"));
        assert!(lines[p + 2].starts_with("controller ") && lines[p + 2].contains("alive"));
        assert!(lines[p + 3].starts_with("plant "));
        // Columns line up: every row's pid starts where the header's does.
        let col = lines[p].find("pid").unwrap();
        assert_eq!(lines[p + 1].find("17900"), Some(col), "{text}");
        // The counters, then the latency table with its header.
        assert!(lines[at("misses ")].contains("watchdog trips 0"));
        assert!(lines[at("this view: ")].contains("missed"));
        assert!(lines[at("latency: last 10 s")].ends_with("since start"));
        let l = at("latency µs");
        for h in LATENCY_HEADER {
            assert!(lines[l].contains(h), "{h}: {}", lines[l]);
        }
        for (i, name) in ["sensor→command", "control law", "tick lateness"]
            .iter()
            .enumerate()
        {
            assert!(lines[l + 1 + i].starts_with(name), "{text}");
        }
    }
}

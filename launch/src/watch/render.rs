//! Drawing one [`Snapshot`] with ratatui: header, processes, loop counters, latency
//! percentiles, the chart of y, y_r and u, and the key line. Pure: the frame is the only
//! output, so a `TestBackend` shows exactly what a terminal would. The cells and lines are
//! public: `hil top --once` prints the same ones as text ([`super::text`]).

use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{
    Axis, Block, Borders, Chart, Clear, Dataset, GraphType, Paragraph, Row, Table,
};

use super::app::App;
use super::state::{ProcState, ProcessRow, Snapshot};
use super::window::WindowedSummary;
use hil_common::histogram::Summary;

/// The header line: stack, time mode, law, ticks.
pub fn header(s: &Snapshot, paused: bool) -> String {
    let m = &s.meta;
    let mode = match (m.time_mode.as_str(), m.time_scale, m.period_s) {
        ("scaled", Some(n), Some(p)) => format!("scaled ×{n} ({} ms period)", fmt_num(p * 1e3)),
        ("real-time", _, Some(p)) => format!("real time ({} s period)", fmt_num(p)),
        (other, _, _) => other.to_string(),
    };
    let ticks = match m.ticks_expected {
        Some(n) => format!("tick {}/{n}", s.ticks_done),
        None => format!("tick {}", s.ticks_done),
    };
    format!(
        "stack {} · {mode} · law {} · {ticks}{}{}",
        m.stack,
        m.law.as_deref().unwrap_or("?"),
        if s.ended { " · run ended" } else { "" },
        if paused { " · PAUSED" } else { "" }
    )
}

fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn opt<T>(v: Option<T>, f: impl Fn(T) -> String) -> String {
    v.map(f).unwrap_or_else(|| "-".into())
}

fn state_text(s: ProcState) -> &'static str {
    match s {
        ProcState::Alive => "alive",
        ProcState::Dead => "DEAD",
        ProcState::Gone => "gone",
    }
}

/// Column headers of the process table.
pub const PROCESS_HEADER: [&str; 10] = [
    "process",
    "pid",
    "state",
    "restarts",
    "cpu %",
    "rss MiB",
    "iterations",
    "iter/s",
    "rejected",
    "lost",
];

/// Column headers of the latency table (window percentiles, then since start), µs.
pub const LATENCY_HEADER: [&str; 10] = [
    "latency µs",
    "p50",
    "p90",
    "p99",
    "p99.9",
    "max",
    "all p50",
    "all p99",
    "all max",
    "count",
];

/// One row of the process table, under [`PROCESS_HEADER`] (`-` for what is not known).
pub fn process_cells(p: &ProcessRow) -> Vec<String> {
    vec![
        p.role.clone(),
        p.pid.to_string(),
        state_text(p.state).into(),
        p.restarts.to_string(),
        opt(p.cpu_pct, |v| format!("{v:.1}")),
        opt(p.rss_kib, |v| format!("{:.1}", v as f64 / 1024.0)),
        opt(p.iterations, |v| v.to_string()),
        opt(p.iterations_per_s, |v| format!("{v:.0}")),
        opt(p.rejected_inputs, |v| v.to_string()),
        opt(p.lost_inputs, |v| v.to_string()),
    ]
}

/// The loop's counters by cause, and what the view itself received.
pub fn counter_lines(s: &Snapshot) -> [String; 2] {
    let c = &s.counters;
    let v = &s.view;
    [
        format!(
            "misses {} (plant late {}, command late {}) · watchdog trips {} · stale {} · rejected {} · lost {} · host stalls {}",
            c.deadline_misses,
            c.misses_plant_late,
            c.misses_command_late,
            c.watchdog_trips,
            c.stale_commands,
            c.rejected_inputs,
            c.lost_inputs,
            c.host_stalls
        ),
        format!(
            "this view: {} sensor, {} command, {} stats samples received, {} missed",
            v.sensors, v.commands, v.stats, v.missed
        ),
    ]
}

/// The three rows of the latency table, under [`LATENCY_HEADER`].
pub fn latency_rows(s: &Snapshot) -> [Vec<String>; 3] {
    let l = &s.latency_us;
    [
        latency_cells("sensor→command", &l.sensor_to_command),
        latency_cells("control law", &l.control_law),
        latency_cells("tick lateness", &l.tick_lateness),
    ]
}

/// One latency row: name, window p50/p90/p99/p99.9/max, since-start p99/max/count, µs.
pub fn latency_cells(name: &str, l: &WindowedSummary) -> Vec<String> {
    let w: &Summary = &l.window;
    let t: &Summary = &l.total;
    vec![
        name.into(),
        fmt_num(w.p50),
        fmt_num(w.p90),
        fmt_num(w.p99),
        fmt_num(w.p999),
        fmt_num(w.max),
        fmt_num(t.p50),
        fmt_num(t.p99),
        fmt_num(t.max),
        t.count.to_string(),
    ]
}

/// Draw the whole view of `snap` into `f`.
pub fn draw(f: &mut Frame, app: &App, snap: &Snapshot) {
    let n_proc = snap.processes.len().max(1) as u16;
    let [head, procs, counters, lat, chart, keys] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(n_proc + 3),
        Constraint::Length(2),
        Constraint::Length(6),
        Constraint::Min(6),
        Constraint::Length(1),
    ])
    .areas(f.area());
    f.render_widget(
        Paragraph::new(header(snap, app.paused)).style(Style::new().add_modifier(Modifier::BOLD)),
        head,
    );
    draw_processes(f, snap, procs);
    f.render_widget(
        Paragraph::new(counter_lines(snap).map(Line::from).to_vec()),
        counters,
    );
    draw_latency(f, snap, lat);
    draw_chart(f, snap, chart);
    let key_line = match &app.input {
        Some(t) => format!("new setpoint: {t}_   (Enter sends, Esc cancels)"),
        None => {
            let sp = opt(snap.last.map(|p| p.y_r), |v| format!("{v}"));
            let msg = app
                .message
                .as_deref()
                .map(|m| format!(" · {m}"))
                .unwrap_or_default();
            format!(
                "setpoint y_r = {sp} · q quit · p pause · tab next stack · s setpoint · ? help{msg}"
            )
        }
    };
    f.render_widget(Paragraph::new(key_line), keys);
    if app.help {
        draw_help(f);
    }
}

fn draw_processes(f: &mut Frame, snap: &Snapshot, area: Rect) {
    let rows = snap.processes.iter().map(|p| Row::new(process_cells(p)));
    let widths = [
        Constraint::Length(14),
        Constraint::Length(8),
        Constraint::Length(6),
        Constraint::Length(8),
        Constraint::Length(6),
        Constraint::Length(8),
        Constraint::Length(10),
        Constraint::Length(8),
        Constraint::Length(9),
        Constraint::Length(6),
    ];
    let t = Table::new(rows, widths)
        .header(Row::new(PROCESS_HEADER).style(Style::new().add_modifier(Modifier::BOLD)))
        .block(Block::new().borders(Borders::TOP).title(" processes "));
    f.render_widget(t, area);
}

fn draw_latency(f: &mut Frame, snap: &Snapshot, area: Rect) {
    let l = &snap.latency_us;
    let rows = latency_rows(snap).into_iter().map(Row::new);
    let widths = [
        Constraint::Length(15),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(9),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(8),
    ];
    let t = Table::new(rows, widths)
        .header(Row::new(LATENCY_HEADER).style(Style::new().add_modifier(Modifier::BOLD)))
        .block(
            Block::new()
                .borders(Borders::TOP)
                .title(format!(" latency: last {} s | since start ", l.window_s)),
        );
    f.render_widget(t, area);
}

fn draw_chart(f: &mut Frame, snap: &Snapshot, area: Rect) {
    let pts = &snap.chart;
    let y: Vec<(f64, f64)> = pts.iter().map(|p| (p.t, p.y)).collect();
    let yr: Vec<(f64, f64)> = pts.iter().map(|p| (p.t, p.y_r)).collect();
    let u: Vec<(f64, f64)> = pts.iter().map(|p| (p.t, p.u)).collect();
    let (t0, t1) = match (pts.first(), pts.last()) {
        (Some(a), Some(b)) if b.t > a.t => (a.t, b.t),
        (Some(a), _) => (a.t, a.t + 1.0),
        _ => (0.0, 1.0),
    };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        for v in [p.y, p.y_r, p.u] {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    } else if hi <= lo {
        hi = lo + 1.0;
    }
    let line = |name: &'static str, data, c| {
        Dataset::default()
            .name(name)
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(c))
            .data(data)
    };
    let chart = Chart::new(vec![
        line("y", &y, Color::Cyan),
        line("y_r", &yr, Color::Yellow),
        line("u", &u, Color::Magenta),
    ])
    .block(
        Block::new()
            .borders(Borders::TOP)
            .title(" y, y_r, u over the last minute of emulated time "),
    )
    .x_axis(
        Axis::default()
            .title("t s")
            .bounds([t0, t1])
            .labels([Span::raw(format!("{t0:.0}")), Span::raw(format!("{t1:.0}"))]),
    )
    .y_axis(
        Axis::default()
            .bounds([lo, hi])
            .labels([Span::raw(format!("{lo:.2}")), Span::raw(format!("{hi:.2}"))]),
    );
    f.render_widget(chart, area);
}

fn draw_help(f: &mut Frame) {
    let area = f.area();
    let w = 60.min(area.width);
    let h = 11.min(area.height);
    let r = Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    );
    f.render_widget(Clear, r);
    f.render_widget(
        Paragraph::new(vec![
            Line::from("q        quit"),
            Line::from("p        pause / resume the display"),
            Line::from("tab      next stack on this host"),
            Line::from("s        type a new setpoint, Enter sends it"),
            Line::from("?, Esc   close this help"),
            Line::from(""),
            Line::from("The view only subscribes: it never slows the loop;"),
            Line::from("it may miss samples, and counts them."),
        ])
        .block(Block::bordered().title(" hil top: help ")),
        r,
    );
}

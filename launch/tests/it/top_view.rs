//! `hil top`'s view drawn into ratatui's `TestBackend`: what a terminal would show for
//! samples fed in, how keys change it, and a typed setpoint reaching a (fake) publisher.

use hil_common::samples::{ActuatorCommand, SensorSample, Stats, stats_source};
use hil_launch::watch::app::{Action, App};
use hil_launch::watch::live::SetpointSink;
use hil_launch::watch::procfs::ProcReading;
use hil_launch::watch::render;
use hil_launch::watch::state::{Batch, NodeSeen, ProcState, Snapshot, StackMeta, StackView};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

const NOW: u64 = 50_000_000_000;

/// A view of stack `bench7` with 300 ticks in one batch (more than the view keeps pending,
/// so pairing must go by tick): sensor→command 250 µs, law 4 µs, lateness 30 µs.
fn view() -> StackView {
    let meta = StackMeta {
        stack: "bench7".into(),
        time_mode: "scaled".into(),
        time_scale: Some(100.0),
        period_s: Some(0.003),
        ts_s: Some(0.3),
        law: Some("uhpc".into()),
        ticks_expected: Some(2000),
        scenario: None,
    };
    let mut v = StackView::new(meta, 10);
    let mut b = Batch::default();
    for k in 0..300u64 {
        let t = 1_000_000_000 + k * 3_000_000;
        b.sensors.push(SensorSample {
            seq: k,
            k,
            t_sched_ns: t,
            t_pub_ns: t + 30_000,
            y: 1.0 + k as f64 / 300.0,
            ..Default::default()
        });
        b.commands.push(ActuatorCommand {
            seq: k,
            k,
            t_send_ns: t + 280_000,
            compute_ns: 4_000,
            u: 0.4,
            y_r: 2.5,
            ..Default::default()
        });
    }
    b.stats.push(Stats {
        source: stats_source::PLANT,
        k: 299,
        iterations: 300,
        deadline_misses: 7,
        misses_command_late: 5,
        misses_plant_late: 2,
        watchdog_trips: 1,
        ..Default::default()
    });
    v.ingest(&b, NOW);
    let nodes: Vec<(NodeSeen, Option<ProcReading>)> =
        [("monitor", 101), ("controller", 102), ("plant", 103)]
            .iter()
            .map(|&(role, pid)| {
                (
                    NodeSeen {
                        role: role.into(),
                        pid,
                        state: ProcState::Alive,
                    },
                    Some(ProcReading {
                        cpu_ticks: 10,
                        rss_kib: 8192,
                    }),
                )
            })
            .collect();
    v.update_processes(&nodes, NOW);
    v
}

fn screen(app: &App, snap: &Snapshot) -> String {
    let mut t = Terminal::new(TestBackend::new(140, 40)).unwrap();
    t.draw(|f| render::draw(f, app, snap)).unwrap();
    let buf = t.backend().buffer().clone();
    let mut s = String::new();
    for y in 0..buf.area.height {
        for x in 0..buf.area.width {
            s.push_str(buf[(x, y)].symbol());
        }
        s.push('\n');
    }
    s
}

fn key(c: KeyCode) -> KeyEvent {
    KeyEvent::new(c, KeyModifiers::NONE)
}

#[derive(Default)]
struct FakePublisher(Vec<f64>);

impl SetpointSink for FakePublisher {
    fn send(&mut self, value: f64) -> anyhow::Result<()> {
        self.0.push(value);
        Ok(())
    }
}

#[test]
fn the_screen_shows_the_stack_processes_percentiles_and_chart() {
    let snap = view().snapshot(NOW);
    let s = screen(&App::default(), &snap);
    assert!(s.contains("stack bench7"), "{s}");
    assert!(s.contains("scaled ×100 (3.00 ms period)"), "{s}");
    assert!(s.contains("tick 299/2000"), "{s}");
    for (role, pid) in [("monitor", "101"), ("controller", "102"), ("plant", "103")] {
        let line = s
            .lines()
            .find(|l| l.contains(role))
            .unwrap_or_else(|| panic!("{role}: {s}"));
        assert!(
            line.contains(pid) && line.contains("alive") && line.contains("8.0"),
            "{line}"
        );
    }
    // The numbers fed in: 250 µs, 4 µs and 30 µs at every percentile (within 0.1 %).
    let row = |name: &str| {
        s.lines()
            .find(|l| l.contains(name))
            .unwrap_or_else(|| panic!("{name}: {s}"))
    };
    let s2c = row("sensor→command");
    assert!(s2c.contains("250") && s2c.contains("300"), "{s2c}");
    assert!(
        row("control law").contains("4.00"),
        "{}",
        row("control law")
    );
    assert!(
        row("tick lateness").contains("30.0"),
        "{}",
        row("tick lateness")
    );
    assert!(row("misses 7").contains("plant late 2, command late 5"));
    assert!(s.contains("watchdog trips 1"), "{s}");
    // The chart: its title, legend and braille dots, and the setpoint in the key line.
    assert!(s.contains("y, y_r, u over the last minute"), "{s}");
    assert!(s.contains("y_r"), "{s}");
    assert!(
        s.chars().any(|c| ('\u{2801}'..='\u{28ff}').contains(&c)),
        "no chart line: {s}"
    );
    assert!(s.contains("setpoint y_r = 2.5"), "{s}");
}

#[test]
fn keys_pause_show_help_switch_and_quit() {
    let mut v = view();
    let mut app = App::default();
    let mut sink = FakePublisher::default();
    let live = v.snapshot(NOW);
    assert!(!screen(&app, &live).contains("PAUSED"));
    assert_eq!(app.on_key(key(KeyCode::Char('p')), &mut sink), Action::None);
    let frozen = app.shown(&live).clone();
    assert!(screen(&app, &frozen).contains("PAUSED"));
    // While paused, new samples do not change what is shown.
    v.ingest(
        &Batch {
            stats: vec![Stats {
                source: stats_source::PLANT,
                k: 1999,
                ..Default::default()
            }],
            ..Default::default()
        },
        NOW,
    );
    let later = v.snapshot(NOW);
    assert_eq!(later.ticks_done, 1999);
    let shown = app.shown(&later).clone();
    assert!(screen(&app, &shown).contains("tick 299/2000"));
    app.on_key(key(KeyCode::Char('p')), &mut sink);
    let shown = app.shown(&later).clone();
    assert!(screen(&app, &shown).contains("tick 1999/2000"));

    assert!(!screen(&app, &later).contains("hil top: help"));
    app.on_key(key(KeyCode::Char('?')), &mut sink);
    assert!(screen(&app, &later).contains("hil top: help"));
    app.on_key(key(KeyCode::Esc), &mut sink);
    assert!(!screen(&app, &later).contains("hil top: help"));
    assert_eq!(app.on_key(key(KeyCode::Tab), &mut sink), Action::NextStack);
    assert_eq!(app.on_key(key(KeyCode::Char('q')), &mut sink), Action::Quit);
    assert!(sink.0.is_empty());
}

#[test]
fn a_typed_setpoint_reaches_the_publisher() {
    let snap = view().snapshot(NOW);
    let mut app = App::default();
    let mut sink = FakePublisher::default();
    app.on_key(key(KeyCode::Char('s')), &mut sink);
    for c in "3.x75".chars() {
        app.on_key(key(KeyCode::Char(c)), &mut sink);
    }
    app.on_key(key(KeyCode::Backspace), &mut sink);
    app.on_key(key(KeyCode::Char('5')), &mut sink);
    // 'x' is not part of a number and was ignored; 'q' while typing does not quit.
    assert_eq!(app.on_key(key(KeyCode::Char('q')), &mut sink), Action::None);
    assert!(screen(&app, &snap).contains("new setpoint: 3.75_"));
    app.on_key(key(KeyCode::Enter), &mut sink);
    assert_eq!(sink.0, vec![3.75]);
    assert!(screen(&app, &snap).contains("setpoint y_r = 3.75 sent"));
    // A bad value is refused with a message and sends nothing.
    app.on_key(key(KeyCode::Char('s')), &mut sink);
    app.on_key(key(KeyCode::Char('-')), &mut sink);
    app.on_key(key(KeyCode::Enter), &mut sink);
    assert_eq!(sink.0, vec![3.75]);
    assert!(screen(&app, &snap).contains("not a finite number"));
}

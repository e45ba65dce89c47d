//! `docs/protocol.md` against the code, so that the wire contract cannot drift: every
//! payload's type name, size, alignment, field offsets and types; every flag and code; every
//! service's name, pattern and QoS, also as iceoryx2 records them in the services the
//! stack's transport creates; the iceoryx2 defaults the stack keeps; the domain; the
//! constants; the readiness marks; which process fills which `Stats` field. Then the Python
//! side: the mirrors of the payloads in the `hil` package (`python -m hil.layout`) have the
//! Rust layouts, and the document's Python example opens services the Rust code created.
//!
//! The document's checked tables are found by the text of the heading they sit under
//! (backticks removed); a row that is missing, extra or different fails the test with the
//! table, the row and the column named. All differences of one test are reported at once.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::process::Command;

use hil_common::launchfile::{RestartPolicy, Role};
use hil_common::samples::{
    ActuatorCommand, SensorSample, Setpoint, Stats, command_flags, overrun_code, quality,
    sensor_flags, setpoint_hold, stats_source,
};
use hil_common::services::{self, Pattern, Qos, ServiceId, StackNames};
use hil_common::transport::{self, Transport};
use hil_tests::{StackDir, workspace};

const DOC: &str = "docs/protocol.md";
const SAMPLES_RS: &str = "common/src/samples.rs";
const STATS_POLICY_RS: &str = "common/src/rt/apply.rs";
const SUPERVISE_RS: &str = "launch/src/supervise/stack.rs";

// ------------------------------------------------------------------------------------------
// The document's tables.

/// One table of the document: the heading it sits under, its column names and its rows.
#[derive(Debug)]
struct Table {
    heading: String,
    columns: Vec<String>,
    rows: Vec<Vec<String>>,
}

/// Backticks and surrounding blanks removed.
fn plain(s: &str) -> String {
    s.replace('`', "").trim().to_string()
}

fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    inner.split('|').map(|c| c.trim().to_string()).collect()
}

/// Every table of a markdown text, with the heading it sits under.
fn tables(text: &str) -> Vec<Table> {
    let mut out: Vec<Table> = Vec::new();
    let mut heading = String::new();
    let mut in_table = false;
    let mut in_code = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            in_table = false;
            continue;
        }
        if in_code {
            continue;
        }
        if line.starts_with('#') {
            heading = plain(line.trim_start_matches('#'));
            in_table = false;
            continue;
        }
        if !line.trim_start().starts_with('|') {
            in_table = false;
            continue;
        }
        let c = cells(line);
        if !in_table {
            out.push(Table {
                heading: heading.clone(),
                columns: c.iter().map(|s| plain(s)).collect(),
                rows: Vec::new(),
            });
            in_table = true;
        } else if c
            .iter()
            .all(|s| s.chars().all(|ch| matches!(ch, '-' | ':')))
        {
            // The separator row.
        } else {
            out.last_mut().expect("a table was started").rows.push(c);
        }
    }
    out
}

/// The document, parsed once per test.
struct Doc {
    text: String,
    tables: Vec<Table>,
}

impl Doc {
    fn load() -> Self {
        let text = std::fs::read_to_string(workspace().join(DOC))
            .unwrap_or_else(|e| panic!("cannot read {DOC}: {e}"));
        let tables = tables(&text);
        Self { text, tables }
    }

    /// The one table under the heading `heading` (backticks removed).
    fn table(&self, heading: &str) -> &Table {
        let found: Vec<&Table> = self
            .tables
            .iter()
            .filter(|t| t.heading == heading)
            .collect();
        match found.as_slice() {
            [t] => t,
            [] => panic!("{DOC} has no table under the heading `{heading}`"),
            _ => panic!(
                "{DOC} has {} tables under the heading `{heading}`, one is checked",
                found.len()
            ),
        }
    }
}

impl Table {
    fn col(&self, name: &str) -> usize {
        self.columns
            .iter()
            .position(|c| c == name)
            .unwrap_or_else(|| {
                panic!(
                    "{DOC}: the table `{}` has no column `{name}` (its columns: {:?})",
                    self.heading, self.columns
                )
            })
    }

    /// The rows by the plain text of their first cell (or of the cells `key_cols`, joined
    /// with " / "); a key given twice is a difference.
    fn keyed(&self, key_cols: &[&str], errors: &mut Vec<String>) -> BTreeMap<String, Row<'_>> {
        let idx: Vec<usize> = if key_cols.is_empty() {
            vec![0]
        } else {
            key_cols.iter().map(|c| self.col(c)).collect()
        };
        let mut out = BTreeMap::new();
        for r in &self.rows {
            if r.len() != self.columns.len() {
                errors.push(format!(
                    "table `{}`: the row {r:?} has {} cells, the table {} columns",
                    self.heading,
                    r.len(),
                    self.columns.len()
                ));
                continue;
            }
            let key = idx
                .iter()
                .map(|&i| plain(&r[i]))
                .collect::<Vec<_>>()
                .join(" / ");
            if out
                .insert(
                    key.clone(),
                    Row {
                        table: self,
                        cells: r,
                    },
                )
                .is_some()
            {
                errors.push(format!(
                    "table `{}`: row `{key}` is given twice",
                    self.heading
                ));
            }
        }
        out
    }
}

/// One row of a [`Table`].
#[derive(Clone, Copy)]
struct Row<'a> {
    table: &'a Table,
    cells: &'a [String],
}

impl Row<'_> {
    /// The plain text of the cell in column `name`.
    fn get(&self, name: &str) -> String {
        plain(&self.cells[self.table.col(name)])
    }
}

/// Compare a table with what the code says: `expected` maps each row's key to the columns
/// checked and their values. Rows missing from the document, rows it has that the code
/// does not know, and differing cells are pushed to `errors`.
fn compare(
    table: &Table,
    key_cols: &[&str],
    expected: &BTreeMap<String, Vec<(&str, String)>>,
    errors: &mut Vec<String>,
) {
    let rows = table.keyed(key_cols, errors);
    for (key, want) in expected {
        let Some(row) = rows.get(key) else {
            errors.push(format!(
                "table `{}`: no row `{key}` (the code has it: {want:?})",
                table.heading
            ));
            continue;
        };
        for (col, value) in want {
            let got = row.get(col);
            if &got != value {
                errors.push(format!(
                    "table `{}`, row `{key}`: column `{col}` says `{got}`, the code says `{value}`",
                    table.heading
                ));
            }
        }
    }
    for key in rows.keys() {
        if !expected.contains_key(key) {
            errors.push(format!(
                "table `{}`: row `{key}` is not in the code",
                table.heading
            ));
        }
    }
}

fn assert_none(what: &str, errors: &[String]) {
    assert!(
        errors.is_empty(),
        "{DOC} disagrees with the code ({what}):\n  {}",
        errors.join("\n  ")
    );
}

// ------------------------------------------------------------------------------------------
// The Rust types: layouts measured by the compiler, names read from their source.

/// One field of a payload as the compiler lays it out.
#[derive(Debug, Clone)]
struct Field {
    name: &'static str,
    offset: usize,
    size: usize,
    ty: &'static str,
}

/// A payload as the compiler lays it out.
#[derive(Debug, Clone)]
struct Layout {
    rust: &'static str,
    size: usize,
    align: usize,
    fields: Vec<Field>,
}

fn type_of<T>(_: &T) -> &'static str {
    std::any::type_name::<T>()
}

/// The layout of `$t` with the fields listed (each must exist: the compiler checks; that
/// the list is complete is checked by [`check_complete`] and against the source).
macro_rules! layout {
    ($t:ident { $($f:ident),* $(,)? }) => {{
        let v = $t::default();
        Layout {
            rust: stringify!($t),
            size: std::mem::size_of::<$t>(),
            align: std::mem::align_of::<$t>(),
            fields: vec![$(Field {
                name: stringify!($f),
                offset: std::mem::offset_of!($t, $f),
                size: std::mem::size_of_val(&v.$f),
                ty: type_of(&v.$f),
            }),*],
        }
    }};
}

fn layouts() -> Vec<Layout> {
    vec![
        layout!(SensorSample {
            seq,
            k,
            t_sched_ns,
            t_pub_ns,
            cmd_arrival_ns,
            y,
            u_applied,
            quality,
            flags,
        }),
        layout!(ActuatorCommand {
            seq,
            k,
            t_recv_ns,
            compute_ns,
            t_send_ns,
            u,
            du,
            y_r,
            flags,
            _pad,
        }),
        layout!(Setpoint {
            seq,
            t_ns,
            value,
            hold
        }),
        layout!(Stats {
            seq,
            t_ns,
            k,
            iterations,
            deadline_misses,
            stale_commands,
            rejected_inputs,
            lost_inputs,
            compute_ns_max,
            last_miss_ns,
            watchdog_trips,
            safe_periods,
            clamped_commands,
            misses_plant_late,
            misses_command_late,
            host_stalls,
            stall_longest_ns,
            stall_total_ns,
            skipped_ticks,
            safe_u,
            overrun_policy,
            _pad,
            source,
            final_sample,
            rt_cpus_mask,
            rt_timer_slack_ns,
            rt_policy,
            rt_priority,
            rt_memory_locked,
            _rt_pad,
        }),
    ]
}

/// The fields listed cover the struct byte for byte: no field left out of the list, no
/// implicit padding.
fn check_complete(l: &Layout, errors: &mut Vec<String>) {
    let mut fields = l.fields.clone();
    fields.sort_by_key(|f| f.offset);
    let mut at = 0;
    for f in &fields {
        if f.offset != at {
            errors.push(format!(
                "{}: bytes {at}..{} belong to no listed field (implicit padding, or a field this test does not list)",
                l.rust, f.offset
            ));
        }
        at = f.offset + f.size;
    }
    if at != l.size {
        errors.push(format!(
            "{}: bytes {at}..{} belong to no listed field",
            l.rust, l.size
        ));
    }
}

/// A `#[repr(C)]` struct of `samples.rs` as written: its pinned type name and its fields
/// (name, type) in order.
#[derive(Debug, Default)]
struct SourceStruct {
    type_name: Option<String>,
    fields: Vec<(String, String)>,
}

/// The structs and the `pub mod NAME { pub const ... }` blocks of a Rust source file.
#[derive(Debug, Default)]
struct Source {
    structs: BTreeMap<String, SourceStruct>,
    consts: BTreeMap<String, Vec<String>>,
}

fn parse_source(file: &str) -> Source {
    let text = std::fs::read_to_string(workspace().join(file))
        .unwrap_or_else(|e| panic!("cannot read {file}: {e}"));
    let mut src = Source::default();
    let mut pending_name: Option<String> = None;
    let mut in_struct: Option<String> = None;
    let mut in_mod: Option<String> = None;
    for line in text.lines() {
        let t = line.trim();
        if let Some(rest) = t.strip_prefix("#[type_name(\"") {
            pending_name = rest.split('"').next().map(str::to_string);
        } else if let Some(rest) = t.strip_prefix("pub struct ").filter(|r| r.ends_with('{')) {
            let name = rest.trim_end_matches('{').trim().to_string();
            in_mod = None;
            src.structs.insert(
                name.clone(),
                SourceStruct {
                    type_name: pending_name.take(),
                    fields: Vec::new(),
                },
            );
            in_struct = Some(name);
        } else if let Some(rest) = t.strip_prefix("pub mod ").filter(|r| r.ends_with('{')) {
            let name = rest.trim_end_matches('{').trim().to_string();
            in_struct = None;
            src.consts.insert(name.clone(), Vec::new());
            in_mod = Some(name);
        } else if t == "}" && !line.starts_with(' ') {
            in_struct = None;
            in_mod = None;
        } else if let (Some(s), Some(rest)) = (&in_struct, t.strip_prefix("pub ")) {
            if let Some((name, ty)) = rest.trim_end_matches(',').split_once(':') {
                let st = src.structs.get_mut(s).expect("entered above");
                st.fields.push((name.trim().into(), ty.trim().into()));
            }
        } else if let (Some(m), Some(rest)) = (&in_mod, t.strip_prefix("pub const ")) {
            let name = rest.split(':').next().unwrap_or(rest).trim().to_string();
            src.consts.get_mut(m).expect("entered above").push(name);
        }
    }
    src
}

/// The service a payload is published on, by its Rust type (`common/src/transport/mod.rs`:
/// `sensor_sender` publishes `SensorSample` on `sensor`, ...).
fn service_of(rust: &str) -> ServiceId {
    match rust {
        "SensorSample" => ServiceId::Sensor,
        "ActuatorCommand" => ServiceId::Command,
        "Setpoint" => ServiceId::Setpoint,
        "Stats" => ServiceId::Stats,
        other => panic!("no service carries {other}"),
    }
}

/// The Rust type published on a publish-subscribe service (exhaustive: a new service
/// does not compile until it is placed here, and in the document).
fn payload_of(id: &ServiceId) -> Option<&'static str> {
    match id {
        ServiceId::Sensor => Some("SensorSample"),
        ServiceId::Command => Some("ActuatorCommand"),
        ServiceId::Setpoint => Some("Setpoint"),
        ServiceId::Stats => Some("Stats"),
        ServiceId::SensorEvent | ServiceId::CommandEvent | ServiceId::Ready(_) => None,
    }
}

/// The event service notified after each sample of a publish-subscribe service
/// (`common/src/transport/mod.rs`: `sender(ServiceId::Sensor, Some(ServiceId::SensorEvent))`).
fn event_after(id: &ServiceId) -> Option<ServiceId> {
    match id {
        ServiceId::Sensor => Some(ServiceId::SensorEvent),
        ServiceId::Command => Some(ServiceId::CommandEvent),
        _ => None,
    }
}

/// The pinned type names by Rust type, from `samples.rs`.
fn type_names(src: &Source) -> BTreeMap<String, String> {
    src.structs
        .iter()
        .filter_map(|(rust, s)| Some((rust.clone(), s.type_name.clone()?)))
        .collect()
}

// ------------------------------------------------------------------------------------------
// Placeholders: names built from these and written with `<stack>`, `<role>`, `<host>`.

const STACK: &str = "STACKNAME";
const ROLE: &str = "ROLENAME";
const HOST: &str = "HOSTNAME";

fn placeheld(s: &str) -> String {
    s.replace(STACK, "<stack>")
        .replace(ROLE, "<role>")
        .replace(HOST, "<host>")
}

/// Every service of a stack, `ready/<role>` once (exhaustive, see [`payload_of`]).
fn all_services() -> Vec<ServiceId> {
    vec![
        ServiceId::Sensor,
        ServiceId::SensorEvent,
        ServiceId::Command,
        ServiceId::CommandEvent,
        ServiceId::Setpoint,
        ServiceId::Stats,
        ServiceId::Ready(ROLE.into()),
    ]
}

fn pattern_name(p: Pattern) -> &'static str {
    match p {
        Pattern::PublishSubscribe => "publish-subscribe",
        Pattern::Event => "event",
    }
}

const NONE: &str = "—";

// ------------------------------------------------------------------------------------------
// The tests.

#[test]
fn payload_tables_match_the_rust_types() {
    let doc = Doc::load();
    let src = parse_source(SAMPLES_RS);
    let names = type_names(&src);
    let mut errors = Vec::new();
    let mut summary = BTreeMap::new();
    for l in layouts() {
        check_complete(&l, &mut errors);
        // The test's field list is the struct's, in order and with the types written.
        let written = &src
            .structs
            .get(l.rust)
            .unwrap_or_else(|| panic!("{SAMPLES_RS} has no `pub struct {}`", l.rust))
            .fields;
        let measured: Vec<(String, String)> = l
            .fields
            .iter()
            .map(|f| (f.name.to_string(), f.ty.to_string()))
            .collect();
        if *written != measured {
            errors.push(format!(
                "{}: {SAMPLES_RS} declares the fields {written:?}, this test lists {measured:?}",
                l.rust
            ));
        }
        let type_name = names
            .get(l.rust)
            .unwrap_or_else(|| panic!("{SAMPLES_RS}: `{}` has no #[type_name]", l.rust));
        summary.insert(
            type_name.clone(),
            vec![
                ("Rust type", l.rust.to_string()),
                ("size", l.size.to_string()),
                ("align", l.align.to_string()),
                ("service", service_of(l.rust).relative_name()),
            ],
        );
        let fields = l
            .fields
            .iter()
            .map(|f| {
                (
                    f.name.to_string(),
                    vec![("offset", f.offset.to_string()), ("type", f.ty.to_string())],
                )
            })
            .collect();
        compare(doc.table(type_name), &["field"], &fields, &mut errors);
    }
    // Every pinned type of samples.rs is one of the payloads.
    for (rust, name) in &names {
        if !summary.contains_key(name) {
            errors.push(format!(
                "{SAMPLES_RS}: `{rust}` ({name}) is pinned but this test does not know it"
            ));
        }
    }
    compare(doc.table("Payload types"), &[], &summary, &mut errors);
    assert_none("payloads", &errors);
}

/// A module of flags or codes: its name, the file declaring it, its constants and values.
type FlagTable = (&'static str, &'static str, Vec<(&'static str, u64)>);

#[test]
fn flag_tables_match_the_constants() {
    use hil_common::rt::apply::stats_policy;
    let doc = Doc::load();
    let flags: Vec<FlagTable> = vec![
        (
            "quality",
            SAMPLES_RS,
            vec![
                ("GOOD", quality::GOOD.into()),
                ("BAD_READ", quality::BAD_READ.into()),
                ("OUT_OF_RANGE", quality::OUT_OF_RANGE.into()),
                ("DIVERGED", quality::DIVERGED.into()),
            ],
        ),
        (
            "sensor_flags",
            SAMPLES_RS,
            vec![
                ("DEADLINE_MISSED", sensor_flags::DEADLINE_MISSED.into()),
                ("END_OF_RUN", sensor_flags::END_OF_RUN.into()),
                ("SAFE_STATE", sensor_flags::SAFE_STATE.into()),
                ("SKIPPED_BEFORE", sensor_flags::SKIPPED_BEFORE.into()),
            ],
        ),
        (
            "command_flags",
            SAMPLES_RS,
            vec![
                ("HELD", command_flags::HELD.into()),
                ("SATURATED", command_flags::SATURATED.into()),
                ("SETPOINT", command_flags::SETPOINT.into()),
                ("SETPOINT_REFUSED", command_flags::SETPOINT_REFUSED.into()),
            ],
        ),
        (
            "setpoint_hold",
            SAMPLES_RS,
            vec![
                ("UNTIL_NEXT_STEP", setpoint_hold::UNTIL_NEXT_STEP),
                ("FOR_GOOD", setpoint_hold::FOR_GOOD),
            ],
        ),
        (
            "stats_source",
            SAMPLES_RS,
            vec![
                ("PLANT", stats_source::PLANT.into()),
                ("CONTROLLER", stats_source::CONTROLLER.into()),
            ],
        ),
        (
            "overrun_code",
            SAMPLES_RS,
            vec![
                ("NONE", overrun_code::NONE.into()),
                ("CATCH_UP", overrun_code::CATCH_UP.into()),
                ("SKIP", overrun_code::SKIP.into()),
                ("SLIP", overrun_code::SLIP.into()),
            ],
        ),
        (
            "stats_policy",
            STATS_POLICY_RS,
            vec![
                ("UNKNOWN", stats_policy::UNKNOWN.into()),
                ("OTHER", stats_policy::OTHER.into()),
                ("FIFO", stats_policy::FIFO.into()),
                ("RR", stats_policy::RR.into()),
            ],
        ),
    ];
    let mut errors = Vec::new();
    let mut known: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for (module, file, consts) in &flags {
        let expected = consts
            .iter()
            .map(|(n, v)| (n.to_string(), vec![("value", v.to_string())]))
            .collect();
        compare(doc.table(module), &[], &expected, &mut errors);
        known
            .entry(file)
            .or_default()
            .extend(consts.iter().map(|(n, _)| *n));
        // This test's list is the module's.
        let src = parse_source(file);
        let written: BTreeSet<&str> = src
            .consts
            .get(*module)
            .unwrap_or_else(|| panic!("{file} has no `pub mod {module}`"))
            .iter()
            .map(String::as_str)
            .collect();
        let listed: BTreeSet<&str> = consts.iter().map(|(n, _)| *n).collect();
        if written != listed {
            errors.push(format!(
                "{file}: `{module}` declares {written:?}, this test lists {listed:?}"
            ));
        }
    }
    // Every constant module of samples.rs is a flag table here.
    for module in parse_source(SAMPLES_RS).consts.keys() {
        if !flags.iter().any(|(m, _, _)| m == module) {
            errors.push(format!(
                "{SAMPLES_RS}: `pub mod {module}` is not a flag table of this test"
            ));
        }
    }
    assert_none("flags and codes", &errors);
}

#[test]
fn service_tables_match_the_names_and_the_qos() {
    let doc = Doc::load();
    let names = StackNames::new(STACK).unwrap();
    let src = parse_source(SAMPLES_RS);
    let type_names = type_names(&src);
    let mut expected = BTreeMap::new();
    for id in all_services() {
        let qos = id.qos();
        let num =
            |f: fn(&Qos) -> usize| qos.as_ref().map_or(NONE.to_string(), |q| f(q).to_string());
        let payload = payload_of(&id).map_or(NONE.to_string(), |r| type_names[r].clone());
        let event = event_after(&id).map_or(NONE.to_string(), |e| placeheld(&names.service(&e)));
        expected.insert(
            placeheld(&names.service(&id)),
            vec![
                ("pattern", pattern_name(id.pattern()).to_string()),
                ("payload", payload),
                ("max publishers", num(|q| q.max_publishers)),
                ("max subscribers", num(|q| q.max_subscribers)),
                ("history", num(|q| q.history_size)),
                ("subscriber buffer", num(|q| q.subscriber_buffer)),
                ("event after each sample", event),
            ],
        );
    }
    let mut errors = Vec::new();
    compare(doc.table("The services"), &[], &expected, &mut errors);
    // The table of who creates, publishes and subscribes has the same services.
    let who: BTreeMap<_, _> = expected.keys().map(|k| (k.clone(), vec![])).collect();
    compare(
        doc.table("Who creates, publishes and subscribes"),
        &[],
        &who,
        &mut errors,
    );
    // The sub-limit used for the watched services is the one the constants table gives.
    for q in [Qos::SENSOR, Qos::COMMAND, Qos::STATS] {
        assert_eq!(q.max_subscribers, services::WATCHED_SUBSCRIBERS);
    }
    assert_none("services", &errors);
}

#[test]
fn the_monitor_queue_table_is_what_monitor_queue_gives() {
    use hil_common::scenario::MonitorSpec;
    let doc = Doc::load();
    let t = doc.table("The monitor's queue");
    let mut errors = Vec::new();
    let rows = t.keyed(&["period", "stall_tolerance_s"], &mut errors);
    assert!(
        !rows.is_empty(),
        "{DOC}: the monitor's queue table is empty"
    );
    for (key, row) in &rows {
        let period = row.get("period");
        let period_s = match period.as_str() {
            "lockstep" => None,
            p => {
                let (n, unit) = p
                    .split_once(' ')
                    .unwrap_or_else(|| panic!("{DOC}: period `{p}` is not `N unit`"));
                let n: f64 = n.parse().unwrap_or_else(|_| panic!("{DOC}: period `{p}`"));
                Some(
                    n * match unit {
                        "s" => 1.0,
                        "ms" => 1e-3,
                        "µs" => 1e-6,
                        u => panic!("{DOC}: period unit `{u}`"),
                    },
                )
            }
        };
        let spec = match row.get("stall_tolerance_s").as_str() {
            "default" => MonitorSpec::default(),
            v => MonitorSpec {
                stall_tolerance_s: Some(v.parse().unwrap_or_else(|_| panic!("{DOC}: `{v}`"))),
                ..MonitorSpec::default()
            },
        };
        let got = services::monitor_queue(&spec, period_s)
            .map(|q| q.to_string())
            .unwrap_or_else(|e| format!("refused: {e}"));
        let doc_says = row.get("monitor's queue");
        if got != doc_says {
            errors.push(format!(
                "table `{}`, row `{key}`: says {doc_says}, monitor_queue gives {got}",
                t.heading
            ));
        }
    }
    assert_none("the monitor's queue", &errors);
}

/// `pub const NAME: Duration = Duration::from_secs(N);` (or `from_millis`) of a source
/// file, in seconds.
fn duration_const(file: &str, name: &str) -> f64 {
    let text = std::fs::read_to_string(workspace().join(file))
        .unwrap_or_else(|e| panic!("cannot read {file}: {e}"));
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("pub const {name}: Duration = ")))
        .unwrap_or_else(|| panic!("{file} has no `pub const {name}: Duration`"));
    let call = line
        .split_once("Duration::from_")
        .map(|(_, c)| c)
        .unwrap_or_default();
    let (unit, rest) = call.split_once('(').unwrap_or_default();
    let n: f64 = rest
        .trim_end_matches(';')
        .trim_end_matches(')')
        .replace('_', "")
        .parse()
        .unwrap_or_else(|_| panic!("{file}: `{line}` is not Duration::from_secs/from_millis(N)"));
    match unit {
        "secs" => n,
        "millis" => n / 1e3,
        u => panic!("{file}: `{line}`: unit from_{u}"),
    }
}

#[test]
fn the_constants_table_matches_the_code() {
    let doc = Doc::load();
    let ns = |v: u64, per: f64| v as f64 / per;
    let supervise = |name: &str| format!("{SUPERVISE_RS}: {name}");
    let restart = RestartPolicy::default_for(Role::Controller);
    let consts: Vec<(String, f64, &str)> = vec![
        (
            "hil_common::services::MAX_STACK_NAME_LEN".into(),
            services::MAX_STACK_NAME_LEN as f64,
            "characters",
        ),
        (
            "hil_common::services::WATCHED_SUBSCRIBERS".into(),
            services::WATCHED_SUBSCRIBERS as f64,
            "subscribers",
        ),
        (
            "hil_common::services::MAX_MONITOR_QUEUE".into(),
            services::MAX_MONITOR_QUEUE as f64,
            "samples",
        ),
        (
            "hil_common::services::MONITOR_QUEUE_MARGIN".into(),
            services::MONITOR_QUEUE_MARGIN as f64,
            "samples",
        ),
        (
            "hil_common::scenario::DEFAULT_STALL_TOLERANCE_S".into(),
            hil_common::scenario::DEFAULT_STALL_TOLERANCE_S,
            "s",
        ),
        (
            "hil_common::transport::MIN_PUBLISHER_LIFE".into(),
            transport::MIN_PUBLISHER_LIFE.as_secs_f64() * 1e3,
            "ms",
        ),
        (
            "hil_controller::process::WAIT_SLICE_NS".into(),
            ns(hil_controller::process::WAIT_SLICE_NS, 1e6),
            "ms",
        ),
        (
            "hil_plant::process::plant_loop::LOCKSTEP_SHUTDOWN_GRACE_NS".into(),
            ns(
                hil_plant::process::plant_loop::LOCKSTEP_SHUTDOWN_GRACE_NS,
                1e6,
            ),
            "ms",
        ),
        (
            "hil_common::launchfile::DEFAULT_READY_TIMEOUT_S".into(),
            hil_common::launchfile::DEFAULT_READY_TIMEOUT_S,
            "s",
        ),
        (
            supervise("POLL"),
            duration_const(SUPERVISE_RS, "POLL") * 1e3,
            "ms",
        ),
        (
            supervise("FINISH_GRACE"),
            duration_const(SUPERVISE_RS, "FINISH_GRACE"),
            "s",
        ),
        (
            supervise("STOP_GRACE"),
            duration_const(SUPERVISE_RS, "STOP_GRACE"),
            "s",
        ),
        (
            "RestartPolicy::default_for(Controller).max_restarts".into(),
            f64::from(restart.max_restarts),
            "restarts",
        ),
        (
            "RestartPolicy::default_for(Controller).backoff_s".into(),
            restart.backoff_s,
            "s",
        ),
    ];
    let expected = consts
        .into_iter()
        .map(|(name, v, unit)| {
            (
                name,
                vec![("value", format!("{v}")), ("unit", unit.to_string())],
            )
        })
        .collect();
    let mut errors = Vec::new();
    compare(doc.table("Constants"), &[], &expected, &mut errors);
    // How `hil run` asks a program to lock its memory (section 7).
    let lock = format!("`{}=1`", hil_common::rt::LOCK_MEMORY_ENV);
    if !doc.text.contains(&lock) {
        errors.push(format!("section 7 does not name {lock}"));
    }
    assert_none("constants", &errors);
}

#[test]
fn the_domain_table_matches_stack_names() {
    let doc = Doc::load();
    let whole = StackNames::new(STACK).unwrap();
    let part = StackNames::on_host(STACK, HOST).unwrap();
    // The configuration every process uses carries exactly these two values.
    for n in [&whole, &part] {
        let c = n.iceoryx_config();
        assert_eq!(c.global.prefix.to_string(), n.iox_prefix());
        assert_eq!(c.global.root_path().to_string(), n.iox_root_path());
    }
    let service = |n: &StackNames| {
        let full = n.service(&ServiceId::Sensor);
        let base = full
            .strip_suffix(&ServiceId::Sensor.relative_name())
            .expect("a service name ends with its relative name");
        placeheld(&format!("{base}<service>"))
    };
    let one = |v: String| vec![("value", v)];
    let expected = BTreeMap::from([
        ("global.prefix".into(), one(placeheld(&whole.iox_prefix()))),
        (
            "global.root_path".into(),
            one(placeheld(&whole.iox_root_path())),
        ),
        (
            "global.prefix of one host's part".into(),
            one(placeheld(&part.iox_prefix())),
        ),
        (
            "global.root_path of one host's part".into(),
            one(placeheld(&part.iox_root_path())),
        ),
        ("service names".into(), one(service(&whole))),
        (
            "service names of one host's part".into(),
            one(service(&part)),
        ),
        // `Transport` is `Transport<ipc::Service>` (common/src/transport/mod.rs).
        ("service variant".into(), one("ipc".into())),
        ("iceoryx2 version".into(), one(locked_iceoryx2_version())),
    ]);
    let mut errors = Vec::new();
    compare(doc.table("The domain"), &[], &expected, &mut errors);
    assert_none("the domain", &errors);
}

/// The iceoryx2 version `Cargo.lock` builds the workspace with.
fn locked_iceoryx2_version() -> String {
    let lock = std::fs::read_to_string(workspace().join("Cargo.lock")).expect("Cargo.lock");
    let at = lock
        .find("name = \"iceoryx2\"\n")
        .expect("Cargo.lock has iceoryx2");
    lock[at..]
        .lines()
        .nth(1)
        .and_then(|l| l.strip_prefix("version = \""))
        .and_then(|v| v.strip_suffix('"'))
        .expect("the version line after iceoryx2's name")
        .to_string()
}

#[test]
fn readiness_and_node_tables_match_the_launcher() {
    let doc = Doc::load();
    let names = StackNames::new(STACK).unwrap();
    let mut errors = Vec::new();
    let expected = Role::ALL
        .iter()
        .enumerate()
        .map(|(i, role)| {
            let marks = role
                .default_ready_services()
                .iter()
                .map(|id| placeheld(&names.service(id)))
                .collect::<Vec<_>>()
                .join(", ");
            (
                role.as_str().to_string(),
                vec![
                    ("started", (i + 1).to_string()),
                    ("ready when these exist", marks),
                ],
            )
        })
        .collect();
    compare(
        doc.table("What hil run waits for"),
        &[],
        &expected,
        &mut errors,
    );
    // Node names: what counts as the loop is what `is_loop_node` says.
    let t = doc.table("Node names");
    let rows = t.keyed(&[], &mut errors);
    for role in Role::ALL {
        if !rows.contains_key(role.as_str()) {
            errors.push(format!("table `Node names`: no row `{}`", role.as_str()));
        }
    }
    for (name, row) in &rows {
        let node = name.replace("<pid>", "4242").replace("<host>", "sim-pc");
        let says = row.get("part of the loop");
        let code = if transport::is_loop_node(&node) {
            "yes"
        } else {
            "no"
        };
        if says != code {
            errors.push(format!(
                "table `Node names`, row `{name}`: says `{says}`, is_loop_node(\"{node}\") says `{code}`"
            ));
        }
    }
    assert_none("readiness and nodes", &errors);
}

// ------------------------------------------------------------------------------------------
// What iceoryx2 records of the services the stack's transport creates.

/// A service's static configuration as iceoryx2 writes it (TOML): `section.key` → value,
/// strings unquoted.
fn parse_static_config(text: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut section = String::new();
    for line in text.lines() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        if let Some(s) = t.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
            section = format!("{s}.");
            continue;
        }
        if let Some((k, v)) = t.split_once(" = ") {
            let v = v.trim();
            let v = v
                .strip_prefix('"')
                .and_then(|v| v.strip_suffix('"'))
                .unwrap_or(v);
            out.insert(format!("{section}{}", k.trim()), v.to_string());
        }
    }
    out
}

/// The static configurations of every service in `names`' domain, by service name.
fn static_configs(names: &StackNames) -> BTreeMap<String, BTreeMap<String, String>> {
    let dir = PathBuf::from(names.iox_root_path()).join("services");
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
    {
        let file = e.file_name().to_string_lossy().into_owned();
        if !file.ends_with(".service") {
            continue;
        }
        assert!(
            file.starts_with(&names.iox_prefix()),
            "{file} in {} does not start with the prefix {}",
            dir.display(),
            names.iox_prefix()
        );
        let text = std::fs::read_to_string(e.path()).expect("a service's static config");
        let cfg = parse_static_config(&text);
        let name = cfg
            .get("service_name")
            .unwrap_or_else(|| panic!("{file}: no service_name:\n{text}"))
            .clone();
        out.insert(name, cfg);
    }
    out
}

#[test]
fn iceoryx2_records_the_services_as_documented() {
    let doc = Doc::load();
    let stack = StackDir::new("proto", "iox");
    let names = &stack.names;
    {
        let t = Transport::open(names, "controller").unwrap();
        let sensor = t.sensor_sender().unwrap();
        let command = t.command_sender().unwrap();
        let setpoint = t.setpoint_sender().unwrap();
        let stats = t.stats_sender().unwrap();
        let ready = t.announce_ready().unwrap();
        let configs = static_configs(names);
        let shm_files = std::fs::read_dir("/dev/shm")
            .expect("/dev/shm")
            .flatten()
            .filter(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with(&names.iox_prefix())
            })
            .count();
        assert!(
            shm_files > 0,
            "no file of the stack in /dev/shm starts with {}",
            names.iox_prefix()
        );
        drop((sensor, command, setpoint, stats, ready));
        drop(t);
        check_static_configs(&doc, names, &configs);
    }
}

fn check_static_configs(
    doc: &Doc,
    names: &StackNames,
    configs: &BTreeMap<String, BTreeMap<String, String>>,
) {
    let mut errors = Vec::new();
    // The document's names with this stack's name and the role the test announced.
    let actual = |doc_name: &str| {
        doc_name
            .replace("<stack>", names.stack())
            .replace("<role>", "controller")
    };
    let mut seen = BTreeSet::new();
    let services = doc.table("The services").keyed(&[], &mut errors);
    let payloads = doc.table("Payload types").keyed(&[], &mut errors);
    let doc_version = doc
        .table("The domain")
        .keyed(&[], &mut errors)
        .get("iceoryx2 version")
        .map(|r| r.get("value"))
        .unwrap_or_default();
    for (doc_name, row) in &services {
        let name = actual(doc_name);
        seen.insert(name.clone());
        let Some(cfg) = configs.get(&name) else {
            errors.push(format!(
                "`{doc_name}`: the transport created no service `{name}` (it created {:?})",
                configs.keys().collect::<Vec<_>>()
            ));
            continue;
        };
        // (what, key in the static config, what the document says)
        let mut checks: Vec<(String, String, String)> = Vec::new();
        let version = ["major", "minor", "patch"]
            .map(|p| {
                cfg.get(&format!("iceoryx2_version.{p}"))
                    .map_or("?", String::as_str)
            })
            .join(".");
        checks.push((
            "the iceoryx2 version".into(),
            "iceoryx2_version".into(),
            doc_version.clone(),
        ));
        match row.get("pattern").as_str() {
            "publish-subscribe" => {
                let p = "messaging_pattern.PublishSubscribe.";
                for (col, key) in [
                    ("max publishers", "max_publishers"),
                    ("max subscribers", "max_subscribers"),
                    ("history", "history_size"),
                    ("subscriber buffer", "subscriber_max_buffer_size"),
                ] {
                    checks.push((col.into(), format!("{p}{key}"), row.get(col)));
                }
                let payload = row.get("payload");
                let details = format!("{p}message_type_details.payload.");
                checks.push((
                    "the payload".into(),
                    format!("{details}type_name"),
                    payload.clone(),
                ));
                match payloads.get(&payload) {
                    Some(pr) => {
                        checks.push(("its size".into(), format!("{details}size"), pr.get("size")));
                        checks.push((
                            "its alignment".into(),
                            format!("{details}alignment"),
                            pr.get("align"),
                        ));
                    }
                    None => errors.push(format!(
                        "`{doc_name}`: its payload `{payload}` is not in the table `Payload types`"
                    )),
                }
            }
            "event" => {
                if !cfg
                    .keys()
                    .any(|k| k.starts_with("messaging_pattern.Event."))
                {
                    errors.push(format!(
                        "`{doc_name}` is an event service in the document; iceoryx2 recorded {cfg:?}"
                    ));
                }
            }
            other => errors.push(format!("`{doc_name}`: pattern `{other}`")),
        }
        for (what, key, doc_value) in checks {
            let recorded = if key == "iceoryx2_version" {
                version.clone()
            } else {
                cfg.get(&key).cloned().unwrap_or_else(|| "(absent)".into())
            };
            if recorded != doc_value {
                errors.push(format!(
                    "`{doc_name}`: {what} is `{doc_value}` in the document, iceoryx2 recorded {key} = `{recorded}`"
                ));
            }
        }
    }
    for name in configs.keys() {
        if !seen.contains(name) {
            errors.push(format!(
                "the transport created `{name}`, which the table `The services` does not have"
            ));
        }
    }
    // The defaults the stack keeps, in every service of their pattern.
    let defaults = doc
        .table("iceoryx2 defaults the stack keeps")
        .keyed(&[], &mut errors);
    for (key, row) in &defaults {
        let pattern = key.split('.').next().unwrap_or_default();
        let mut found = 0;
        for (name, cfg) in configs {
            if !cfg
                .keys()
                .any(|k| k.starts_with(&format!("messaging_pattern.{pattern}.")))
            {
                continue;
            }
            found += 1;
            let full = format!("messaging_pattern.{key}");
            let recorded = cfg.get(&full).map_or("(absent)", String::as_str);
            let value = row.get("value");
            if recorded != value {
                errors.push(format!(
                    "table `iceoryx2 defaults the stack keeps`, row `{key}`: says `{value}`, iceoryx2 recorded `{recorded}` for `{name}`"
                ));
            }
        }
        if found == 0 {
            errors.push(format!(
                "table `iceoryx2 defaults the stack keeps`, row `{key}`: no service of the pattern `{pattern}`"
            ));
        }
    }
    // Every recorded setting the QoS does not set is a row of the defaults table.
    let set_by_qos = [
        "max_publishers",
        "max_subscribers",
        "history_size",
        "subscriber_max_buffer_size",
        "message_type_details.payload.type_name",
        "message_type_details.payload.size",
        "message_type_details.payload.alignment",
    ];
    for (name, cfg) in configs {
        for k in cfg.keys() {
            let Some(rel) = k.strip_prefix("messaging_pattern.") else {
                continue;
            };
            let local = rel.split_once('.').map_or(rel, |(_, l)| l);
            if !set_by_qos.contains(&local) && !defaults.contains_key(rel) {
                errors.push(format!(
                    "iceoryx2 recorded `{k}` = `{}` for `{name}`, which the table `iceoryx2 defaults the stack keeps` does not have",
                    cfg[k]
                ));
            }
        }
    }
    assert_none("services as iceoryx2 records them", &errors);
}

// ------------------------------------------------------------------------------------------
// Which process fills which `Stats` field.

/// `(field, whether it differs from the default)` for every field of two stats samples.
macro_rules! differs {
    ($a:expr, $b:expr, [$($f:ident),* $(,)?]) => {
        BTreeMap::from([$((stringify!($f), $a.$f != $b.$f)),*])
    };
}

fn filled(s: &Stats) -> BTreeMap<&'static str, bool> {
    let d = Stats::default();
    differs!(
        s,
        d,
        [
            seq,
            t_ns,
            k,
            iterations,
            deadline_misses,
            stale_commands,
            rejected_inputs,
            lost_inputs,
            compute_ns_max,
            last_miss_ns,
            watchdog_trips,
            safe_periods,
            clamped_commands,
            misses_plant_late,
            misses_command_late,
            host_stalls,
            stall_longest_ns,
            stall_total_ns,
            skipped_ticks,
            safe_u,
            overrun_policy,
            _pad,
            source,
            final_sample,
            rt_cpus_mask,
            rt_timer_slack_ns,
            rt_policy,
            rt_priority,
            rt_memory_locked,
            _rt_pad,
        ]
    )
}

/// The plant's final stats with every counter it keeps non-zero.
fn plant_stats() -> Stats {
    use hil_plant::process::{Counters, Stalls};
    use hil_plant::watchdog::WatchdogCounters;
    let c = Counters {
        k: 1,
        iterations: 2,
        misses_plant_late: 3,
        misses_command_late: 4,
        stale_commands: 5,
        rejected_inputs: 6,
        lost_inputs: 7,
        last_miss_ns: 8,
        skipped_ticks: 9,
        stalls: Stalls {
            count: 10,
            longest_ns: 11,
            total_ns: 12,
        },
    };
    let w = WatchdogCounters {
        misses: 13,
        rejected: 14,
        clamped: 15,
        trips: 16,
        safe_periods: 17,
        last_trip_k: Some(18),
    };
    c.to_stats(
        19,
        &w,
        0.5,
        Some(hil_common::scenario::OverrunPolicy::Skip),
        true,
    )
}

/// A clock that moves 1 µs at every reading, so that the controller measures a cost.
#[derive(Debug, Default, Clone)]
struct Ticking(std::rc::Rc<std::cell::Cell<u64>>);

impl hil_common::clock::Clock for Ticking {
    fn now_ns(&self) -> u64 {
        let t = self.0.get() + 1_000;
        self.0.set(t);
        t
    }
    fn sleep_until_ns(&self, t_ns: u64) {
        self.0.set(self.0.get().max(t_ns));
    }
}

/// What the scripted plant holds: the batches still to hand out, the stats received.
#[derive(Default)]
struct Bus {
    batches: Vec<Vec<SensorSample>>,
    stats: Vec<Stats>,
}

/// A scripted plant for the controller's loop: one batch of samples per wake-up.
#[derive(Default, Clone)]
struct Script(std::rc::Rc<std::cell::RefCell<Bus>>);

impl hil_controller::process::SensorSource for Script {
    fn wait(&mut self, _: u64) -> Result<(), transport::TransportError> {
        Ok(())
    }
    fn consume_notifications(&mut self) -> Result<(), transport::TransportError> {
        Ok(())
    }
    fn drain_samples(
        &mut self,
        out: &mut Vec<SensorSample>,
    ) -> Result<(), transport::TransportError> {
        let mut b = self.0.borrow_mut();
        if !b.batches.is_empty() {
            out.extend(b.batches.remove(0));
        }
        Ok(())
    }
    fn drain_setpoints(&mut self, _: &mut Vec<Setpoint>) -> Result<(), transport::TransportError> {
        Ok(())
    }
}

impl hil_controller::process::CommandSink for Script {
    fn publish(&mut self, _: ActuatorCommand) -> Result<(), transport::TransportError> {
        Ok(())
    }
    fn publish_stats(&mut self, s: Stats) -> Result<(), transport::TransportError> {
        self.0.borrow_mut().stats.push(s);
        Ok(())
    }
    fn log(&mut self, _: &str) {}
}

/// The controller's final stats after a good sample, a gap and a bad sample, and the end.
fn controller_stats() -> Stats {
    use hil_controller::process::{ControlLoop, Outcome, Wake};
    let sc = hil_common::Scenario::from_toml_str(
        "samples = 3\n[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n",
        "protocol",
    )
    .unwrap();
    let sample = |seq, k, quality, flags| SensorSample {
        seq,
        k,
        y: 0.5,
        u_applied: sc.plant.u0,
        quality,
        flags,
        ..Default::default()
    };
    let script = Script::default();
    script.0.borrow_mut().batches = vec![
        vec![sample(0, 0, quality::GOOD, 0)],
        vec![sample(2, 1, quality::BAD_READ, 0)],
        vec![sample(3, 2, quality::GOOD, sensor_flags::END_OF_RUN)],
    ];
    let ctl = hil_controller::Controller::from_scenario(&sc).unwrap();
    let mut lp = ControlLoop::new(
        ctl,
        Wake::Event,
        0,
        script.clone(),
        script.clone(),
        Ticking::default(),
        Box::new(|| false),
    );
    assert_eq!(lp.run().unwrap(), Outcome::EndOfRun);
    drop(lp);
    let last = *script.0.borrow().stats.last().expect("final stats");
    assert_eq!(last.final_sample, 1);
    last
}

/// Fields a test loop cannot fill: the sequence number is stamped by the `Sender` (and the
/// first sample's is 0), the `rt_` fields come from `RtArgs::apply` (`rt::stats_base`),
/// which a test must not call on itself. Both processes fill them.
const FILLED_OUTSIDE_THE_LOOP: [&str; 6] = [
    "seq",
    "rt_cpus_mask",
    "rt_timer_slack_ns",
    "rt_policy",
    "rt_priority",
    "rt_memory_locked",
];

#[test]
fn stats_fields_are_filled_by_the_processes_the_doc_names() {
    let doc = Doc::load();
    let plant = filled(&plant_stats());
    let controller = filled(&controller_stats());
    let expected = plant
        .iter()
        .map(|(f, &p)| {
            let c = controller[f];
            let by = if FILLED_OUTSIDE_THE_LOOP.contains(f) {
                "both"
            } else {
                match (p, c) {
                    (true, true) => "both",
                    (true, false) => "plant",
                    (false, true) => "controller",
                    (false, false) => NONE,
                }
            };
            (f.to_string(), vec![("filled by", by.to_string())])
        })
        .collect();
    let mut errors = Vec::new();
    compare(doc.table("hil::Stats"), &["field"], &expected, &mut errors);
    assert_none("who fills the stats", &errors);
}

// ------------------------------------------------------------------------------------------
// The Python side.

/// A JSON value as it reads, or `absent`.
fn shown(v: Option<&serde_json::Value>) -> String {
    v.map_or_else(|| "absent".into(), ToString::to_string)
}

fn run_python(args: &[&str], what: &str) -> String {
    let py = hil_tests::python::venv_python();
    let out = Command::new(&py)
        .args(args)
        .current_dir(workspace())
        .output()
        .unwrap_or_else(|e| panic!("{} cannot run: {e}", py.display()));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n--- stderr ---\n{}\n--- stdout ---\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `python -m hil.layout` prints `{type name: {"size", "align", "fields": {name: {"offset",
/// "type"}}}}` for the mirrors of the payloads in the `hil` package (`python/`); each must
/// be the Rust type, field for field.
#[test]
fn python_mirrors_match_the_rust_layouts() {
    let text = run_python(&["-m", "hil.layout"], "python -m hil.layout");
    let json: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("python -m hil.layout printed no JSON ({e}):\n{text}"));
    let py = json
        .as_object()
        .unwrap_or_else(|| panic!("python -m hil.layout: not an object:\n{text}"));
    let names = type_names(&parse_source(SAMPLES_RS));
    let mut errors = Vec::new();
    let mut rust_names = BTreeSet::new();
    for l in layouts() {
        let name = &names[l.rust];
        rust_names.insert(name.clone());
        let Some(t) = py.get(name) else {
            errors.push(format!("{name}: no Python mirror"));
            continue;
        };
        let num = |v: &serde_json::Value, k: &str| v.get(k).and_then(serde_json::Value::as_u64);
        if num(t, "size") != Some(l.size as u64) {
            errors.push(format!(
                "{name}: Python size {}, Rust {}",
                shown(t.get("size")),
                l.size
            ));
        }
        if num(t, "align") != Some(l.align as u64) {
            errors.push(format!(
                "{name}: Python align {}, Rust {}",
                shown(t.get("align")),
                l.align
            ));
        }
        let Some(fields) = t.get("fields").and_then(serde_json::Value::as_object) else {
            errors.push(format!("{name}: no `fields` object"));
            continue;
        };
        for f in &l.fields {
            match fields.get(f.name) {
                None => errors.push(format!("{name}.{}: no Python field", f.name)),
                Some(pf) => {
                    if num(pf, "offset") != Some(f.offset as u64) {
                        errors.push(format!(
                            "{name}.{}: Python offset {}, Rust {}",
                            f.name,
                            shown(pf.get("offset")),
                            f.offset
                        ));
                    }
                    if pf.get("type").and_then(serde_json::Value::as_str) != Some(f.ty) {
                        errors.push(format!(
                            "{name}.{}: Python type {}, Rust {}",
                            f.name,
                            shown(pf.get("type")),
                            f.ty
                        ));
                    }
                }
            }
        }
        for pf in fields.keys() {
            if !l.fields.iter().any(|f| f.name == pf) {
                errors.push(format!("{name}.{pf}: a Python field Rust does not have"));
            }
        }
    }
    for name in py.keys() {
        if !rust_names.contains(name) {
            errors.push(format!("{name}: a Python mirror of no Rust payload"));
        }
    }
    assert!(
        errors.is_empty(),
        "the Python mirrors (python -m hil.layout) differ from the Rust payloads:\n  {}",
        errors.join("\n  ")
    );
}

/// The first ```python block of section 1, for stack `stack` instead of `demo`.
fn python_example(doc: &Doc, stack: &str) -> String {
    let start = doc
        .text
        .find("```python\n")
        .unwrap_or_else(|| panic!("{DOC} has no ```python block"));
    let body = &doc.text[start + "```python\n".len()..];
    let code = &body[..body.find("```").expect("the python block ends")];
    let mut out = code.to_string();
    for (from, to) in [
        ("\"hil_demo_\"", format!("\"hil_{stack}_\"")),
        (
            "\"/tmp/hil-iox/demo/\"",
            format!("\"/tmp/hil-iox/{stack}/\""),
        ),
        ("\"hil/demo/", format!("\"hil/{stack}/")),
    ] {
        assert!(
            out.contains(from),
            "{DOC}: the Python example has no {from} (it is written for stack `demo`)"
        );
        out = out.replace(from, &to);
    }
    out
}

/// The document's Python example, run against the services of a stack that the Rust
/// transport created as the monitor does (first, with the monitor's larger queue): the
/// domain, the type name, the layout's size and alignment and the QoS it requires must all
/// be accepted by iceoryx2, and its subscriber, which asks for no size, gets the largest
/// queue.
#[test]
fn the_python_example_opens_the_services_of_the_rust_code() {
    let doc = Doc::load();
    let stack = StackDir::new("proto", "py");
    let queue = services::monitor_queue(&hil_common::scenario::MonitorSpec::default(), Some(0.001))
        .unwrap();
    let t = Transport::open(&stack.names, "monitor").unwrap();
    let setpoint = t.setpoint_receiver().unwrap();
    let depth = services::Depth {
        queue,
        history: services::monitor_history(queue, Some(0.001)),
    };
    let sensor = t.sensor_receiver_queued(depth).unwrap();
    let command = t.command_receiver_queued(depth).unwrap();
    let stats = t.stats_receiver().unwrap();
    let mut script = python_example(&doc, stack.stack());
    script.push_str("\nprint(subscriber.buffer_size)\n");
    let out = run_python(&["-c", &script], "the Python example of docs/protocol.md");
    assert_eq!(
        out.trim(),
        queue.to_string(),
        "the example's subscriber should get the monitor's queue"
    );
    drop((setpoint, sensor, command, stats));
    drop(t);
}

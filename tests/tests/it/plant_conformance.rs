//! The plant seam's conformance suite (`hil_plant::conformance`) on the plants that need
//! more than the plant crate: the CSTR FMU of either FMI version (packed by
//! `hil fmu pack-cstr`), the Modbus device (`tools/cstr_device.py`) and the OPC UA device
//! (`tools/cstr_opcua_device.py`, in the tests' venv). The built-in CSTR and the CARMA
//! model run the same suite in the plant crate's unit tests.
//!
//! Every check builds fresh backends from its own subject: one device per test, on a free
//! loopback port, killed when the test ends. Needs the workspace binaries (`hil`):
//! `cargo build --release --bins` first.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use hil_common::Scenario;
use hil_common::clock::MonotonicClock;
use hil_plant::conformance::{Check, FieldProbe, Kind, Mark, Subject};
use hil_plant::fmu::FmuPlant;
use hil_plant::modbus::ModbusPlant;
use hil_plant::opcua::OpcuaPlant;
use hil_tests::device::{Device, free_port};
use hil_tests::opcua_device::OpcuaDevice;
use hil_tests::{StackDir, bin};

/// The CSTR's step input (inside the devices' actuator limits [-2, 8]): u = 0.5, and the
/// suite's midpoint 0.25, are exact in an f32 register.
const STEP_U: f64 = 0.5;
/// The devices' period, s (they integrate on their own clock).
const DEVICE_PERIOD: &str = "0.03";
/// The same, as a number.
const DEVICE_PERIOD_S: f64 = 0.03;
/// The links' time budget per exchange, ms: generous, so that a loaded host does not turn a
/// write the checks look for into a timeout.
const TIMEOUT_MS: u64 = 200;

/// A scratch directory of its own for each subject (the checks of one variant run in
/// parallel, in one process).
fn scratch(what: &str) -> StackDir {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    StackDir::new(
        "c",
        &format!("{what}_{}", NEXT.fetch_add(1, Ordering::Relaxed)),
    )
}

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml_str(
        &format!("[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n{text}"),
        "plant-conformance.toml",
    )
    .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// Client connections of this host to `127.0.0.1:port` that are established
/// (`/proc/net/tcp`, `tcp6`): what a live field plant holds of its device.
fn established_to(port: u16) -> usize {
    ["/proc/net/tcp", "/proc/net/tcp6"]
        .iter()
        .filter_map(|f| std::fs::read_to_string(f).ok())
        .flat_map(|t| t.lines().skip(1).map(str::to_string).collect::<Vec<_>>())
        .filter(|l| {
            let cols: Vec<&str> = l.split_whitespace().collect();
            let rem_port = cols
                .get(2)
                .and_then(|a| a.rsplit(':').next())
                .and_then(|p| u16::from_str_radix(p, 16).ok());
            rem_port == Some(port) && cols.get(3) == Some(&"01")
        })
        .count()
}

/// A release probe of a field plant on `port`: its connection.
fn connection_probe<B>(port: u16) -> hil_plant::conformance::ReleaseProbe<B> {
    Box::new(move |_: &B| {
        Box::new(move || {
            let n = established_to(port);
            (n > 0).then(|| format!("{n} connection(s) to port {port}"))
        })
    })
}

// ---------------------------------------------------------------------------------------
// FMU

/// The CSTR FMU of `fmi` (2 or 3), packed into `dir`.
fn cstr_fmu(dir: &Path, fmi: u8) -> PathBuf {
    let out = dir.join(format!("cstr{fmi}.fmu"));
    let o = std::process::Command::new(bin("hil"))
        .args(["fmu", "pack-cstr", "--fmi", &fmi.to_string(), "--out"])
        .arg(&out)
        .output()
        .expect("hil runs");
    assert!(
        o.status.success(),
        "hil fmu pack-cstr: {}",
        hil_tests::output_text(&o)
    );
    out
}

fn fmu(fmi: u8) -> Subject<FmuPlant> {
    let case = scratch(&format!("fmu{fmi}"));
    let file = cstr_fmu(&case.dir, fmi);
    let sc = scenario(&format!(
        "[plant]\nkind = \"fmu\"\n[plant.fmu]\nfile = {:?}\ninput = \"u\"\noutput = \"y\"\n",
        file.display().to_string()
    ));
    Subject::new(
        &format!("fmu (FMI {fmi}, the CSTR)"),
        sc,
        Kind::Model,
        STEP_U,
        Box::new(move |sc| {
            let _ = &case;
            FmuPlant::from_scenario(sc, None, 0, Box::new(MonotonicClock))
                .unwrap_or_else(|e| panic!("the CSTR FMU loads: {e}"))
        }),
    )
    .with_report(hil_plant::fmu::REPORT_FILE)
    .mark(
        Check::FailureReporting,
        Mark::Fails(
            "an FMU's output outside plant.x2_range is returned as a GOOD sample: x2_range \
             is not an FMU's divergence bound (common/src/config/scenario/plant.rs, \
             docs/fmu.md): an FMU fails by a failed call or a non-finite output, and a \
             default range of [-50, 50] would end the runs of FMUs in other units at tick 0",
        ),
    )
    .with_release(Box::new(|p: &FmuPlant| {
        // Its unpack directory, and its library mapped from there.
        let dir = p.unpacked().dir().to_path_buf();
        Box::new(move || {
            let needle = dir.display().to_string();
            let mapped = std::fs::read_to_string("/proc/self/maps")
                .unwrap_or_default()
                .lines()
                .any(|l| l.contains(&needle));
            if mapped {
                Some(format!("a library mapped from {needle}"))
            } else if dir.exists() {
                Some(format!("the unpack directory {needle}"))
            } else {
                None
            }
        })
    }))
}

mod fmu_fmi2 {
    hil_plant::plant_conformance_tests!(super::fmu(2));
}

mod fmu_fmi3 {
    hil_plant::plant_conformance_tests!(super::fmu(3));
}

// ---------------------------------------------------------------------------------------
// Modbus

fn modbus() -> Subject<ModbusPlant> {
    let case = scratch("modbus");
    let port = free_port();
    let device = Rc::new(RefCell::new(Device::start(
        &case.dir,
        port,
        DEVICE_PERIOD_S,
    )));
    let sc = scenario(&format!(
        "[plant]\nkind = \"modbus\"\nx2_range = [-1.0, 8.0]\n\
         [plant.modbus]\nhost = \"127.0.0.1\"\nport = {port}\nunit_id = 1\ntimeout_ms = {TIMEOUT_MS}\n\
         backoff_initial_ms = 30\nbackoff_max_ms = 300\nu_min = -2.0\nu_max = 8.0\n\
         y = {{ kind = \"input\", address = 0, type = \"f32\", word_order = \"big\" }}\n\
         u = {{ kind = \"holding\", address = 0, type = \"f32\" }}\n\
         heartbeat = {{ kind = \"holding\", address = 10 }}\n"
    ));
    let (d1, d2, d3) = (device.clone(), device.clone(), device);
    let probe = FieldProbe {
        written: Box::new(move || d1.borrow().written()),
        lose: Box::new(move || d2.borrow_mut().kill()),
        restore: Box::new(move || d3.borrow_mut().spawn()),
        tick_budget: Duration::from_millis(TIMEOUT_MS) * 5,
        reconnect_within: Duration::from_secs(20),
    };
    Subject::new(
        "modbus (tools/cstr_device.py)",
        sc,
        Kind::Field(probe),
        STEP_U,
        Box::new(move |sc| {
            let _ = &case;
            let mut p = ModbusPlant::from_scenario(sc).expect("the bridge builds");
            let _ = p.connect();
            p
        }),
    )
    .with_report("modbus.json")
    .with_release(connection_probe(port))
}

mod modbus_device {
    hil_plant::plant_conformance_tests!(super::modbus());
}

// ---------------------------------------------------------------------------------------
// OPC UA

fn opcua() -> Subject<OpcuaPlant> {
    let case = scratch("opcua");
    let port = free_port();
    let device = OpcuaDevice::start(
        &case.dir,
        port,
        &["--period", DEVICE_PERIOD, "--substeps", "10"],
    );
    let sc = scenario(&format!(
        "[plant]\nkind = \"opcua\"\nx2_range = [-1.0, 8.0]\n\
         [plant.opcua]\nendpoint = \"{}\"\ntimeout_ms = {TIMEOUT_MS}\n\
         backoff_initial_ms = 30\nbackoff_max_ms = 300\nu_min = -2.0\nu_max = 8.0\n\
         y = {{ node = \"ns=2;s=Reactor.Temperature\" }}\n\
         heartbeat = {{ node = \"ns=2;s=Reactor.Heartbeat\" }}\n\
         [plant.opcua.u]\nnode = \"ns=2;s=Reactor.Cooling\"\ntype = \"double\"\n",
        device.endpoint()
    ));
    let device = Rc::new(RefCell::new(device));
    let (d1, d2, d3) = (device.clone(), device.clone(), device);
    let probe = FieldProbe {
        written: Box::new(move || d1.borrow().written()),
        lose: Box::new(move || d2.borrow_mut().kill()),
        restore: Box::new(move || d3.borrow_mut().spawn()),
        tick_budget: Duration::from_millis(TIMEOUT_MS) * 5,
        // asyncua takes about 5 s to listen again; a loaded host, more.
        reconnect_within: Duration::from_secs(90),
    };
    Subject::new(
        "opcua (tools/cstr_opcua_device.py)",
        sc,
        Kind::Field(probe),
        STEP_U,
        Box::new(move |sc| {
            let _ = &case;
            let mut p = OpcuaPlant::from_scenario(sc).expect("the OPC UA plant builds");
            if let Err(e) = p.link_mut().connect_checked() {
                panic!("the OPC UA device refused the plant: {e}");
            }
            p
        }),
    )
    .with_report(hil_plant::opcua::REPORT_FILE)
    .with_release(connection_probe(port))
}

mod opcua_device {
    hil_plant::plant_conformance_tests!(super::opcua());
}

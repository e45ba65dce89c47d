//! Nothing from the network is trusted: a payload that is not one envelope of the right
//! kind is dropped and counted by cause, never published locally; a good one is published
//! with its sequence number and time stamps unchanged.

use crate::common;

use std::time::{Duration, Instant};

use common::{Case, FakePeer, bridge, free_port, stop, wait_ready};
use hil_bridge::bridge_to_bridge::Kind;
use hil_bridge::bridge_to_bridge::{Body, Envelope, encode};
use hil_bridge::keys::Keys;
use hil_common::samples::{ActuatorCommand, SensorSample};
use hil_common::transport::Transport;
use zenoh::Wait;

#[test]
fn bad_payloads_are_dropped_and_counted_and_good_ones_cross_unchanged() {
    let case = Case::new("untrusted", &["target"]);
    let port = free_port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let args: Vec<String> = [
        "--stack",
        &case.stack,
        "--host",
        "target",
        "--here",
        "controller",
        "--listen",
        &ep,
        "--expect",
        "simpc",
        "--out",
        case.dir.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut b = bridge(&case.dir, "target", &args);
    let peer = FakePeer::connect(&case.stack, "simpc", &ep);
    let names = case.names("target");
    wait_ready(&names, &mut b, &case.dir, "target");

    // What the controller would see: the local sensor service.
    let node = Transport::open(&names, "test").unwrap();
    let sensor = node.sensor_observer().unwrap();
    let key = Keys::new(&case.stack).samples(Kind::Sensor, None);
    let publisher = peer.session.declare_publisher(key).wait().unwrap();
    let good = SensorSample {
        seq: 41,
        k: 41,
        t_sched_ns: 5,
        t_pub_ns: 7,
        y: 0.93,
        ..Default::default()
    };
    let mut v2 = Envelope::new("simpc", 9, Body::Sensor(good));
    v2.version = 2;
    let bad: Vec<Vec<u8>> = vec![
        b"not an envelope".to_vec(),
        vec![0u8; 4096],
        encode(&Envelope::new(
            "simpc",
            9,
            Body::Command(ActuatorCommand::default()),
        )),
        encode(&v2),
        encode(&Envelope::new("sim/pc", 9, Body::Sensor(good))),
    ];
    // A valid probe until one comes through: the bridge's subscription has reached this
    // peer (a put before that is dropped at the source, and would be missing from the
    // counts below without any fault of the bridge's).
    let probe = SensorSample {
        seq: 40,
        k: 40,
        y: 0.5,
        ..good
    };
    let mut got = Vec::new();
    let t0 = Instant::now();
    while got.is_empty() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no probe came through the bridge"
        );
        publisher
            .put(encode(&Envelope::new("simpc", 9, Body::Sensor(probe))))
            .wait()
            .unwrap();
        std::thread::sleep(Duration::from_millis(50));
        sensor.drain_into(&mut got).unwrap();
    }
    for p in bad {
        publisher.put(p).wait().unwrap();
    }
    publisher
        .put(encode(&Envelope::new("simpc", 9, Body::Sensor(good))))
        .wait()
        .unwrap();
    let t0 = Instant::now();
    while got.last() != Some(&good) && t0.elapsed() < Duration::from_secs(10) {
        sensor.drain_into(&mut got).unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    sensor.drain_into(&mut got).unwrap();
    let probes = got.iter().filter(|s| **s == probe).count();
    assert_eq!(
        &got[probes..],
        &[good],
        "after the probes, exactly the good sample, unchanged"
    );
    drop((sensor, node));

    assert!(
        stop(&mut b).success(),
        "{}",
        common::log(&case.dir, "target")
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(case.dir.join("bridge.json")).unwrap())
            .unwrap();
    let s = &r["received"]["sensor"];
    assert_eq!(s["forwarded"], probes as u64 + 1, "{s}");
    assert_eq!(s["oversized"], 1, "{s}");
    assert_eq!(s["wrong_kind"], 1, "{s}");
    assert_eq!(s["malformed"], 3, "garbage, version 2, bad origin: {s}");
}

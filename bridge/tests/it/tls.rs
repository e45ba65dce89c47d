//! Zenoh's TLS transport between two bridges, with mutual authentication by certificates
//! that the test makes itself (a CA and one certificate per host); a bridge whose
//! certificate another CA signed is never let in.

use crate::common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::{Case, bridge, free_port, log, stop, wait_ready};
use hil_common::samples::SensorSample;
use hil_common::transport::Transport;
use rcgen::{BasicConstraints, CertificateParams, IsCa, Issuer, KeyPair};

/// A CA in `dir/<name>-ca.pem` and, for each host, `<host>.pem` and `<host>-key.pem`
/// valid for `localhost`.
fn pki(dir: &Path, name: &str, hosts: &[&str]) {
    let ca_key = KeyPair::generate().unwrap();
    let mut ca = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    let ca_cert = ca.self_signed(&ca_key).unwrap();
    std::fs::write(dir.join(format!("{name}-ca.pem")), ca_cert.pem()).unwrap();
    let issuer = Issuer::from_params(&ca, &ca_key);
    for h in hosts {
        let key = KeyPair::generate().unwrap();
        let cert = CertificateParams::new(vec!["localhost".to_string()])
            .unwrap()
            .signed_by(&key, &issuer)
            .unwrap();
        std::fs::write(dir.join(format!("{h}.pem")), cert.pem()).unwrap();
        std::fs::write(dir.join(format!("{h}-key.pem")), key.serialize_pem()).unwrap();
    }
}

fn tls_args(
    case: &Case,
    host: &str,
    here: &str,
    ca: &str,
    ep_flag: &str,
    ep: &str,
    timeout: &str,
) -> Vec<String> {
    let d = |f: &str| case.dir.join(f).display().to_string();
    [
        "--stack",
        &case.stack,
        "--host",
        host,
        "--here",
        here,
        ep_flag,
        ep,
        "--tls-root-ca",
        &d(&format!("{ca}-ca.pem")),
        "--tls-cert",
        &d(&format!("{host}.pem")),
        "--tls-key",
        &d(&format!("{host}-key.pem")),
        "--peer-timeout-s",
        timeout,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

#[test]
fn two_bridges_link_over_mutual_tls_and_a_stranger_is_refused() {
    let case = Case::new("tls", &["simpc", "target", "intruder"]);
    pki(&case.dir, "rig", &["simpc", "target"]);
    pki(&case.dir, "other", &["intruder"]);
    let port = free_port();
    let listen = format!("tls/localhost:{port}");
    let mut sim_args = tls_args(
        &case,
        "simpc",
        "plant,monitor",
        "rig",
        "--listen",
        &listen,
        "20",
    );
    sim_args.extend(["--out".to_string(), case.dir.display().to_string()]);
    let mut sim = bridge(&case.dir, "simpc", &sim_args);
    let mut tgt = bridge(
        &case.dir,
        "target",
        &tls_args(
            &case,
            "target",
            "controller",
            "rig",
            "--connect",
            &listen,
            "20",
        ),
    );
    let (sim_n, tgt_n) = (case.names("simpc"), case.names("target"));
    wait_ready(&sim_n, &mut sim, &case.dir, "simpc");
    wait_ready(&tgt_n, &mut tgt, &case.dir, "target");

    // A sensor sample published on the plant's host arrives on the controller's.
    let plant = Transport::open(&sim_n, "plant").unwrap();
    let mut tx = plant.sensor_sender().unwrap();
    let ctl = Transport::open(&tgt_n, "test").unwrap();
    let rx = ctl.sensor_observer().unwrap();
    let mut got = Vec::new();
    let t0 = Instant::now();
    while got.is_empty() && t0.elapsed() < Duration::from_secs(10) {
        tx.send(SensorSample {
            k: 3,
            y: 1.25,
            ..Default::default()
        })
        .unwrap();
        std::thread::sleep(Duration::from_millis(50));
        rx.drain_into(&mut got).unwrap();
    }
    assert!(
        !got.is_empty(),
        "nothing crossed over TLS:\n{}\n{}",
        log(&case.dir, "simpc"),
        log(&case.dir, "target")
    );
    assert_eq!((got[0].k, got[0].y), (3, 1.25));

    // A bridge whose certificate another CA signed, trusting only that CA, never becomes a
    // peer: it gives up after its timeout, and the rig's bridges never count it.
    let stranger = bridge(
        &case.dir,
        "intruder",
        &tls_args(
            &case,
            "intruder",
            "controller",
            "other",
            "--connect",
            &listen,
            "3",
        ),
    );
    let out = stranger.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let said = log(&case.dir, "intruder");
    assert!(
        said.contains("did not appear") && said.contains(&listen),
        "{said}"
    );
    drop((tx, plant, rx, ctl));
    assert!(stop(&mut tgt).success());
    assert!(stop(&mut sim).success());
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(case.dir.join("bridge.json")).unwrap())
            .unwrap();
    let peers: Vec<&String> = r["peers"].as_object().unwrap().keys().collect();
    assert_eq!(peers, ["target"], "{r:#}");
}

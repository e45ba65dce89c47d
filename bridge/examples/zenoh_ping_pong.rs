//! Bare Zenoh ping-pong of one bridged sample's payload: the baseline the bridge's overhead
//! is measured against (`bench/multihost.sh`).
//!
//! ```text
//! zenoh_ping_pong pong --listen tcp/127.0.0.1:7450
//! zenoh_ping_pong ping --connect tcp/127.0.0.1:7450 --samples 3000 --period-ms 10
//! ```
//!
//! `ping` puts an encoded `SensorSample` envelope (the bytes a bridge puts for every sensor
//! sample) on `bench/ping` every `--period-ms`, `pong` puts each one back on `bench/pong`,
//! and `ping` records each round trip (HDR, ns) and prints one JSON line: count, p50, p90,
//! p99, max in µs, and the process's CPU time per round trip. Both sides use the bridge's
//! session settings (peer mode, scouting off, the same lease) and its QoS (congestion
//! control `Block`, priority `RealTime`, express), so the two differ only by what the
//! bridge adds: shared memory on both ends, the queues and threads, the accounting.

use std::sync::mpsc::{RecvTimeoutError, sync_channel};
use std::time::{Duration, Instant};

use hil_bridge::bridge_to_bridge::{Body, Envelope, encode};
use hil_common::clock::now_ns;
use hil_common::samples::SensorSample;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Config, Wait};

fn session(listen: Option<&str>, connect: Option<&str>) -> zenoh::Session {
    let mut c = Config::default();
    let set = |c: &mut Config, k: &str, v: String| {
        c.insert_json5(k, &v).unwrap_or_else(|e| panic!("{k}: {e}"))
    };
    set(&mut c, "mode", "\"peer\"".into());
    set(&mut c, "scouting/multicast/enabled", "false".into());
    set(&mut c, "scouting/gossip/enabled", "false".into());
    set(&mut c, "transport/link/tx/lease", "1000".into());
    set(&mut c, "transport/link/tx/keep_alive", "4".into());
    if let Some(l) = listen {
        set(&mut c, "listen/endpoints", format!("[\"{l}\"]"));
    }
    if let Some(e) = connect {
        set(&mut c, "connect/endpoints", format!("[\"{e}\"]"));
        set(&mut c, "connect/timeout_ms", "-1".into());
        set(&mut c, "connect/exit_on_failure", "false".into());
    }
    zenoh::open(c).wait().expect("a Zenoh session")
}

fn cpu_s() -> f64 {
    // SAFETY: getrusage fills the zeroed struct we own.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: as above.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(ru.ru_utime) + s(ru.ru_stime)
}

fn arg(args: &[String], flag: &str) -> Option<String> {
    args.iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: zenoh_ping_pong pong --listen EP | ping --connect EP [--samples N] [--period-ms MS]";
    match args.first().map(String::as_str) {
        Some("pong") => {
            let s = session(Some(&arg(&args, "--listen").expect(usage)), None);
            let back = s
                .declare_publisher("bench/pong")
                .congestion_control(CongestionControl::Block)
                .priority(Priority::RealTime)
                .express(true)
                .wait()
                .unwrap();
            let _sub = s
                .declare_subscriber("bench/ping")
                .callback(move |sample| {
                    let _ = back.put(sample.payload().clone()).wait();
                })
                .wait()
                .unwrap();
            loop {
                std::thread::sleep(Duration::from_secs(3600));
            }
        }
        Some("ping") => {
            let n: u64 = arg(&args, "--samples").map_or(3000, |v| v.parse().expect("--samples N"));
            let period = Duration::from_millis(
                arg(&args, "--period-ms").map_or(10, |v| v.parse().expect("--period-ms MS")),
            );
            let s = session(None, Some(&arg(&args, "--connect").expect(usage)));
            let (tx, rx) = sync_channel::<u64>(64);
            let _sub = s
                .declare_subscriber("bench/pong")
                .callback(move |_| {
                    let _ = tx.try_send(now_ns());
                })
                .wait()
                .unwrap();
            let ping = s
                .declare_publisher("bench/ping")
                .congestion_control(CongestionControl::Block)
                .priority(Priority::RealTime)
                .express(true)
                .wait()
                .unwrap();
            // Wait for the pong side: answers to a warm-up ping.
            let t0 = Instant::now();
            loop {
                let y = SensorSample {
                    seq: 0,
                    k: 0,
                    t_pub_ns: now_ns(),
                    y: 0.5,
                    ..Default::default()
                };
                ping.put(encode(&Envelope::new("sim-pc", now_ns(), Body::Sensor(y))))
                    .wait()
                    .unwrap();
                if rx.recv_timeout(Duration::from_millis(200)).is_ok() {
                    break;
                }
                assert!(
                    t0.elapsed() < Duration::from_secs(30),
                    "no pong within 30 s"
                );
            }
            std::thread::sleep(Duration::from_millis(200));
            while rx.try_recv().is_ok() {}
            let mut h =
                hdrhistogram::Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).unwrap();
            let (mut lost, cpu0) = (0u64, cpu_s());
            let mut next = Instant::now();
            for k in 1..=n {
                next += period;
                let t1 = now_ns();
                let y = SensorSample {
                    seq: k,
                    k,
                    t_pub_ns: t1,
                    y: 0.5,
                    ..Default::default()
                };
                ping.put(encode(&Envelope::new("sim-pc", now_ns(), Body::Sensor(y))))
                    .wait()
                    .unwrap();
                match rx.recv_timeout(Duration::from_secs(1)) {
                    Ok(t4) => h.record(t4.saturating_sub(t1).max(1)).unwrap(),
                    Err(RecvTimeoutError::Timeout) => lost += 1,
                    Err(RecvTimeoutError::Disconnected) => break,
                }
                if let Some(d) = next.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
            }
            let us = |q: f64| h.value_at_quantile(q) as f64 / 1000.0;
            println!(
                "{{\"count\":{},\"lost\":{lost},\"p50_us\":{:.1},\"p90_us\":{:.1},\"p99_us\":{:.1},\"max_us\":{:.1},\"payload_bytes\":{},\"ping_cpu_us_per_round_trip\":{:.1}}}",
                h.len(),
                us(0.5),
                us(0.9),
                us(0.99),
                h.max() as f64 / 1000.0,
                encode(&Envelope::new(
                    "sim-pc",
                    0,
                    Body::Sensor(SensorSample::default())
                ))
                .len(),
                (cpu_s() - cpu0) * 1e6 / h.len().max(1) as f64,
            );
        }
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    }
}

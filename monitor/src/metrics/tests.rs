use super::*;
use hil_common::samples::Setpoint;
use hil_common::services::StackNames;

fn rec(sample: Sample) -> Record {
    Record {
        t_recv_ns: 0,
        sample,
    }
}

fn value(text: &str, line_start: &str) -> f64 {
    text.lines()
        .find(|l| l.starts_with(line_start))
        .unwrap_or_else(|| panic!("no `{line_start}` in\n{text}"))
        .rsplit(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn records_become_counters_gauges_and_histograms() {
    let mut m = Metrics::new("demo");
    for k in 0..10u64 {
        if k == 5 {
            continue; // a lost sensor and command
        }
        m.observe(&rec(Sample::Sensor(SensorSample {
            seq: k,
            k,
            t_sched_ns: 1_000_000 * k,
            t_pub_ns: 1_000_000 * k + 10_000,
            y: 2.0,
            quality: if k == 3 { quality::BAD_READ } else { 0 },
            ..Default::default()
        })));
        m.observe(&rec(Sample::Command(ActuatorCommand {
            seq: k,
            k,
            t_send_ns: 1_000_000 * k + 60_000,
            compute_ns: 2_000,
            u: 0.3,
            y_r: 3.0,
            ..Default::default()
        })));
    }
    let stats = |seq, misses| {
        Sample::Stats(Stats {
            seq,
            source: stats_source::PLANT,
            misses_command_late: misses,
            watchdog_trips: misses / 2,
            ..Default::default()
        })
    };
    m.observe(&rec(stats(0, 4)));
    m.observe(&rec(stats(1, 6)));
    m.observe(&rec(stats(0, 1))); // the plant restarted: +1
    m.observe(&rec(Sample::Setpoint(Setpoint {
        value: 2.5,
        ..Default::default()
    })));
    m.set_rss("plant", 4096);
    let t = m.encode();
    assert_eq!(
        value(&t, "hil_samples_total{stack=\"demo\",service=\"sensor\"}"),
        9.0
    );
    assert_eq!(
        value(
            &t,
            "hil_samples_lost_total{stack=\"demo\",service=\"command\"}"
        ),
        1.0
    );
    assert_eq!(
        value(
            &t,
            "hil_deadline_misses_total{stack=\"demo\",cause=\"command_late\"}"
        ),
        7.0
    );
    assert_eq!(value(&t, "hil_watchdog_trips_total{stack=\"demo\"}"), 3.0);
    assert_eq!(
        value(&t, "hil_restarts_total{stack=\"demo\",process=\"plant\"}"),
        1.0
    );
    assert_eq!(
        value(&t, "hil_bad_quality_samples_total{stack=\"demo\"}"),
        1.0
    );
    assert_eq!(value(&t, "hil_y_r{stack=\"demo\"}"), 3.0);
    assert_eq!(value(&t, "hil_setpoint{stack=\"demo\"}"), 2.5);
    assert_eq!(value(&t, "hil_tick{stack=\"demo\"}"), 9.0);
    assert_eq!(
        value(&t, "hil_rss_bytes{stack=\"demo\",process=\"plant\"}"),
        4096.0
    );
    // 9 ticks of 50 µs: all in the (32 µs, 64 µs] bucket.
    assert_eq!(
        value(&t, "hil_sensor_to_command_seconds_count{stack=\"demo\"}"),
        9.0
    );
    assert_eq!(
        value(
            &t,
            "hil_sensor_to_command_seconds_bucket{stack=\"demo\",le=\"0.000032\"}"
        ),
        0.0,
        "{t}"
    );
    assert_eq!(
        value(
            &t,
            "hil_sensor_to_command_seconds_bucket{stack=\"demo\",le=\"0.000064\"}"
        ),
        9.0
    );
    assert!(t.trim_end().ends_with("# EOF"));
}

#[test]
fn the_endpoint_serves_the_text_and_closes_when_dropped() {
    let m = Arc::new(Mutex::new(Metrics::new("x")));
    let names = StackNames::new(&format!("metrics{}", std::process::id())).unwrap();
    let srv = MetricsServer::start("127.0.0.1:0".parse().unwrap(), m.clone(), names).unwrap();
    let addr = srv.addr();
    let get = |path: &str| -> std::io::Result<String> {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(addr)?;
        write!(s, "GET {path} HTTP/1.0\r\nHost: x\r\n\r\n")?;
        let mut out = String::new();
        s.read_to_string(&mut out)?;
        Ok(out)
    };
    let r = get("/metrics").unwrap();
    assert!(r.starts_with("HTTP/1.0 200"), "{r}");
    assert!(
        r.contains(server::CONTENT_TYPE)
            && r.contains("hil_samples_total{stack=\"x\",service=\"sensor\"} 0"),
        "{r}"
    );
    assert!(get("/nope").unwrap().starts_with("HTTP/1.0 404"));
    drop(srv);
    assert!(get("/metrics").is_err(), "the socket must be closed");
}

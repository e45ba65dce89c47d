use hil_monitor::*;
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let recs = record::read_file(std::path::Path::new(&p)).unwrap();
    let meta = RunMeta {
        scenario: "fig3".into(),
        law: "uhpc".into(),
        time_mode: TimeMode::RealTime { time_scale: 300.0 },
        ts_s: 0.3,
        expected_samples: 2000,
        phi: report::PhiParams {
            lambda: 4.0,
            ny: 6,
            d: 1,
        },
    };
    let mut s = Session::create(
        std::path::Path::new("/tmp/replot"),
        meta,
        RecorderConfig::new(0.3, (4.0, 6, 1)),
    )
    .unwrap();
    for r in &recs {
        s.record(r).unwrap();
    }
    let rep = s.finish(EndReason::EndOfRun, None).unwrap();
    println!("{}", rep.one_line());
}

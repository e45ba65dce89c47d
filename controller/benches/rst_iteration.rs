//! One control-law iteration per law (issue: performance; paper Table 4 runtimes).
//!
//! `cargo bench -p hil-controller --bench rst_iteration`. The paper reports 6.3 µs (UHPC),
//! 5.1 µs (GPC), 6.2 µs (GMV) and 4.1 µs (PID) per iteration in MATLAB on an i5-8250U.

use criterion::{Criterion, criterion_group, criterion_main};
use hil_common::ReferenceSchedule;
use hil_common::scenario::{ControllerSpec, LawKind, Limits, ReferenceSpec};
use hil_controller::design::design;
use hil_controller::{Carma, Controller};
use std::hint::black_box;

fn controller(law: LawKind, ny: Option<usize>, lambda: f64) -> Controller {
    let m = Carma::paper();
    let spec = ControllerSpec::new(law, ny, lambda);
    let law = design(&m, &spec, 0.3).unwrap();
    Controller::new(
        law,
        Limits::default(),
        0.0,
        ReferenceSchedule::new(&ReferenceSpec::default(), 0.3),
    )
}

fn bench(c: &mut Criterion) {
    let cases = [
        ("uhpc_ny18_l10", controller(LawKind::Uhpc, Some(18), 10.0)),
        (
            "uhpc_ny1000_l10",
            controller(LawKind::Uhpc, Some(1000), 10.0),
        ),
        (
            "gpc_ny18_nu18_l10",
            controller(LawKind::Gpc, Some(18), 10.0),
        ),
        ("gmv_l15", controller(LawKind::Gmv, None, 15.0)),
        ("pid_gmv_derived", controller(LawKind::Pid, None, 0.0)),
    ];
    let mut g = c.benchmark_group("rst_iteration");
    for (name, ctl) in cases {
        let mut ctl = ctl;
        let mut k = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % 2000;
                black_box(ctl.step(black_box(k), black_box(1.0 + (k % 7) as f64 * 1e-3)))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

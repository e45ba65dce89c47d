//! Design cost against the horizon: UHPC through state space (eqs 15-21), through the
//! Diophantine equations (6) and (8), with F and H from repeated squaring of 𝐀, and GPC.
//!
//! `cargo bench -p hil-controller --bench design_cost` prints a table and writes
//! `target/bench/design_cost.csv`. Time is the median of repeated designs (wall clock);
//! residuals are max |C − ΔA E − q^-Ny F| and |B − ΔA J − q^-(Ny−d) H| relative to the
//! largest coefficient involved (see `design::diophantine::residuals`).
//! Run without `--bench` (as `cargo test --benches` does) or with `HIL_BENCH_QUICK=1`, it
//! runs a few horizons once: the smoke test of the suite.

use hil_common::scenario::LawKind;
use hil_controller::Carma;
use hil_controller::design::design_uhpc;
use hil_controller::design::diophantine::{predictor_diophantine, residuals};
use hil_controller::design::gpc::design_gpc;
use hil_controller::design::statespace::StateSpace;
use hil_controller::design::uhpc::{Predictor, predictor_state_space};
use hil_controller::poly::Poly;
use nalgebra::DMatrix;
use std::hint::black_box;
use std::io::Write;
use std::time::Instant;

fn median_time<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            black_box(f());
            t.elapsed().as_secs_f64()
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// F = 𝐀^{Ny−1}𝚪 and H = 𝐀^{Ny−d}𝐁 with the matrix powers formed by repeated squaring
/// (E and J as in the state-space route).
fn predictor_squaring(m: &Carma, ny: usize) -> Predictor {
    let ss = StateSpace::observable_canonical(&m.design_a(), &m.b, &m.c);
    let pow = |mut e: usize| {
        let n = ss.order();
        let mut base = ss.a.clone();
        let mut acc = DMatrix::<f64>::identity(n, n);
        while e > 0 {
            if e & 1 == 1 {
                acc = &acc * &base;
            }
            base = &base * &base;
            e >>= 1;
        }
        acc
    };
    let mut p = predictor_state_space(m, ny).unwrap();
    p.f = Poly::new(
        (pow(ny - 1) * &ss.gamma)
            .iter()
            .copied()
            .collect::<Vec<_>>(),
    );
    p.h = Poly::new((pow(ny - m.d) * &ss.b).iter().copied().collect::<Vec<_>>());
    p
}

/// Largest coefficient difference between two predictors relative to the largest
/// coefficient of the pair.
fn max_rel_diff(a: &Predictor, b: &Predictor) -> f64 {
    let mut diff = 0.0f64;
    let mut scale = 0.0f64;
    for (x, y) in [(&a.e, &b.e), (&a.f, &b.f), (&a.h, &b.h), (&a.j, &b.j)] {
        for i in 0..x.len().max(y.len()) {
            diff = diff.max((x.coeff(i) - y.coeff(i)).abs());
            scale = scale.max(x.coeff(i).abs()).max(y.coeff(i).abs());
        }
    }
    diff / scale.max(f64::MIN_POSITIVE)
}

fn main() {
    let quick =
        std::env::var_os("HIL_BENCH_QUICK").is_some() || !std::env::args().any(|a| a == "--bench");
    let m = Carma::paper();
    let horizons: Vec<usize> = if quick {
        vec![1, 10, 100]
    } else {
        vec![1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000]
    };
    let gpc_max = if quick { 100 } else { 1000 };
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    let mut csv = std::fs::File::create(dir.join("design_cost.csv")).unwrap();
    writeln!(csv, "ny,uhpc_ss_s,uhpc_ss_res6,uhpc_ss_res8,dioph_s,dioph_res6,dioph_res8,squaring_res6,squaring_res8,ss_vs_dioph,gpc_s").unwrap();
    println!(
        "{:>6} | {:>11} {:>9} {:>9} | {:>11} {:>9} {:>9} | {:>9} {:>9} | {:>9} | {:>11}",
        "Ny",
        "UHPC SS s",
        "res(6)",
        "res(8)",
        "Dioph s",
        "res(6)",
        "res(8)",
        "sq res(6)",
        "sq res(8)",
        "SS~Dioph",
        "GPC s"
    );
    for &ny in &horizons {
        let reps = if quick { 1 } else { (2000 / ny).clamp(5, 200) };
        let t_ss = median_time(reps, || design_uhpc(&m, ny, 10.0, LawKind::Uhpc).unwrap());
        let t_di = median_time(reps, || predictor_diophantine(&m, ny).unwrap());
        let (s6, s8) = residuals(&m, ny, &predictor_state_space(&m, ny).unwrap());
        let (d6, d8) = residuals(&m, ny, &predictor_diophantine(&m, ny).unwrap());
        let (q6, q8) = residuals(&m, ny, &predictor_squaring(&m, ny));
        let agree = max_rel_diff(
            &predictor_state_space(&m, ny).unwrap(),
            &predictor_diophantine(&m, ny).unwrap(),
        );
        let t_gpc = (ny <= gpc_max).then(|| {
            median_time(if quick { 1 } else { (200 / ny).clamp(3, 50) }, || {
                design_gpc(&m.with_unit_c(), ny, ny, 10.0).unwrap()
            })
        });
        println!(
            "{ny:>6} | {t_ss:>11.3e} {s6:>9.1e} {s8:>9.1e} | {t_di:>11.3e} {d6:>9.1e} {d8:>9.1e} | {q6:>9.1e} {q8:>9.1e} | {agree:>9.1e} | {:>11}",
            t_gpc.map_or("—".into(), |t| format!("{t:.3e}"))
        );
        writeln!(
            csv,
            "{ny},{t_ss:e},{s6:e},{s8:e},{t_di:e},{d6:e},{d8:e},{q6:e},{q8:e},{agree:e},{}",
            t_gpc.map_or(String::new(), |t| format!("{t:e}"))
        )
        .unwrap();
    }
    println!("wrote {}", dir.join("design_cost.csv").display());
}

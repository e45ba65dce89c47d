//! Identification on data from known linear CARMA systems.

use hil_controller::ident::arx::arx;
use hil_controller::ident::els::{ElsOptions, els};
use hil_controller::ident::prbs::Prbs;
use hil_controller::ident::validate::{predict_one_step, r_squared};
use hil_controller::ident::{IdentError, Orders};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, Normal};

/// y from A y = q^-1 B u + C ξ with ξ ~ N(0, σ²).
fn carma_data(
    a: &[f64],
    b: &[f64],
    c: &[f64],
    sigma: f64,
    n: usize,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma).unwrap();
    let mut prbs = Prbs::new(1.0, 0.0, 3, seed as u32 + 1);
    let u: Vec<f64> = (0..n).map(|_| prbs.next_value()).collect();
    let xi: Vec<f64> = (0..n).map(|_| noise.sample(&mut rng)).collect();
    let mut y = vec![0.0; n];
    for k in 0..n {
        let mut v = xi[k];
        for i in 1..a.len() {
            if k >= i {
                v -= a[i] * y[k - i];
            }
        }
        for (i, bi) in b.iter().enumerate() {
            if k > i {
                v += bi * u[k - 1 - i];
            }
        }
        for i in 1..c.len() {
            if k >= i {
                v += c[i] * xi[k - i];
            }
        }
        y[k] = v;
    }
    (u, y)
}

const A: [f64; 3] = [1.0, -1.5, 0.7];
const B: [f64; 2] = [1.0, 0.5];
const C: [f64; 3] = [1.0, -0.8, 0.2];

#[test]
fn els_recovers_a_b_c_within_five_standard_errors() {
    let sigma = 0.2;
    let (u, y) = carma_data(&A, &B, &C, sigma, 6000, 11);
    let o = Orders {
        na: 2,
        nb: 1,
        nc: 2,
        d: 1,
    };
    let m = els(&u, &y, o, ElsOptions::default()).unwrap();
    let truth = [A[1], A[2], B[0], B[1], C[1], C[2]];
    let est = [m.a[1], m.a[2], m.b[0], m.b[1], m.c[1], m.c[2]];
    // The tolerance is the estimator's own asymptotic standard error σ̂·sqrt(P_ii) (which
    // scales as σ/sqrt(N)): 5 of them, a 1-in-10^6 miss for a Gaussian estimate.
    for i in 0..6 {
        let se = m.param_variance[i].sqrt();
        assert!(
            (est[i] - truth[i]).abs() < 5.0 * se.max(1e-3),
            "θ{i}: {} vs {} (se {se:.2e})",
            est[i],
            truth[i]
        );
    }
    // σ̂² estimates the noise variance.
    assert!(
        (m.noise_variance / (sigma * sigma) - 1.0).abs() < 0.1,
        "σ̂² = {}",
        m.noise_variance
    );
}

#[test]
fn els_beats_arx_on_coloured_noise() {
    let (u, y) = carma_data(&A, &B, &C, 0.6, 6000, 5);
    let e = els(
        &u,
        &y,
        Orders {
            na: 2,
            nb: 1,
            nc: 2,
            d: 1,
        },
        ElsOptions::default(),
    )
    .unwrap();
    let x = arx(&u, &y, 2, 1, 1).unwrap();
    let err = |a: &[f64], b: &[f64]| {
        (a[1] - A[1])
            .abs()
            .max((a[2] - A[2]).abs())
            .max((b[0] - B[0]).abs())
            .max((b[1] - B[1]).abs())
    };
    let (ee, ex) = (err(&e.a, &e.b), err(&x.a, &x.b));
    println!("ELS {ee:.4} ARX {ex:.4}");
    assert!(ee * 3.0 < ex, "ELS error {ee:.4} vs ARX error {ex:.4}");
    // ... and predicts better one step ahead on fresh data.
    let (uv, yv) = carma_data(&A, &B, &C, 0.6, 3000, 99);
    let r2e = r_squared(&yv, &predict_one_step(&e, &uv, &yv), 10);
    let r2x = r_squared(&yv, &predict_one_step(&x, &uv, &yv), 10);
    assert!(r2e > r2x, "R² ELS {r2e} vs ARX {r2x}");
}

#[test]
fn bad_data_is_refused() {
    let o = Orders {
        na: 2,
        nb: 1,
        nc: 2,
        d: 1,
    };
    let (u, y) = carma_data(&A, &B, &C, 0.1, 500, 1);
    assert!(matches!(
        els(&u[..30], &y[..30], o, ElsOptions::default()),
        Err(IdentError::TooShort { .. })
    ));
    let flat = vec![0.5; 500];
    let e = els(&flat, &y, o, ElsOptions::default()).unwrap_err();
    assert!(matches!(e, IdentError::ConstantInput { .. }), "{e}");
    let mut bad = y.clone();
    bad[123] = f64::NAN;
    let e = els(&u, &bad, o, ElsOptions::default()).unwrap_err();
    assert_eq!(e.to_string(), "y[123] = NaN is not a finite number");
    assert!(matches!(
        els(&u, &y[..499], o, ElsOptions::default()),
        Err(IdentError::LengthMismatch { .. })
    ));
    let e = els(
        &u,
        &y,
        o,
        ElsOptions {
            forgetting: 1.5,
            ..ElsOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("forgetting") && e.to_string().contains("1.5"));
}

#[test]
fn els_over_stretches_never_reaches_across_a_hole() {
    use hil_controller::ident::els::els_stretches;
    let o = Orders {
        na: 2,
        nb: 1,
        nc: 0,
        d: 1,
    };
    // Noise-free ARX data from two separate runs (different seeds, so different states),
    // one after the other: a regressor across the junction would mix them.
    let (mut u, mut y) = carma_data(&A, &B, &[1.0], 0.0, 400, 3);
    let (u2, y2) = carma_data(&A, &B, &[1.0], 0.0, 400, 4);
    let (u2, y2): (Vec<f64>, Vec<f64>) = (u2[200..].to_vec(), y2[200..].to_vec());
    u.extend(&u2);
    y.extend(&y2);
    let truth = [A[1], A[2], B[0], B[1]];
    let est = |m: &hil_controller::ident::Identified| [m.a[1], m.a[2], m.b[0], m.b[1]];
    let m = els_stretches(&u, &y, &[0..400, 400..600], o, ElsOptions::default()).unwrap();
    for (e, t) in est(&m).iter().zip(truth) {
        assert!((e - t).abs() < 1e-6, "{:?} against {truth:?}", est(&m));
    }
    // As one record the junction's regressors are wrong, and it shows.
    let whole = els(&u, &y, o, ElsOptions::default()).unwrap();
    let off = est(&whole)
        .iter()
        .zip(truth)
        .map(|(e, t)| (e - t).abs())
        .fold(0.0, f64::max);
    assert!(off > 1e-4, "{:?}", est(&whole));
    // On one stretch it is exactly `els`.
    let all = 0..u.len();
    let one = els_stretches(&u, &y, std::slice::from_ref(&all), o, ElsOptions::default()).unwrap();
    assert_eq!(one, whole);
}

#[test]
fn els_over_stretches_counts_only_what_the_stretches_make_usable() {
    use hil_controller::ident::els::els_stretches;
    let o = Orders {
        na: 2,
        nb: 1,
        nc: 0,
        d: 1,
    };
    let (u, y) = carma_data(&A, &B, &[1.0], 0.1, 400, 5);
    // lag 2, 4 parameters: 42 samples needed; 20 stretches of 4 give 20 · 2 + 2 = 42.
    let fours: Vec<_> = (0..20).map(|i| i * 5..i * 5 + 4).collect();
    assert!(els_stretches(&u, &y, &fours, o, ElsOptions::default()).is_ok());
    // 20 of 3 give 20 + 2 = 22: too short, though they hold 60 samples.
    let threes: Vec<_> = (0..20).map(|i| i * 5..i * 5 + 3).collect();
    assert_eq!(
        els_stretches(&u, &y, &threes, o, ElsOptions::default()),
        Err(IdentError::TooShort {
            n: 22,
            params: 4,
            need: 42
        })
    );
    // Out of order, overlapping or beyond the data: refused, naming the stretch.
    for bad in [
        vec![10..20, 5..30],
        vec![0..10, 8..30],
        vec![0..10, 20..401],
    ] {
        let e = els_stretches(&u, &y, &bad, o, ElsOptions::default()).unwrap_err();
        assert!(
            matches!(
                e,
                IdentError::Invalid {
                    field: "stretches",
                    ..
                }
            ),
            "{e:?}"
        );
    }
}

//! Control design against the paper: matrices, Diophantine agreement, special cases, counts.

use hil_common::scenario::{ControllerSpec, LawKind, ModelSpec};
use hil_controller::Carma;
use hil_controller::design::diophantine::{predictor_diophantine, residuals};
use hil_controller::design::gpc::design_gpc;
use hil_controller::design::pid::{design_pid, gmv_derived_gains};
use hil_controller::design::statespace::StateSpace;
use hil_controller::design::uhpc::predictor_state_space;
use hil_controller::design::{design, design_uhpc};
use hil_controller::poly::Poly;
use hil_controller::rst::PidGains;
use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, Uniform};

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

fn spec(law: LawKind, ny: Option<usize>, lambda: f64) -> ControllerSpec {
    ControllerSpec::new(law, ny, lambda)
}

#[test]
fn reproduces_the_papers_nominal_and_augmented_matrices() {
    let m = Carma::paper();
    let nominal = StateSpace::observable_canonical(&m.a, &m.b, &m.c);
    assert_eq!(
        nominal.a,
        DMatrix::from_row_slice(2, 2, &[1.8419, 1.0, -0.8422, 0.0])
    );
    assert_eq!(nominal.b, DVector::from_vec(vec![0.0900, -0.0888]));
    assert_eq!(nominal.c, DMatrix::from_row_slice(1, 2, &[1.0, 0.0]));
    assert!(close(nominal.gamma.as_slice(), &[1.7738, -0.8823], 1e-12));

    let aug = StateSpace::observable_canonical(&m.design_a(), &m.b, &m.c);
    let want_a = [2.8419, 1.0, 0.0, -2.6841, 0.0, 1.0, 0.8422, 0.0, 0.0];
    assert!(
        close(aug.a.transpose().as_slice(), &want_a, 1e-12),
        "{}",
        aug.a
    );
    assert_eq!(aug.b, DVector::from_vec(vec![0.0900, -0.0888, 0.0]));
    assert_eq!(aug.c, DMatrix::from_row_slice(1, 3, &[1.0, 0.0, 0.0]));
    assert!(
        close(aug.gamma.as_slice(), &[2.7738, -2.7242, 0.8422], 1e-12),
        "{}",
        aug.gamma
    );
}

fn assert_routes_agree(m: &Carma, ny: usize) {
    let ss = predictor_state_space(m, ny).unwrap();
    let di = predictor_diophantine(m, ny).unwrap();
    let scale = |p: &Poly| p.coeffs().iter().fold(1.0f64, |a, v| a.max(v.abs()));
    for (name, a, b) in [
        ("E", &ss.e, &di.e),
        ("F", &ss.f, &di.f),
        ("H", &ss.h, &di.h),
        ("J", &ss.j, &di.j),
    ] {
        assert_eq!(a.len(), b.len(), "{name} length at Ny = {ny}");
        let tol = 1e-9 * scale(a).max(scale(b));
        assert!(
            close(a.coeffs(), b.coeffs(), tol),
            "{name} differs at Ny = {ny}: {a:?} vs {b:?}"
        );
    }
    // Both satisfy eqs (6) and (8).
    let (r6, r8) = residuals(m, ny, &ss);
    assert!(
        r6 < 1e-12 && r8 < 1e-12,
        "state-space residuals {r6:e} {r8:e} at Ny = {ny}"
    );
}

#[test]
fn state_space_and_diophantine_agree_on_the_paper_model_for_ny_1_to_200() {
    let m = Carma::paper();
    for ny in 1..=200 {
        assert_routes_agree(&m, ny);
    }
    // and on the positional (CARMA) model
    let spec = ModelSpec {
        incremental: false,
        ..ModelSpec::default()
    };
    let m = Carma::from_spec(&spec).unwrap();
    for ny in 1..=200 {
        assert_routes_agree(&m, ny);
    }
}

/// A random monic polynomial with all roots inside radius `rmax`, from real and complex pairs.
fn random_stable(rng: &mut ChaCha8Rng, order: usize, rmax: f64) -> Poly {
    let mag = Uniform::new(0.0, rmax).unwrap();
    let ang = Uniform::new(0.0, std::f64::consts::PI).unwrap();
    let mut p = Poly::one();
    let mut left = order;
    while left > 0 {
        if left >= 2 && ang.sample(rng) > 1.5 {
            let (r, w) = (mag.sample(rng), ang.sample(rng));
            p = &p * &Poly::new([1.0, -2.0 * r * w.cos(), r * r]);
            left -= 2;
        } else {
            let r = mag.sample(rng) * if ang.sample(rng) > 1.57 { 1.0 } else { -1.0 };
            p = &p * &Poly::new([1.0, -r]);
            left -= 1;
        }
    }
    p
}

#[test]
fn state_space_and_diophantine_agree_on_random_stable_models() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let ord = Uniform::new_inclusive(1usize, 4).unwrap();
    let coef = Uniform::new(-1.0, 1.0).unwrap();
    for case in 0..40 {
        let (na, nb, nc) = (
            ord.sample(&mut rng),
            ord.sample(&mut rng) - 1,
            ord.sample(&mut rng) - 1,
        );
        let a = random_stable(&mut rng, na, 0.95);
        let c = random_stable(&mut rng, nc, 0.9);
        let b: Vec<f64> = (0..=nb).map(|_| coef.sample(&mut rng)).collect();
        let d = 1 + case % 3;
        let spec = ModelSpec {
            a: a.coeffs().to_vec(),
            b,
            c: c.coeffs().to_vec(),
            d,
            incremental: case % 2 == 0,
        };
        let m = Carma::from_spec(&spec).unwrap();
        for ny in d..=d + 199 {
            assert_routes_agree(&m, ny);
        }
    }
}

#[test]
fn ny_equal_d_is_gmv_and_lambda_zero_is_mv() {
    for d in 1..=3 {
        let spec = ModelSpec {
            d,
            ..ModelSpec::default()
        };
        let m = Carma::from_spec(&spec).unwrap();
        // Classic GMV (Clarke & Gawthrop 1975): C = ΔA E + q^-d F with deg E = d − 1,
        // R = B E + λ C, S = F, T = C.
        let a = m.design_a();
        let e = Poly::new(m.c.series_div(&a, d));
        let rem = &m.c - &(&a * &e);
        let f: Vec<f64> = (0..3).map(|i| rem.coeff(d + i)).collect();
        for lambda in [0.0, 0.5, 15.0] {
            let r_gmv = &(&m.b * &e) + &m.c.scaled(lambda);
            let kind = if lambda == 0.0 {
                LawKind::Mv
            } else {
                LawKind::Gmv
            };
            let law = design(&m, &spec_for(kind, lambda), 0.3).unwrap();
            assert_eq!(law.ny, d);
            assert!(
                close(law.r.coeffs(), r_gmv.normalized().coeffs(), 1e-12),
                "d={d} λ={lambda}: {:?} vs {r_gmv:?}",
                law.r
            );
            assert!(close(law.s.coeffs(), &f, 1e-12));
            assert_eq!(law.t, m.c);
            // and UHPC at Ny = d is the same law
            let u = design_uhpc(&m, d, lambda, LawKind::Uhpc).unwrap();
            assert_eq!((u.r, u.s), (law.r, law.s));
        }
    }
    // MV refuses a weighting, GMV refuses a horizon other than d.
    let m = Carma::paper();
    assert!(
        design(&m, &spec_for(LawKind::Mv, 1.0), 0.3)
            .unwrap_err()
            .to_string()
            .contains("controller.lambda")
    );
    let e = design(&m, &spec(LawKind::Gmv, Some(5), 1.0), 0.3)
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller.ny") && e.contains('5'), "{e}");
}

fn spec_for(kind: LawKind, lambda: f64) -> ControllerSpec {
    spec(kind, None, lambda)
}

#[test]
fn table_4_parameter_counts() {
    let m = Carma::paper();
    let uhpc = design(&m, &spec(LawKind::Uhpc, Some(18), 10.0), 0.3).unwrap();
    assert_eq!(uhpc.parameters(), 27);
    let gpc = design(&m, &spec(LawKind::Gpc, Some(18), 10.0), 0.3).unwrap();
    assert_eq!(gpc.parameters(), 24);
    let gmv = design(&m, &spec_for(LawKind::Gmv, 15.0), 0.3).unwrap();
    assert_eq!(gmv.parameters(), 10);
    let pid = design(&m, &spec_for(LawKind::Pid, 0.0), 0.3).unwrap();
    assert_eq!(pid.parameters(), 8);
    // A derivative filter adds the pole of the filter to R: one more coefficient.
    let pidf = design(
        &m,
        &ControllerSpec {
            tf: Some(0.1),
            ..spec_for(LawKind::Pid, 0.0)
        },
        0.3,
    )
    .unwrap();
    assert_eq!(pidf.parameters(), 9);
}

#[test]
fn uhpc_r_has_an_analytically_zero_tail() {
    // HE − q^-d FJ = q^(Ny−d) (BE − CJ), of degree max(nb + d − 1, nc − 1): for the paper's
    // model R = that + λC has degree 2 whatever Ny, so 4 + 3 + 3 = 10 coefficients are used.
    let m = Carma::paper();
    for ny in 1..=200 {
        for lambda in [1.0, 10.0] {
            let law = design_uhpc(&m, ny, lambda, LawKind::Uhpc).unwrap();
            assert_eq!(law.r_full.len(), ny + 2, "as written: deg R = Ny + 1");
            assert_eq!(law.parameters(), ny + 9);
            assert_eq!(law.r.len(), 3, "Ny = {ny}: trimmed R = {:?}", law.r);
            assert_eq!(law.parameters_effective(), 10);
            // The dropped tail is round-off: tiny relative to the kept coefficients.
            let big = law.r.coeffs().iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for v in &law.r_full.coeffs()[3..] {
                assert!(v.abs() < 1e-11 * big, "Ny = {ny}: tail {v:e} vs {big:e}");
            }
        }
    }
    // With λ = 0 (MV-like) the λC term is gone; R = q^(Ny−d)(BE − CJ) keeps degree <= 1 here.
    let law = design_uhpc(&m, 18, 0.0, LawKind::Uhpc).unwrap();
    assert!(law.r.len() <= 3);
}

/// Forward simulation of the noise-free CARIMA model ΔA y(t) = B Δu(t − d) from given past
/// data: the brute-force predictor GPC must agree with.
fn predict(
    da: &Poly,
    b: &Poly,
    d: usize,
    y_past: &[f64],
    du_past: &[f64],
    du_future: &[f64],
    ny: usize,
) -> Vec<f64> {
    // index 0 of y_past is y(k), of du_past is Δu(k−1); du_future[0] = Δu(k).
    let y_at = |ys: &Vec<f64>, t: i64| -> f64 {
        if t <= 0 {
            y_past[(-t) as usize]
        } else {
            ys[t as usize - 1]
        }
    };
    let du_at = |t: i64| -> f64 {
        if t < 0 {
            du_past[(-t - 1) as usize]
        } else {
            du_future.get(t as usize).copied().unwrap_or(0.0)
        }
    };
    let mut ys: Vec<f64> = Vec::new();
    for t in 1..=ny as i64 {
        let mut v = 0.0;
        for i in 1..=da.degree() {
            v -= da.coeff(i) * y_at(&ys, t - i as i64);
        }
        for i in 0..b.len() {
            v += b.coeff(i) * du_at(t - d as i64 - i as i64);
        }
        ys.push(v);
    }
    ys
}

#[test]
fn gpc_equals_the_brute_force_receding_horizon_solution() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let u = Uniform::new(-1.0, 1.0).unwrap();
    for (d, ny, nu, lambda) in [
        (1, 18, 18, 10.0),
        (1, 6, 3, 4.0),
        (2, 10, 5, 0.5),
        (3, 12, 10, 2.0),
        (1, 1, 1, 0.3),
    ] {
        let m = Carma::from_spec(&ModelSpec {
            d,
            ..ModelSpec::default()
        })
        .unwrap()
        .with_unit_c();
        let law = design_gpc(&m, ny, nu, lambda).unwrap();
        let da = m.design_a();
        let y_past: Vec<f64> = (0..6).map(|_| u.sample(&mut rng)).collect();
        let du_past: Vec<f64> = (0..6).map(|_| u.sample(&mut rng)).collect();
        let w: Vec<f64> = (0..ny).map(|_| 1.0 + u.sample(&mut rng)).collect();
        // Least squares over Δu(k … k+Nu−1): predictions are affine in du_future.
        let free = predict(&da, &m.b, d, &y_past, &du_past, &[], ny);
        let mut g = DMatrix::zeros(ny, nu);
        for c in 0..nu {
            let mut unit = vec![0.0; nu];
            unit[c] = 1.0;
            let p = predict(&da, &m.b, d, &y_past, &du_past, &unit, ny);
            for r in 0..ny {
                g[(r, c)] = p[r] - free[r];
            }
        }
        let mut h = g.transpose() * &g;
        for i in 0..nu {
            h[(i, i)] += lambda;
        }
        let rhs = g.transpose() * DVector::from_iterator(ny, (0..ny).map(|j| w[j] - free[j]));
        let du_opt = h.lu().solve(&rhs).unwrap()[0];
        // The RST law with the same history.
        let mut v = 0.0;
        for (j, kj) in law.t.coeffs().iter().enumerate() {
            v += kj * w[j];
        }
        for (i, s) in law.s.coeffs().iter().enumerate() {
            v -= s * y_past[i];
        }
        for i in 1..law.r.len() {
            v -= law.r.coeff(i) * du_past[i - 1];
        }
        let du_rst = v / law.r.coeff(0);
        assert!(
            (du_rst - du_opt).abs() < 1e-9 * (1.0 + du_opt.abs()),
            "d={d} Ny={ny} Nu={nu}: {du_rst} vs {du_opt}"
        );
        // Offset-free: S(1) = T(1).
        assert!((law.s.at_one() - law.t.at_one()).abs() < 1e-9);
    }
}

#[test]
fn gpc_of_horizon_one_is_gmv_with_scaled_weighting() {
    // min (y − r)² + λ Δu² at Ny = Nu = 1 equals GMV's (y − r + λ' Δu)² = 0 with λ = λ' b0.
    let m = Carma::paper().with_unit_c();
    let lp = 3.0;
    let gpc = design_gpc(&m, 1, 1, lp * m.b.coeff(0)).unwrap();
    let gmv = design_uhpc(&m, 1, lp, LawKind::Gmv).unwrap();
    let n = |p: &Poly, r0: f64| p.coeffs().iter().map(|v| v / r0).collect::<Vec<_>>();
    let (g0, m0) = (gpc.r.coeff(0), gmv.r.coeff(0));
    assert!(close(&n(&gpc.s, g0), &n(&gmv.s, m0), 1e-12));
    assert!(close(&n(&gpc.r, g0), &n(&gmv.r.normalized(), m0), 1e-12));
}

#[test]
fn pid_polynomials_and_the_gmv_derived_default() {
    let g = PidGains {
        kp: 2.0,
        ki: 0.5,
        kd: 0.3,
        tf: None,
    };
    let law = design_pid(g, 0.3, 1).unwrap();
    assert!(
        close(law.s.coeffs(), &[2.0 + 0.15 + 1.0, -2.0 - 2.0, 1.0], 1e-12),
        "{:?}",
        law.s
    );
    assert_eq!(law.r, Poly::one());
    assert_eq!(law.s, law.t);
    // A tiny filter constant approaches the unfiltered law.
    let f = design_pid(
        PidGains {
            tf: Some(1e-9),
            ..g
        },
        0.3,
        1,
    )
    .unwrap();
    assert!(close(&f.s.coeffs()[..3], law.s.coeffs(), 1e-6));
    // Default: S = F / R(1) of the GMV at λ = 15.
    let m = Carma::paper();
    let gains = gmv_derived_gains(&m, 15.0, 0.3).unwrap();
    let pid = design_pid(gains, 0.3, 1).unwrap();
    let gmv = design_uhpc(&m, 1, 15.0, LawKind::Gmv).unwrap();
    let r1 = gmv.r.at_one();
    let want: Vec<f64> = gmv.s.coeffs().iter().map(|v| v / r1).collect();
    assert!(
        close(pid.s.coeffs(), &want, 1e-12),
        "{:?} vs {want:?}",
        pid.s
    );
}

#[test]
fn bad_tunings_are_refused_with_field_and_value() {
    let m = Carma::paper();
    let e = design(&m, &spec(LawKind::Uhpc, Some(0), 1.0), 0.3)
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller.ny") && e.contains("= 0"), "{e}");
    let e = design(&m, &spec(LawKind::Uhpc, Some(5), -2.0), 0.3)
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller.lambda") && e.contains("-2"), "{e}");
    let e = design(&m, &spec(LawKind::Uhpc, None, 1.0), 0.3)
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller.ny") && e.contains("missing"), "{e}");
    let e = design(
        &m,
        &ControllerSpec {
            nu: Some(30),
            ..spec(LawKind::Gpc, Some(18), 1.0)
        },
        0.3,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("controller.nu") && e.contains("30"), "{e}");
    let bad_c = ModelSpec {
        c: vec![1.0, -2.5, 1.0],
        ..ModelSpec::default()
    };
    let e = Carma::from_spec(&bad_c).unwrap_err().to_string();
    assert!(e.contains("model.c") && e.contains("2.5"), "{e}");
}

//! The numbers of `hil paper`, computed from the project's own design, analysis and
//! simulator (pure: no file is read or written here).

use hil_common::Scenario;
use hil_common::scenario::LawKind;
use hil_controller::analysis::analyze;
use hil_controller::design::design_uhpc;
use hil_controller::design::gpc::design_gpc;
use hil_controller::indices::PerformanceIndices;
use hil_controller::rst::RstLaw;
use hil_controller::{Carma, Controller};

use super::printed;
use crate::offline_sim::{SimError, simulate};

/// One row of Table 3.
#[derive(Debug, Clone, PartialEq)]
pub struct Table3Row {
    /// `gpc` or `uhpc`.
    pub law: &'static str,
    /// Prediction horizon Ny (GPC: Nu = Ny).
    pub ny: usize,
    /// Control weighting λ.
    pub lambda: f64,
    /// The paper's M_S.
    pub ms_paper: f64,
    /// Our M_S with the paper's convention: eq (26) as printed, delay dropped from B·S.
    pub ms_without_delay: f64,
    /// The true M_S of the simulated loop (delay kept).
    pub ms: f64,
    /// The paper's M_T.
    pub mt_paper: f64,
    /// The true M_T.
    pub mt: f64,
}

/// A Table 3 tuning designed on the paper's model: `gpc` (Nu = Ny, on the model with C = 1,
/// as GPC assumes) or `uhpc`; returns the model the law was designed on, and the law.
pub fn design(law: &str, ny: usize, lambda: f64) -> (Carma, RstLaw) {
    let m = Carma::paper();
    if law == "gpc" {
        let model = m.with_unit_c();
        let l = design_gpc(&model, ny, ny, lambda).expect("the paper's GPC tunings design");
        (model, l)
    } else {
        let l =
            design_uhpc(&m, ny, lambda, LawKind::Uhpc).expect("the paper's UHPC tunings design");
        (m, l)
    }
}

/// Table 3 (eqs 24-30): M_S and M_T of the six tunings of Figs 3-5.
pub fn table_3() -> Vec<Table3Row> {
    printed::TABLE_3
        .iter()
        .map(|&(law, ny, lambda, mt_paper, ms_paper)| {
            let (model, l) = design(law, ny, lambda);
            let a = analyze(&model, &l);
            Table3Row {
                law,
                ny,
                lambda,
                ms_paper,
                ms_without_delay: a.ms_without_delay,
                ms: a.ms,
                mt_paper,
                mt: a.mt,
            }
        })
        .collect()
}

/// One row of Table 4.
#[derive(Debug, Clone, PartialEq)]
pub struct Table4Row {
    /// Law name.
    pub law: &'static str,
    /// The paper's parameter count.
    pub parameters_paper: usize,
    /// Ours, counted as the paper counts (coefficients of R·Δ, S and T as written).
    pub parameters: usize,
    /// Ours, without R's analytically-zero tail: what the iteration uses.
    pub parameters_effective: usize,
    /// The paper's time of one iteration, s (MATLAB 2019b, i5-8250U).
    pub runtime_paper_s: f64,
}

/// The controller sections of Table 4's laws (UHPC and GPC as in Fig 4).
pub fn table_4_scenarios() -> [(&'static str, String); 4] {
    let c = |body: &str| format!("name = \"table4\"\n[controller]\n{body}\n");
    [
        ("uhpc", c("law = \"uhpc\"\nny = 18\nlambda = 10.0")),
        ("gpc", c("law = \"gpc\"\nny = 18\nnu = 18\nlambda = 10.0")),
        ("gmv", c("law = \"gmv\"\nlambda = 15.0")),
        ("pid", c("law = \"pid\"")),
    ]
}

/// Table 4: parameter counts (the runtime is measured separately, it is not deterministic).
pub fn table_4() -> Vec<Table4Row> {
    table_4_scenarios()
        .iter()
        .zip(printed::TABLE_4)
        .map(|((law, toml), (_, runtime_paper_s, parameters_paper))| {
            let sc = Scenario::from_toml_str(toml, "table 4").expect("a valid scenario");
            let c = Controller::from_scenario(&sc).expect("the Table 4 laws design");
            Table4Row {
                law,
                parameters_paper,
                parameters: c.law().parameters(),
                parameters_effective: c.law().parameters_effective(),
                runtime_paper_s,
            }
        })
        .collect()
}

/// Mean time of one control-law iteration of each Table 4 law on this machine, s: `n`
/// iterations of `Controller::step` on a fixed output, in process. Measured, so it changes
/// from run to run.
pub fn measure_iterations(n: u64) -> Vec<(&'static str, f64)> {
    table_4_scenarios()
        .iter()
        .map(|(law, toml)| {
            let sc = Scenario::from_toml_str(toml, "table 4").expect("a valid scenario");
            let mut c = Controller::from_scenario(&sc).expect("the Table 4 laws design");
            let t0 = std::time::Instant::now();
            let mut acc = 0.0;
            for k in 0..n {
                acc += c.step(k, 0.5 + 1e-3 * (k % 7) as f64).u;
            }
            std::hint::black_box(acc);
            (*law, t0.elapsed().as_secs_f64() / n.max(1) as f64)
        })
        .collect()
}

/// Table 2 over several noise seeds: the mean, minimum and maximum of each row.
#[derive(Debug, Clone, PartialEq)]
pub struct Table2 {
    /// Seeds used.
    pub seeds: Vec<u64>,
    /// GPC: (mean, min, max) per row of [`printed::TABLE_2_ROWS`].
    pub gpc: Vec<(f64, f64, f64)>,
    /// UHPC: the same.
    pub uhpc: Vec<(f64, f64, f64)>,
}

fn row_values(i: &PerformanceIndices) -> [f64; 8] {
    [
        i.ise, i.iae, i.isu, i.tvc, i.var_du, i.var_u, i.var_y, i.var_phi,
    ]
}

/// Table 2: Fig 5 (GPC and UHPC with output noise of variance 0.005) over `seeds`.
pub fn table_2(gpc: &Scenario, uhpc: &Scenario, seeds: &[u64]) -> Result<Table2, SimError> {
    let over = |base: &Scenario| -> Result<Vec<(f64, f64, f64)>, SimError> {
        let mut per_row: Vec<Vec<f64>> = vec![Vec::new(); 8];
        for &seed in seeds {
            let sc = Scenario {
                seed,
                ..base.clone()
            };
            let r = simulate(&sc)?;
            for (v, x) in per_row.iter_mut().zip(row_values(&r.indices)) {
                v.push(x);
            }
        }
        Ok(per_row
            .iter()
            .map(|v| {
                let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                (mean, lo, hi)
            })
            .collect())
    };
    Ok(Table2 {
        seeds: seeds.to_vec(),
        gpc: over(gpc)?,
        uhpc: over(uhpc)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_3_with_the_papers_convention_matches_every_printed_m_s_to_four_decimals() {
        for r in table_3() {
            assert!(
                (r.ms_without_delay - r.ms_paper).abs() < 5e-5 + 1e-9,
                "{} {} {}: {} vs {}",
                r.law,
                r.ny,
                r.lambda,
                r.ms_without_delay,
                r.ms_paper
            );
            assert!(
                r.ms > 1.0,
                "the true M_S of a strictly proper loop exceeds 1"
            );
        }
    }

    #[test]
    fn table_4_counts_are_the_papers_exactly() {
        for r in table_4() {
            assert_eq!(r.parameters, r.parameters_paper, "{}", r.law);
        }
        let uhpc = &table_4()[0];
        assert_eq!(
            uhpc.parameters_effective, 10,
            "R's tail is analytically zero"
        );
    }
}

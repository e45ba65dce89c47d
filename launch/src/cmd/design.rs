//! `hil design`: design a law on a model and print R, S, T with the section-4 analysis.

use anyhow::Result;
use hil_common::scenario::{ControllerSpec, LawKind, ModelSpec, PAPER_TS};
use hil_controller::analysis::{Analysis, analyze};
use hil_controller::design::design;
use hil_controller::{Carma, RstLaw};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `hil design`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Control law, and the flags each takes: uhpc --ny N --lambda X; gpc --ny N [--nu N]
    /// --lambda X; gmv --lambda X; mv (λ = 0, no flag); pid [--kp --ki --kd --tf --lambda]
    /// (any other tuning flag is refused).
    #[arg(long, value_parser = parse_law, value_name = "uhpc|gpc|gmv|mv|pid")]
    pub law: LawKind,
    /// Output prediction horizon Ny >= d (uhpc, gpc), samples.
    #[arg(long)]
    pub ny: Option<usize>,
    /// Control horizon Nu <= Ny (gpc; default Ny), samples.
    #[arg(long)]
    pub nu: Option<usize>,
    /// Control weighting λ >= 0: required for uhpc, gpc and gmv; mv fixes λ = 0; for pid it
    /// is the λ of the GMV the default gains derive from (default 15).
    #[arg(long, allow_negative_numbers = true)]
    pub lambda: Option<f64>,
    /// PID proportional gain.
    #[arg(long, allow_negative_numbers = true)]
    pub kp: Option<f64>,
    /// PID integral gain, 1/s.
    #[arg(long, allow_negative_numbers = true)]
    pub ki: Option<f64>,
    /// PID derivative gain, s.
    #[arg(long, allow_negative_numbers = true)]
    pub kd: Option<f64>,
    /// PID derivative filter time constant, s.
    #[arg(long, allow_negative_numbers = true)]
    pub tf: Option<f64>,
    /// Design model: a TOML file with a, b, c, d, incremental (top level or in a [model]
    /// table, so an identified model file works), or a scenario (its [model], the paper's
    /// when it has none). Default: the paper's.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Sampling period, s (used by the PID discretization).
    #[arg(long, default_value_t = PAPER_TS, allow_negative_numbers = true)]
    pub ts: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub(crate) fn parse_law(s: &str) -> Result<LawKind, String> {
    s.parse()
}

/// Load a model file (bare or `[model]` table) or a scenario's model; errors name the file.
pub fn load_model(path: &std::path::Path) -> Result<ModelSpec> {
    let origin = path.display().to_string();
    let text = hil_common::config::read::read_config(path, &origin)?;
    Ok(ModelSpec::from_model_file_str(&text, &origin)?)
}

/// The JSON object `hil design --json` prints.
#[derive(Debug, Serialize)]
pub struct DesignReport {
    /// Law name.
    pub law: &'static str,
    /// Ny, samples.
    pub ny: usize,
    /// Nu, samples.
    pub nu: usize,
    /// λ.
    pub lambda: f64,
    /// Delay d, samples.
    pub d: usize,
    /// R as applied (trimmed), q^0 first.
    pub r: Vec<f64>,
    /// R as written (untrimmed).
    pub r_full: Vec<f64>,
    /// S, q^0 first.
    pub s: Vec<f64>,
    /// T, q^0 first; for GPC the gains on y_r(k+1) … y_r(k+Ny).
    pub t: Vec<f64>,
    /// The reference side as the law applies it: (offset, coefficient) pairs, the
    /// coefficient on y_r(k + offset) (T with its lead, or GPC's preview gains).
    pub reference_taps: Vec<(i64, f64)>,
    /// The law computes Δu (incremental, R·Δu = …) rather than u (positional).
    pub incremental: bool,
    /// Table 4 count: R·Δ + S + T as written.
    pub parameters: usize,
    /// The same with R's analytically-zero tail trimmed.
    pub parameters_effective: usize,
    /// M_S (eq 27), true sensitivity peak of the loop with its delay.
    pub ms: f64,
    /// M_T (eq 29).
    pub mt: f64,
    /// The paper's Table 3 convention: eq (26) without q^-d in B·S.
    pub ms_without_delay: f64,
    /// Gain margin, dB (null: no phase crossover).
    pub gain_margin_db: Option<f64>,
    /// Phase margin, degrees (null: no gain crossover).
    pub phase_margin_deg: Option<f64>,
    /// Bounds of eqs (31)-(32): [GM_ms dB, PM_ms deg, GM_mt dB, PM_mt deg].
    pub margin_bounds: [f64; 4],
    /// Closed-loop poles [re, im].
    pub closed_loop_poles: Vec<[f64; 2]>,
    /// All poles strictly inside the unit circle (by `STABILITY_MARGIN`).
    pub stable: bool,
    /// What the figures do not show: a pole on the unit circle, B(1) = 0, a common root of
    /// A and B, a cancelled unstable zero, C near the unit circle, a poorly conditioned law
    /// (`hil_controller::diagnose`); empty when none applies.
    pub warnings: Vec<String>,
    /// PID gains [kp, ki, kd] when law = pid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pid_gains: Option<[f64; 3]>,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl DesignReport {
    /// Collect the report of a law and its analysis.
    pub fn new(law: &RstLaw, a: &Analysis) -> Self {
        Self {
            law: law.law.as_str(),
            ny: law.ny,
            nu: law.nu,
            lambda: law.lambda,
            d: law.d,
            r: law.r.coeffs().to_vec(),
            r_full: law.r_full.coeffs().to_vec(),
            s: law.s.coeffs().to_vec(),
            t: law.t.coeffs().to_vec(),
            reference_taps: law.reference_taps(),
            incremental: law.incremental,
            parameters: law.parameters(),
            parameters_effective: law.parameters_effective(),
            ms: a.ms,
            mt: a.mt,
            ms_without_delay: a.ms_without_delay,
            gain_margin_db: finite(a.gain_margin_db),
            phase_margin_deg: finite(a.phase_margin_deg),
            margin_bounds: [
                a.bounds.gm_from_ms_db,
                a.bounds.pm_from_ms_deg,
                a.bounds.gm_from_mt_db,
                a.bounds.pm_from_mt_deg,
            ],
            closed_loop_poles: a.closed_loop_poles.iter().map(|p| [p.re, p.im]).collect(),
            stable: a.stable,
            warnings: a.warnings.clone(),
            pid_gains: law.pid.map(|g| [g.kp, g.ki, g.kd]),
        }
    }
}

/// Entry point of `hil design`.
pub fn main(args: Args) -> Result<ExitCode> {
    if !(args.ts.is_finite() && args.ts > 0.0) {
        anyhow::bail!(
            "command line: field `--ts` = {}: must be a positive number of seconds",
            args.ts
        );
    }
    let spec = match &args.model {
        Some(p) => load_model(p)?,
        None => ModelSpec::default(),
    };
    let model = Carma::from_spec(&spec).map_err(|e| anyhow::anyhow!("model: {e}"))?;
    let cspec = ControllerSpec {
        nu: args.nu,
        kp: args.kp,
        ki: args.ki,
        kd: args.kd,
        tf: args.tf,
        ..ControllerSpec::new(args.law, args.ny, args.lambda.unwrap_or(0.0))
    };
    let law = design(&model, &cspec, args.ts).map_err(|e| anyhow::anyhow!("command line: {e}"))?;
    // After the design, so that a bad model or an out-of-range value is named first.
    check_flags(&args)?;
    let analysis = analyze(&model, &law);
    let report = DesignReport::new(&law, &analysis);
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_table(&report);
    }
    Ok(ExitCode::SUCCESS)
}

/// Refuse a flag the law does not take (it would be silently ignored) and a missing `--lambda`
/// where the law needs one (λ = 0 is a valid but very different design).
fn check_flags(a: &Args) -> Result<()> {
    let law = a.law.as_str();
    let given = [
        ("--ny", a.ny.is_some()),
        ("--nu", a.nu.is_some()),
        ("--lambda", a.lambda.is_some()),
        ("--kp", a.kp.is_some()),
        ("--ki", a.ki.is_some()),
        ("--kd", a.kd.is_some()),
        ("--tf", a.tf.is_some()),
    ];
    let takes: &[&str] = match a.law {
        LawKind::Uhpc => &["--ny", "--lambda"],
        LawKind::Gpc => &["--ny", "--nu", "--lambda"],
        LawKind::Gmv => &["--lambda"],
        LawKind::Mv => &[],
        LawKind::Pid => &["--lambda", "--kp", "--ki", "--kd", "--tf"],
    };
    for (flag, set) in given {
        if set && !takes.contains(&flag) {
            let list = if takes.is_empty() {
                "no tuning flags".to_string()
            } else {
                takes.join(", ")
            };
            anyhow::bail!(
                "command line: {flag} does not apply to --law {law} (it takes {list}); it would be ignored"
            );
        }
    }
    if matches!(a.law, LawKind::Uhpc | LawKind::Gpc | LawKind::Gmv) && a.lambda.is_none() {
        anyhow::bail!(
            "command line: --law {law} needs --lambda (the control weighting λ >= 0, e.g. 10; λ = 0 is minimum variance)"
        );
    }
    Ok(())
}

fn fmt_poly(c: &[f64]) -> String {
    c.iter()
        .map(|v| format!("{v:+.6}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn print_table(r: &DesignReport) {
    let opt = |v: Option<f64>, unit: &str| {
        v.map_or("none (no crossover)".to_string(), |v| {
            format!("{v:.2} {unit}")
        })
    };
    if r.pid_gains.is_some() {
        // A PID has no horizons nor weighting of its own.
        println!("law            {} (d = {})", r.law, r.d);
    } else {
        println!(
            "law            {} (Ny = {}, Nu = {}, λ = {}, d = {})",
            r.law, r.ny, r.nu, r.lambda, r.d
        );
    }
    if let Some([kp, ki, kd]) = r.pid_gains {
        println!("PID gains      Kp = {kp:.6}, Ki = {ki:.6} 1/s, Kd = {kd:.6} s");
    }
    println!("R (applied)    {}", fmt_poly(&r.r));
    println!("S              {}", fmt_poly(&r.s));
    let tname = if r.law == "gpc" {
        "T (y_r(k+1..))"
    } else {
        "T"
    };
    println!("{tname:<15}{}", fmt_poly(&r.t));
    println!(
        "parameters     {} as written (Table 4), {} effective",
        r.parameters, r.parameters_effective
    );
    println!(
        "M_S            {:.4}   (Table 3 convention, no delay in B·S: {:.4})",
        r.ms, r.ms_without_delay
    );
    println!("M_T            {:.4}", r.mt);
    println!(
        "gain margin    {}   (>= {:.2} dB from M_S, >= {:.2} dB from M_T)",
        opt(r.gain_margin_db, "dB"),
        r.margin_bounds[0],
        r.margin_bounds[2]
    );
    println!(
        "phase margin   {}   (>= {:.2}° from M_S, >= {:.2}° from M_T)",
        opt(r.phase_margin_deg, "°"),
        r.margin_bounds[1],
        r.margin_bounds[3]
    );
    let poles: Vec<String> = r
        .closed_loop_poles
        .iter()
        .map(|[re, im]| {
            if *im == 0.0 {
                format!("{re:.4}")
            } else {
                format!("{re:.4}{im:+.4}j")
            }
        })
        .collect();
    println!("poles          {}", poles.join(", "));
    println!(
        "stable         {}",
        if r.stable {
            "yes"
        } else {
            "NO: a closed-loop pole is on or outside the unit circle"
        }
    );
    for w in &r.warnings {
        println!("warning        {w}");
    }
}

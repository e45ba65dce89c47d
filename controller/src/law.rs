//! The controller as the processes and the simulator run it: design from a scenario, then one
//! RST iteration per tick against the reference source.

use crate::DesignError;
use crate::design::design;
use crate::ident::prbs::Prbs;
use crate::indices::PhiParams;
use crate::model::Carma;
use crate::rst::RstLaw;
use crate::rst_runtime::RstRuntime;
use hil_common::scenario::{LawKind, Limits};
use hil_common::{ReferenceSchedule, Scenario};

/// What one iteration produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// u(k), after actuator limits.
    pub u: f64,
    /// Δu(k) = u(k) − u(k−1), after limits.
    pub du: f64,
    /// The reference y_r(k) at this tick (for the record).
    pub y_r: f64,
    /// The limits clamped the law's output.
    pub saturated: bool,
    /// The sample could not be used: the law's arithmetic overflowed on it (an input that
    /// is finite but absurd), so u(k−1) was held and the law's memory restarted.
    pub held: bool,
}

/// The reference the law reads: the scenario's schedule (known future, for GPC's preview
/// and UHPC's y_r(k+d)), overridden from a tick on by a live setpoint, which then holds
/// until the schedule's next step (the law previews that step as scheduled) or, with
/// `hold`, for good.
#[derive(Debug, Clone)]
pub struct ReferenceSource {
    schedule: ReferenceSchedule,
    /// (first tick, value, first tick of the schedule again).
    override_from: Option<(i64, f64, Option<i64>)>,
}

impl ReferenceSource {
    /// From a schedule.
    pub fn new(schedule: ReferenceSchedule) -> Self {
        Self {
            schedule,
            override_from: None,
        }
    }

    /// y_r(k).
    #[inline]
    pub fn at(&self, k: i64) -> f64 {
        match self.override_from {
            Some((k0, v, until)) if k >= k0 && until.is_none_or(|u| k < u) => v,
            _ => self.schedule.at(k),
        }
    }

    /// From tick `k0` on, y_r holds `value`: until the schedule's next step after `k0`, or
    /// for the rest of the run when `hold`.
    pub fn set_from(&mut self, k0: i64, value: f64, hold: bool) {
        let until = if hold {
            None
        } else {
            self.schedule
                .next_step_after(k0.max(0) as u64)
                .map(|t| t as i64)
        };
        self.override_from = Some((k0, value, until));
    }
}

/// A designed controller with its RST memory.
#[derive(Debug, Clone)]
pub struct Controller {
    law: RstLaw,
    rst: RstRuntime,
    reference: ReferenceSource,
    pending_setpoint: Option<(f64, bool)>,
    setpoint_applied: bool,
    excitation: Option<Excitation>,
    limits: Limits,
    /// Setpoints outside this range (units of y) are refused: the plant's setpoint range
    /// (`PlantSpec::setpoint_range` of the scenario); unbounded for a law built with
    /// [`Self::new`].
    setpoint_range: [f64; 2],
}

/// The identification excitation (see `hil_common::scenario::ExcitationSpec`), applied after the law and outside
/// its memory, so the law stays bumpless and the dither is what the plant sees.
#[derive(Debug, Clone)]
struct Excitation {
    prbs: Prbs,
    open_loop: Option<f64>,
    last_u: f64,
}

impl Controller {
    /// Design the scenario's law on its model; start from u(−1) = plant.u0.
    pub fn from_scenario(sc: &Scenario) -> Result<Self, DesignError> {
        let model = Carma::from_spec(&sc.model)?;
        let law = design(&model, &sc.controller, sc.ts)?;
        if !sc.controller.allow_unstable {
            check_stable(&model, &law)?;
        }
        let mut c = Self::new(
            law,
            sc.controller.limits,
            sc.plant.u0,
            sc.reference_schedule(),
        );
        c.setpoint_range = sc.plant.setpoint_range();
        c.excitation = sc.excitation.map(|x| Excitation {
            prbs: Prbs::new(x.amplitude, 0.0, x.hold, x.seed),
            open_loop: x.open_loop.then(|| x.offset.unwrap_or(sc.plant.u0)),
            last_u: sc.plant.u0,
        });
        Ok(c)
    }

    /// From an already designed law.
    pub fn new(law: RstLaw, limits: Limits, u0: f64, schedule: ReferenceSchedule) -> Self {
        let rst = RstRuntime::new(&law, limits, u0);
        Self {
            law,
            rst,
            reference: ReferenceSource::new(schedule),
            pending_setpoint: None,
            setpoint_applied: false,
            excitation: None,
            limits,
            setpoint_range: [f64::NEG_INFINITY, f64::INFINITY],
        }
    }

    /// The law in use.
    pub fn law(&self) -> &RstLaw {
        &self.law
    }

    /// One iteration at tick k with the measured y(k).
    #[inline]
    pub fn step(&mut self, k: u64, y: f64) -> ControlOutput {
        self.setpoint_applied = false;
        if let Some((v, hold)) = self.pending_setpoint.take() {
            self.reference.set_from(k as i64, v, hold);
            self.setpoint_applied = true;
        }
        let reference = &self.reference;
        let it = self.rst.step(k, y, |j| reference.at(j));
        let y_r = self.reference.at(k as i64);
        if it.held {
            return ControlOutput {
                u: self
                    .excitation
                    .as_ref()
                    .map_or(it.u, |x| self.rst.within_limits(x.last_u)),
                du: 0.0,
                y_r,
                saturated: false,
                held: true,
            };
        }
        match &mut self.excitation {
            None => ControlOutput {
                u: it.u,
                du: it.du,
                y_r,
                saturated: it.saturated,
                held: false,
            },
            Some(x) => {
                let e = x.prbs.next_value();
                let u = match x.open_loop {
                    Some(offset) => offset + e,
                    None => it.u + e,
                };
                let lo = self.limits.u_min.unwrap_or(f64::NEG_INFINITY);
                let hi = self.limits.u_max.unwrap_or(f64::INFINITY);
                let u = u.clamp(lo, hi);
                let du = u - x.last_u;
                x.last_u = u;
                ControlOutput {
                    u,
                    du,
                    y_r,
                    saturated: it.saturated,
                    held: false,
                }
            }
        }
    }

    /// Hold the last output at tick k (bad-quality input): u(k) = u(k−1).
    pub fn hold(&mut self, k: u64) -> ControlOutput {
        let it = self.rst.hold();
        let u = self
            .excitation
            .as_ref()
            .map_or(it.u, |x| self.rst.within_limits(x.last_u));
        ControlOutput {
            u,
            du: 0.0,
            y_r: self.reference.at(k as i64),
            saturated: false,
            held: false,
        }
    }

    /// The plant reports with sample k the input it really applied over the last period,
    /// u_applied(k). When that differs from what this controller sent (a missed command
    /// held, the plant's clamp, the watchdog's safe value), the law's memory takes the
    /// applied value ([`RstRuntime::correct_last_u`]): a miss then acts on the law like an
    /// actuator disturbance it can reject, instead of a silent inconsistency between what
    /// it believes and what the plant did (which grows into an oscillation when misses
    /// repeat). When they are equal — every lockstep run and every offline simulation
    /// without a clamp — nothing changes, bit for bit. Call it before
    /// [`step`](Self::step) or [`hold`](Self::hold) of the same sample; the simulator does
    /// the same, so lockstep still equals `hil simulate`.
    pub fn note_applied(&mut self, u_applied: f64) {
        if !u_applied.is_finite() {
            return;
        }
        let sent = self
            .excitation
            .as_ref()
            .map_or(self.rst.last_u(), |x| x.last_u);
        if u_applied == sent {
            return;
        }
        self.rst
            .correct_last_u(self.rst.last_u() + (u_applied - sent));
        if let Some(x) = &mut self.excitation {
            x.last_u = u_applied;
        }
    }

    /// Bumpless re-entry of a restarted controller: rebuild the RST memory from the plant's
    /// recent sensor samples, given as (y(j), u_applied(j) = u(j−1)) for consecutive ticks
    /// j = k−n … k, oldest first, ending with the sample k about to be answered. The memory
    /// then holds y(k−1), y(k−2), … and the increments u(j) − u(j−1) the plant really
    /// applied (whatever the watchdog did meanwhile), and u(k−1) = u_applied(k); the next
    /// `step(k, y(k))` computes what an uninterrupted law would have.
    pub fn resume(&mut self, history: &[(f64, f64)]) {
        // Only the newest pairs that are all finite (a sample can carry anything): without
        // a finite u(k−1) the law starts cold, as a controller that was never restarted.
        let finite = history
            .iter()
            .rev()
            .take_while(|(y, u)| y.is_finite() && u.is_finite())
            .count();
        let history = &history[history.len() - finite..];
        let Some(&(_, u_last)) = history.last() else {
            return;
        };
        let y_past: Vec<f64> = history.iter().rev().skip(1).map(|&(y, _)| y).collect();
        let u_past: Vec<f64> = history.iter().rev().map(|&(_, u)| u).collect();
        self.rst.restore(&y_past, &u_past);
        if let Some(x) = &mut self.excitation {
            x.last_u = u_last;
        }
    }

    /// Samples of history [`resume`](Self::resume) needs for an exact re-entry.
    pub fn memory_len(&self) -> usize {
        self.rst.y_memory().max(self.rst.w_memory()) + 1
    }

    /// Live setpoint override: from the next step on the reference holds `value`, until the
    /// scenario's next reference step, or for the rest of the run when `hold`.
    pub fn set_setpoint(&mut self, value: f64, hold: bool) {
        self.pending_setpoint = Some((value, hold));
    }

    /// The setpoint range live setpoints must lie in, units of y.
    pub fn setpoint_range(&self) -> [f64; 2] {
        self.setpoint_range
    }

    /// Whether the last [`step`](Self::step) took a live setpoint into use.
    pub fn setpoint_applied(&self) -> bool {
        self.setpoint_applied
    }

    /// A live setpoint the law may track: finite and within the plant's setpoint range
    /// (`plant.setpoint_range`); the controller process refuses (and counts) any other.
    pub fn accepts_setpoint(&self, value: f64) -> bool {
        value.is_finite() && value >= self.setpoint_range[0] && value <= self.setpoint_range[1]
    }
}

/// Refuse a law whose closed loop on its design model has a pole on or outside the unit
/// circle (section 4 analysis): running it would only show the instability on the plant.
pub fn check_stable(model: &Carma, law: &RstLaw) -> Result<(), DesignError> {
    let cl = crate::analysis::ClosedLoop::new(model, law);
    let poles = cl.poles();
    if !poles.iter().all(crate::analysis::is_stable_pole) {
        // A pole that could not be computed (NaN) is the worst of all.
        let worst = poles.iter().map(|p| p.norm()).fold(0.0f64, |m, v| {
            if v.is_nan() { f64::INFINITY } else { m.max(v) }
        });
        let tuning = format!("{} Ny = {} λ = {}", law.law.as_str(), law.ny, law.lambda);
        return Err(DesignError::field(
            "controller",
            tuning,
            format!(
                "the design predicts an unstable closed loop (a pole of ΔA·R + q^-d B·S at |z| = {worst:.9}, on or outside the unit circle within {}); change the tuning, or set controller.allow_unstable = true to run it anyway",
                crate::analysis::STABILITY_MARGIN
            ),
        ));
    }
    Ok(())
}

/// The (λ, Ny, d) that define the generalized output φ of the scenario's law (see
/// [`crate::indices`]): UHPC and GPC use their own, GMV/MV Ny = d, PID λ = 0 and Ny = d.
pub fn phi_params(sc: &Scenario) -> PhiParams {
    let d = sc.model.d;
    let c = &sc.controller;
    let (lambda, ny) = match c.law {
        LawKind::Uhpc | LawKind::Gpc => (c.lambda, c.ny.unwrap_or(d).max(d)),
        LawKind::Gmv | LawKind::Mv => (c.lambda, d),
        LawKind::Pid => (0.0, d),
    };
    PhiParams { lambda, ny, d }
}

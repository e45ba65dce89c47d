//! One iteration of an RST law per tick (paper eq 22/23), with actuator limits,
//! anti-windup and a bumpless start.
//!
//! Iteration at tick k with measured y(k):
//!
//! v = ( Σ_i t_i y_r(k + o_i) − Σ_i s_i y(k−i) − Σ_{i>=1} r_i w(k−i) ) / r_0
//!
//! where w is Δu (incremental, eq 23) or u (positional, eq 22). The output is clamped to the
//! rate limit |Δu| <= du_max and to [u_min, u_max]. Anti-windup: the memory w(k−i) holds
//! the increments (or inputs) that were actually applied after clamping, never the law's
//! unclamped wish, so the integrator u = u(k−1) + Δu(k) cannot run away while the actuator
//! is saturated, and the law resumes as soon as its output is back inside the limits.
//!
//! Bumpless start from an operating point (u0, y0): u(−1) = u0, y(k<0) = y0 (by default
//! the first measured y(0)), w(k<0) = Δu(k<0) = 0 (or u0 in the positional form). The
//! reference before the start comes from the reference source (which returns y_r(0) for
//! k < 0), so a loop started at rest on its setpoint issues Δu(0) = 0.

use crate::rst::RstLaw;
use hil_common::scenario::Limits;

/// The result of one iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// u(k) after limits.
    pub u: f64,
    /// Δu(k) = u(k) − u(k−1) after limits.
    pub du: f64,
    /// The limits changed the law's output.
    pub saturated: bool,
    /// The law's arithmetic left the finite numbers (an input finite but absurd, such as
    /// y = 1e300 with quality GOOD, or a memory that overflowed): u(k−1) is held and the
    /// memory restarts as at a cold start ([`RstRuntime::step`]).
    pub held: bool,
}

/// The RST law's coefficients and memory.
#[derive(Debug, Clone)]
pub struct RstRuntime {
    incremental: bool,
    /// r_1 … r_nr divided by r_0.
    r: Vec<f64>,
    /// s_0 … s_ns divided by r_0.
    s: Vec<f64>,
    /// (offset, t / r_0) reference taps.
    taps: Vec<(i64, f64)>,
    limits: Limits,
    /// y(k−1), y(k−2), … (len = len(s) − 1); filled at the first iteration.
    y_hist: Vec<f64>,
    /// w(k−1), w(k−2), … (len = len(r)).
    w_hist: Vec<f64>,
    u_prev: f64,
    y0: Option<f64>,
    started: bool,
}

impl RstRuntime {
    /// A runtime for `law` with actuator `limits`, starting from u(−1) = `u0`.
    pub fn new(law: &RstLaw, limits: Limits, u0: f64) -> Self {
        let r0 = law.r.coeff(0);
        let r: Vec<f64> = law.r.coeffs().iter().skip(1).map(|v| v / r0).collect();
        let s: Vec<f64> = law.s.coeffs().iter().map(|v| v / r0).collect();
        let taps = law
            .reference_taps()
            .into_iter()
            .map(|(o, t)| (o, t / r0))
            .collect();
        let nr = r.len();
        let ns = s.len().saturating_sub(1);
        Self {
            incremental: law.incremental,
            r,
            s,
            taps,
            limits,
            y_hist: vec![0.0; ns],
            w_hist: vec![if law.incremental { 0.0 } else { u0 }; nr],
            u_prev: u0,
            y0: None,
            started: false,
        }
    }

    /// Start bumplessly from the operating point y(k<0) = `y0` (instead of y(0)).
    pub fn with_initial_output(mut self, y0: f64) -> Self {
        self.y0 = Some(y0);
        self
    }

    /// u(k−1), the last output.
    pub fn last_u(&self) -> f64 {
        self.u_prev
    }

    /// One iteration with the measured `y` = y(k); `reference(j)` returns y_r(j).
    #[inline]
    pub fn step(&mut self, k: u64, y: f64, reference: impl Fn(i64) -> f64) -> Iteration {
        if !self.started {
            let y0 = self.y0.unwrap_or(y);
            self.y_hist.iter_mut().for_each(|v| *v = y0);
            self.started = true;
        }
        let k = k as i64;
        let mut acc = 0.0;
        for &(o, t) in &self.taps {
            acc += t * reference(k + o);
        }
        acc -= self.s[0] * y;
        for (s, yh) in self.s[1..].iter().zip(&self.y_hist) {
            acc -= s * yh;
        }
        for (r, w) in self.r.iter().zip(&self.w_hist) {
            acc -= r * w;
        }
        let (u, du, saturated) = if self.incremental {
            self.limit(self.u_prev + acc, acc)
        } else {
            self.limit(acc, acc - self.u_prev)
        };
        if !(u.is_finite() && du.is_finite()) {
            // Never a NaN or an infinity out of the law (`f64::clamp` keeps a NaN): hold
            // u(k−1), which is finite, and forget the memory that overflowed; the next
            // sample starts the law again from y(k+1), bumplessly around u(k−1).
            self.restart_memory();
            return Iteration {
                u: self.within_limits(self.u_prev),
                du: 0.0,
                saturated: false,
                held: true,
            };
        }
        let w = if self.incremental { du } else { u };
        shift_in(&mut self.w_hist, w);
        shift_in(&mut self.y_hist, y);
        self.u_prev = u;
        Iteration {
            u,
            du,
            saturated,
            held: false,
        }
    }

    /// Forget the past: the next [`step`](Self::step) fills the y memory with its y, as at
    /// the first step, and the past increments are zero (positional: u(k−1)).
    fn restart_memory(&mut self) {
        let w = if self.incremental { 0.0 } else { self.u_prev };
        self.w_hist.iter_mut().for_each(|v| *v = w);
        self.y0 = None;
        self.started = false;
    }

    /// Apply the rate limit, then the range limit, to the law's (u, Δu).
    #[inline]
    fn limit(&self, u_law: f64, du_law: f64) -> (f64, f64, bool) {
        let mut u = u_law;
        let mut du = du_law;
        let mut sat = false;
        if let Some(m) = self.limits.du_max
            && du.abs() > m
        {
            du = du.signum() * m;
            u = self.u_prev + du;
            sat = true;
        }
        if let Some(hi) = self.limits.u_max
            && u > hi
        {
            u = hi;
            sat = true;
        }
        if let Some(lo) = self.limits.u_min
            && u < lo
        {
            u = lo;
            sat = true;
        }
        if sat {
            du = u - self.u_prev;
        }
        (u, du, sat)
    }

    /// Number of past outputs y(k−1), y(k−2), … the law remembers.
    pub fn y_memory(&self) -> usize {
        self.y_hist.len()
    }

    /// Number of past increments Δu(k−1), … (or inputs, positional) the law remembers.
    pub fn w_memory(&self) -> usize {
        self.w_hist.len()
    }

    /// Rebuild the memory from what the plant applied and measured, for a bumpless re-entry
    /// (a restarted controller): `y_past` = y(k−1), y(k−2), … and `u_past` = u(k−1), u(k−2),
    /// … newest first. Missing older values repeat the oldest one given (Δu = 0 before it).
    /// The next [`step`](Self::step) then computes exactly what an uninterrupted law that
    /// had seen the same samples would compute.
    pub fn restore(&mut self, y_past: &[f64], u_past: &[f64]) {
        assert!(!u_past.is_empty(), "restore needs at least u(k−1)");
        let at = |v: &[f64], i: usize| v[i.min(v.len() - 1)];
        for i in 0..self.y_hist.len() {
            self.y_hist[i] = if y_past.is_empty() {
                f64::NAN
            } else {
                at(y_past, i)
            };
        }
        for i in 0..self.w_hist.len() {
            self.w_hist[i] = if self.incremental {
                if i + 1 < u_past.len() {
                    u_past[i] - u_past[i + 1]
                } else {
                    0.0
                }
            } else {
                at(u_past, i)
            };
        }
        self.u_prev = u_past[0];
        // Without any past y, the first step fills the memory with y(k) as at a cold start.
        self.started = !y_past.is_empty();
    }

    /// The plant applied `u` over the last period instead of the law's u(k−1) (a missed
    /// command held, the plant's clamp, the watchdog's safe value): the memory takes the
    /// applied value, u(k−1) = `u` and w(k−1) = u − u(k−2) (incremental) or `u`
    /// (positional), so that the law's integrator follows the actuator and does not wind up
    /// on commands that were never applied.
    pub fn correct_last_u(&mut self, u: f64) {
        let w = self.w_hist.first().map(|&w| {
            if self.incremental {
                u - (self.u_prev - w)
            } else {
                u
            }
        });
        // A value that is not finite, or a correction that overflows, is not taken: the
        // memory stays finite.
        if !(u.is_finite() && w.is_none_or(f64::is_finite)) {
            return;
        }
        if let (Some(slot), Some(w)) = (self.w_hist.first_mut(), w) {
            *slot = w;
        }
        self.u_prev = u;
    }

    /// Hold the output (bad input): u(k) = u(k−1), Δu(k) = 0, memory advanced with the held
    /// values so the law re-enters without a kick when good samples return.
    pub fn hold(&mut self) -> Iteration {
        let w = if self.incremental { 0.0 } else { self.u_prev };
        shift_in(&mut self.w_hist, w);
        // The held tick has no usable y: the memory takes the last good one again, so the
        // next iteration sees a plant that stood still, not y(k−2) in y(k−1)'s place.
        if self.started
            && let Some(&last) = self.y_hist.first()
        {
            shift_in(&mut self.y_hist, last);
        }
        Iteration {
            u: self.within_limits(self.u_prev),
            du: 0.0,
            saturated: false,
            held: false,
        }
    }

    /// `u` clamped to the range limits: a held output repeats u(k−1), which is what the
    /// plant reported applying ([`Self::correct_last_u`]) and may lie outside them (a
    /// watchdog's safe value, a faulty sample); what the law sends never does.
    pub fn within_limits(&self, u: f64) -> f64 {
        let u = self.limits.u_max.map_or(u, |hi| u.min(hi));
        self.limits.u_min.map_or(u, |lo| u.max(lo))
    }
}

#[inline]
fn shift_in(hist: &mut [f64], v: f64) {
    if hist.is_empty() {
        return;
    }
    hist.copy_within(0..hist.len() - 1, 1);
    hist[0] = v;
}

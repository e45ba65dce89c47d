//! What `hil-plant` says of how the run will go (the loop's configuration is
//! [`PlantLoopConfig::from_scenario`], shared with the offline simulator).

#[cfg(doc)]
use super::plant_loop::PlantLoopConfig;
use super::schedule::Timing;

/// The start-up line: the stack, the ticks, and the period, guard (µs) and overrun policy
/// of a clocked run, or `lockstep`.
pub fn start_line(stack: &str, samples: u64, timing: &Timing) -> String {
    match timing {
        Timing::Clocked(c) => format!(
            "hil-plant: stack `{stack}`, {samples} ticks, period {} µs, guard {} µs, overrun {}",
            c.period_ns / 1_000,
            c.guard_ns / 1_000,
            c.overrun.as_str()
        ),
        Timing::Lockstep { .. } => format!("hil-plant: stack `{stack}`, {samples} ticks, lockstep"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::process::{Clocked, PlantLoopConfig};
    use hil_common::Scenario;
    use hil_common::scenario::OverrunPolicy;

    #[test]
    fn the_start_line_says_the_period_and_guard_in_us() {
        let clocked = Timing::Clocked(Clocked {
            period_ns: 1_000_000,
            guard_ns: 100_000,
            spin_ns: 0,
            lead_ns: 0,
            overrun: OverrunPolicy::Slip,
        });
        assert_eq!(
            start_line("s", 10, &clocked),
            format!(
                "hil-plant: stack `s`, 10 ticks, period 1000 µs, guard 100 µs, overrun {}",
                OverrunPolicy::Slip.as_str()
            )
        );
        let lockstep = Timing::Lockstep { timeout_ns: 1 };
        assert_eq!(
            start_line("s", 3, &lockstep),
            "hil-plant: stack `s`, 3 ticks, lockstep"
        );
    }

    #[test]
    fn the_loop_runs_the_scenarios_ticks_from_its_u0() {
        let toml = "samples = 12\n[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n";
        let sc = Scenario::from_toml_str(toml, "t").unwrap();
        let cfg = PlantLoopConfig::from_scenario(&sc, Timing::Lockstep { timeout_ns: 5 });
        assert_eq!((cfg.samples, cfg.u0), (12, sc.plant.u0));
        assert_eq!(cfg.u_range, [f64::NEG_INFINITY, f64::INFINITY]);
    }
}

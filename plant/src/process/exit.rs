//! The end of a plant process's run: its summary line, a divergence, and the exit code
//! (0 the run ended, 1 the plant diverged).

use std::process::ExitCode;

use super::plant_loop::Outcome;

/// Say the loop's `summary` (and the signal that stopped the run, if one did), and a
/// divergence on stderr; the exit code of `outcome`.
pub fn report(summary: &str, signal: Option<i32>, outcome: Outcome) -> ExitCode {
    let signal = signal.map_or_else(String::new, |s| format!(" (stopped by signal {s})"));
    println!("hil-plant: {summary}{signal}");
    match outcome {
        Outcome::Done => ExitCode::SUCCESS,
        Outcome::Diverged(e) => {
            eprintln!("hil-plant: {e}");
            ExitCode::from(1)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PlantError;

    #[test]
    fn a_run_that_ended_exits_0_and_a_divergence_1() {
        assert_eq!(
            report("10 ticks", Some(2), Outcome::Done),
            ExitCode::SUCCESS
        );
        let diverged = Outcome::Diverged(PlantError::OutOfOrder {
            expected: 1,
            got: 2,
        });
        assert_eq!(report("1 tick", None, diverged), ExitCode::from(1));
    }
}

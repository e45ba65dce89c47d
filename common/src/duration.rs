//! Durations written on a command line: `500ms`, `90s`, `30m`, `2h`, or plain seconds.
//!
//! One parser for every command that takes a wall-clock duration (`hil soak --duration`,
//! `hil bench jitter --duration`), usable directly as a clap `value_parser`.

use std::time::Duration;

/// The longest duration accepted: what the project's u64-nanosecond clocks can count
/// (2^64 − 1 ns, about 584 years).
pub const MAX_DURATION: Duration = Duration::from_nanos(u64::MAX);

const EXAMPLES: &str = "e.g. 500ms, 90s, 30m, 2h";

/// Parse `500ms`, `90s`, `30m`, `2h`, or a plain number of seconds (fractions allowed:
/// `1.5s`, `0.25h`).
///
/// Refused, with a message naming the value: anything that is not a positive finite
/// number with one of these units, a value that rounds to 0 ns, and a value longer than
/// [`MAX_DURATION`] (the message names that limit).
pub fn parse_duration(s: &str) -> Result<Duration, String> {
    let s = s.trim();
    let (num, unit_s) = if let Some(n) = s.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = s.strip_suffix('s') {
        (n, 1.0)
    } else if let Some(n) = s.strip_suffix('m') {
        (n, 60.0)
    } else if let Some(n) = s.strip_suffix('h') {
        (n, 3600.0)
    } else {
        (s, 1.0)
    };
    let not_positive = || format!("`{s}` is not a positive duration ({EXAMPLES})");
    let v = match num.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => v,
        _ => return Err(not_positive()),
    };
    let too_long = || {
        format!(
            "`{s}` is longer than the longest duration, {} s (2^64 − 1 ns)",
            MAX_DURATION.as_secs()
        )
    };
    let secs = v * unit_s;
    if !secs.is_finite() {
        return Err(too_long());
    }
    let d = Duration::try_from_secs_f64(secs).map_err(|_| too_long())?;
    if d > MAX_DURATION {
        return Err(too_long());
    }
    if d.is_zero() {
        return Err(format!("`{s}` rounds to 0 ns ({EXAMPLES})"));
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units() {
        assert_eq!(parse_duration("500ms"), Ok(Duration::from_millis(500)));
        assert_eq!(parse_duration("10s"), Ok(Duration::from_secs(10)));
        assert_eq!(parse_duration("2m"), Ok(Duration::from_secs(120)));
        assert_eq!(parse_duration("2h"), Ok(Duration::from_secs(7200)));
        assert_eq!(parse_duration("90"), Ok(Duration::from_secs(90)));
        assert_eq!(parse_duration(" 1.5s "), Ok(Duration::from_millis(1500)));
        assert_eq!(parse_duration("0.25h"), Ok(Duration::from_secs(900)));
    }

    #[test]
    fn refusals_name_the_value() {
        for bad in [
            "", "s", "ms", "0s", "-1s", "abc", "10x", "nans", "infs", "1e-12s",
        ] {
            let e = parse_duration(bad).unwrap_err();
            assert!(e.contains(&format!("`{}`", bad.trim())), "{bad}: {e}");
        }
    }

    #[test]
    fn overflow_is_refused_with_the_limit() {
        for bad in ["1e30s", "1e300h", "18446744074s", "1e308h"] {
            let e = parse_duration(bad).unwrap_err();
            assert!(e.contains("18446744073 s"), "{bad}: {e}");
        }
        assert!(parse_duration("18446744073s").is_ok());
    }
}

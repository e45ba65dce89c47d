//! UTC calendar dates and times of a [`SystemTime`]: the one formatter of the workspace, for
//! report time stamps (RFC 3339) and run directory names (`YYYYmmdd-HHMMSS`).
//!
//! UTC only, so no time-zone data is needed; the civil date comes from Howard Hinnant's
//! `civil_from_days`. Times before the epoch read as the epoch.

use std::time::{SystemTime, UNIX_EPOCH};

/// A UTC calendar date and time, to the millisecond.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct UtcDateTime {
    /// Year, e.g. 2025.
    pub year: i64,
    /// Month, 1..=12.
    pub month: u32,
    /// Day of the month, 1..=31.
    pub day: u32,
    /// Hour, 0..=23.
    pub hour: u32,
    /// Minute, 0..=59.
    pub minute: u32,
    /// Second, 0..=59.
    pub second: u32,
    /// Millisecond, 0..=999.
    pub millisecond: u32,
}

impl UtcDateTime {
    /// The UTC date and time of `t` (the epoch if `t` is before it).
    pub fn of(t: SystemTime) -> Self {
        let d = t.duration_since(UNIX_EPOCH).unwrap_or_default();
        let secs = d.as_secs();
        let (days, rem) = (secs / 86_400, secs % 86_400);
        let (year, month, day) = civil_from_days(days as i64);
        Self {
            year,
            month,
            day,
            hour: (rem / 3600) as u32,
            minute: (rem % 3600 / 60) as u32,
            second: (rem % 60) as u32,
            millisecond: d.subsec_millis(),
        }
    }

    /// Now, UTC.
    pub fn now() -> Self {
        Self::of(SystemTime::now())
    }

    /// `YYYY-MM-DDTHH:MM:SS.mmmZ` (RFC 3339, milliseconds).
    pub fn rfc3339(&self) -> String {
        format!(
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
            self.year, self.month, self.day, self.hour, self.minute, self.second, self.millisecond
        )
    }

    /// `YYYYmmdd-HHMMSS`, for file and directory names (whole seconds).
    pub fn compact(&self) -> String {
        format!(
            "{:04}{:02}{:02}-{:02}{:02}{:02}",
            self.year, self.month, self.day, self.hour, self.minute, self.second
        )
    }
}

/// `YYYY-MM-DDTHH:MM:SS.mmmZ` of a system time (UTC; the epoch if before it).
pub fn rfc3339_utc(t: SystemTime) -> String {
    UtcDateTime::of(t).rfc3339()
}

/// (year, month, day) of a day count since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn dates_are_utc_civil_dates() {
        assert_eq!(rfc3339_utc(UNIX_EPOCH), "1970-01-01T00:00:00.000Z");
        let leap = UNIX_EPOCH + Duration::from_millis(951_782_400_123); // 2000-02-29
        assert_eq!(rfc3339_utc(leap), "2000-02-29T00:00:00.123Z");
        let t = UNIX_EPOCH + Duration::from_secs(1_765_000_000);
        assert_eq!(rfc3339_utc(t), "2025-12-06T05:46:40.000Z");
        assert_eq!(UtcDateTime::of(t).compact(), "20251206-054640");
        // 2100 is not a leap year; 2400 is.
        let d = |days: u64| UtcDateTime::of(UNIX_EPOCH + Duration::from_secs(days * 86_400));
        assert_eq!((d(47_541).month, d(47_541).day), (3, 1)); // 2100-03-01
        assert_eq!((d(157_113).month, d(157_113).day), (2, 29)); // 2400-02-29
    }

    #[test]
    fn before_the_epoch_reads_as_the_epoch() {
        let t = UNIX_EPOCH - Duration::from_secs(10);
        assert_eq!(UtcDateTime::of(t).compact(), "19700101-000000");
    }
}

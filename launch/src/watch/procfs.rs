//! CPU and memory of a process from `/proc/<pid>/stat` and `/proc/<pid>/status`.

/// One reading of a process's CPU time and resident memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcReading {
    /// User + system CPU time so far, clock ticks (`sysconf(_SC_CLK_TCK)` per second).
    pub cpu_ticks: u64,
    /// Resident set size, KiB (`VmRSS`).
    pub rss_kib: u64,
}

/// Read process `pid`; `None` if it does not exist (any more) or cannot be read.
pub fn read(pid: i32) -> Option<ProcReading> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    Some(ProcReading {
        cpu_ticks: cpu_ticks(&stat)?,
        rss_kib: rss_kib(&status)?,
    })
}

/// utime + stime (fields 14 and 15) of a `/proc/<pid>/stat` line. The command name in
/// parentheses may contain spaces, so fields are counted after its closing parenthesis.
pub fn cpu_ticks(stat: &str) -> Option<u64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // After ")": field 3 (state) is f[0], so field n is f[n - 3].
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

/// `VmRSS` of a `/proc/<pid>/status` text, KiB (0 for a process without memory, e.g. a
/// zombie, which has no `VmRSS` line).
pub fn rss_kib(status: &str) -> Option<u64> {
    Some(
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .unwrap_or(0),
    )
}

/// Clock ticks per second of `/proc` CPU times.
pub fn clock_ticks_per_s() -> f64 {
    // SAFETY: sysconf only reads a system constant.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 { t as f64 } else { 100.0 }
}

/// The command line of process `pid`, one entry per argument (empty if unreadable).
pub fn cmdline(pid: i32) -> Vec<String> {
    std::fs::read(format!("/proc/{pid}/cmdline"))
        .map(|b| {
            b.split(|&c| c == 0)
                .filter(|a| !a.is_empty())
                .map(|a| String::from_utf8_lossy(a).into_owned())
                .collect()
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_and_status_parse_and_this_process_reads() {
        let stat = "1234 (hil plant) S 1 2 3 4 5 6 7 8 9 10 42 8 0 0 20 0 1 0";
        assert_eq!(cpu_ticks(stat), Some(50));
        assert_eq!(rss_kib("Name:\tx\nVmRSS:\t  5120 kB\n"), Some(5120));
        assert_eq!(rss_kib("Name:\tzombie\n"), Some(0));
        let me = read(std::process::id() as i32).expect("own /proc entry");
        assert!(me.rss_kib > 0);
        assert!(!cmdline(std::process::id() as i32).is_empty());
        assert!(read(i32::MAX).is_none());
    }
}

//! What the figures were measured on: CPUs, kernel, load.

use serde::Serialize;

/// The host, as a benchmark report records it.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    /// Online CPUs (`nproc`).
    pub nproc: usize,
    /// The first lines of `lscpu` (empty if it is not installed).
    pub lscpu: Vec<String>,
    /// Kernel release.
    pub kernel: String,
    /// `/proc/loadavg` when the run started.
    pub load_before: String,
    /// `/proc/loadavg` when the run ended (filled in at the end).
    pub load_after: String,
}

/// `/proc/loadavg` without the trailing newline.
pub fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

impl Machine {
    /// Probe the host now.
    pub fn probe() -> Self {
        let lscpu = std::process::Command::new("lscpu")
            .output()
            .map(|o| {
                String::from_utf8_lossy(&o.stdout)
                    .lines()
                    .take(16)
                    .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
                    .collect()
            })
            .unwrap_or_default();
        Self {
            nproc: std::thread::available_parallelism().map_or(0, |n| n.get()),
            lscpu,
            kernel: std::fs::read_to_string("/proc/sys/kernel/osrelease")
                .map(|s| s.trim().to_string())
                .unwrap_or_default(),
            load_before: loadavg(),
            load_after: String::new(),
        }
    }

    /// The `Model name` line of lscpu, if any.
    pub fn cpu_model(&self) -> &str {
        self.lscpu
            .iter()
            .find_map(|l| l.strip_prefix("Model name: "))
            .unwrap_or("?")
    }
}

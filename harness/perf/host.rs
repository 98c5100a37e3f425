//! The machine a measurement runs on: its name, which names perf's folder (and soak's), and its
//! load, which perf records before and after its runs.

/// The host's name (`/etc/hostname`), `unknown` without one.
pub fn machine() -> String {
    std::fs::read_to_string("/etc/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// The 1-minute load average (`/proc/loadavg`), NaN when it cannot be read.
pub fn load_1m() -> f64 {
    std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok())).unwrap_or(f64::NAN)
}

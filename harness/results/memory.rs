//! A worker's resident memory: what a worker reports after each episode, and what `flowbench
//! soak` plots.

use serde::{Deserialize, Serialize};

/// A worker process's resident memory, kB: now (after an episode, its scene freed) and its peak
/// so far (`/proc/self/status`'s VmRSS and VmHWM). Zero when unknown (a worker that died).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Memory {
    pub rss_kb: u64,
    pub peak_rss_kb: u64,
}

impl Memory {
    /// This process's memory now.
    pub fn of_this_process() -> Self {
        let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
        Self { rss_kb: status_kb(&status, "VmRSS:"), peak_rss_kb: status_kb(&status, "VmHWM:") }
    }
}

/// A `kB` field of `/proc/<pid>/status`.
fn status_kb(status: &str, field: &str) -> u64 {
    status.lines().find_map(|l| l.strip_prefix(field).and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())).unwrap_or(0)
}

/// A worker's memory after one episode of a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MemorySample {
    pub slot: usize,
    pub task: String,
    pub trial: u32,
    pub memory: Memory,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_is_read_from_the_status_fields() {
        let status = "Name:\tflowbench\nVmHWM:\t  712340 kB\nVmRSS:\t  401200 kB\nThreads:\t4\n";
        assert_eq!(status_kb(status, "VmRSS:"), 401_200);
        assert_eq!(status_kb(status, "VmHWM:"), 712_340);
        assert_eq!(status_kb(status, "VmSwap:"), 0);
        let now = Memory::of_this_process();
        assert!(now.rss_kb > 0 && now.peak_rss_kb >= now.rss_kb, "{now:?}");
    }
}

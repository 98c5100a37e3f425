//! The driver ↔ worker protocol: JSON lines over the worker's stdin and a private copy of its
//! stdout. The driver sends one `Hello` (the resolved config), then one `Job` at a time; the
//! worker answers `Ready` (or `Fatal`) once, then one `Done` per job.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::results::record::{EpisodeRecord, StepFlow};

/// The first line to a worker.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hello {
    /// The resolved config tree (`config.json`).
    pub config: serde_json::Value,
    /// The run directory, where a worker writes the videos `run.videos` asks for.
    #[serde(default)]
    pub run_dir: Option<std::path::PathBuf>,
}

/// One episode to run.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    pub task: String,
    pub trial: u32,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Reply {
    /// The worker built its model and kinematics and takes jobs.
    Ready {
        /// The name results are reported under.
        model: String,
        /// Versions of the engine stack, for provenance.
        packages: BTreeMap<String, String>,
    },
    /// The worker cannot start (a model that does not load, a server that does not answer):
    /// the run stops with this message.
    Fatal { error: String },
    /// A finished episode, with the worker's memory after it.
    Done { record: Box<EpisodeRecord>, flows: Vec<StepFlow>, memory: Memory },
}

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

/// One protocol line (no newline inside: serde_json escapes them).
pub fn line<T: Serialize>(msg: &T) -> String {
    serde_json::to_string(msg).expect("protocol messages serialise") + "\n"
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

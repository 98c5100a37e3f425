//! What `flowbench perf` is asked to measure.

use std::path::PathBuf;

use crate::config::Config;
use crate::spec::Tasks;

/// What `perf` measures: the oracle config (its trials and tasks), at each worker count.
pub struct PerfRequest {
    pub cfg: Config,
    pub resolved: serde_json::Value,
    pub tasks: Tasks,
    /// The worker counts to measure; the speed-up compares the first two.
    pub jobs: Vec<u32>,
    /// The output folder (default: results/perf/<YYYY-MM-DD>-<machine>).
    pub out: Option<PathBuf>,
}

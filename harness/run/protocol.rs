//! The driver ↔ worker protocol: JSON lines over the worker's stdin and a private copy of its
//! stdout. The driver sends one `Hello` (the resolved config), then one `Job` at a time; the
//! worker answers `Ready` (or `Fatal`) once, then one `Done` per job.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::results::memory::Memory;
use crate::results::record::{EpisodeRecord, StepFlow};
use crate::sim::mujoco::SceneCounts;

/// The first line to a worker.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hello {
    /// The resolved config tree (`config.json`).
    pub config: serde_json::Value,
    /// The run directory, where a worker writes the videos `run.videos` asks for.
    #[serde(default)]
    pub run_dir: Option<std::path::PathBuf>,
    /// `flow.sealed_python`, which `config` lacks: how the run is carried out, never recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sealed_python: Option<std::path::PathBuf>,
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
    /// A finished episode, with the worker's memory after it and how its scenes were made
    /// during it (none from an older worker, or on SAPIEN).
    Done {
        record: Box<EpisodeRecord>,
        flows: Vec<StepFlow>,
        memory: Memory,
        #[serde(default)]
        scenes: SceneCounts,
    },
}

/// One protocol line (no newline inside: serde_json escapes them).
pub fn line<T: Serialize>(msg: &T) -> String {
    serde_json::to_string(msg).expect("protocol messages serialise") + "\n"
}

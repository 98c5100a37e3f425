//! The `run` section: what a run evaluates (backend, model, trials, seed, tasks) and how it is
//! carried out (executor, Ray address; never recorded).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::sim::Backend;
use crate::spec::field::{at_least_one, positive, FieldError};
use crate::spec::id::TaskId;
use crate::spec::model::ModelSpec;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    pub backend: Backend,
    pub model: ModelSpec,
    pub trials: u32,
    pub seed: u64,
    pub tasks_file: PathBuf,
    /// The task ids to run, in order (`--tasks`); `None`: every task of the tasks file. Part of
    /// the config so that `--resume` rebuilds the same plan from `config.json`.
    #[serde(default)]
    pub tasks: Option<Vec<TaskId>>,
    /// Per-episode wall-clock limit: the episode checks it between policy steps, and the
    /// worker's supervisor kills a worker that has not answered soon after it (`timeout_wall`).
    pub wall_timeout_s: f64,
    /// Also write every policy step's query points and acted-on flow to `flows.jsonl`.
    pub record_flows: bool,
    /// Which episodes also get a rollout video in `DIR/videos/` (`--videos`).
    #[serde(default)]
    pub videos: VideoSelect,
    /// Where the episodes run (`--executor`). How a run is carried out, not what it evaluates:
    /// left out of `config.json` and its hash, like `--jobs` (see [`EXECUTION_KEYS`]).
    #[serde(default)]
    pub executor: ExecutorKind,
    /// The Ray cluster for `executor: ray` (`--ray-address`); `None`: `RAY_ADDRESS`, else the
    /// cluster started on this machine.
    #[serde(default)]
    pub ray_address: Option<String>,
    /// A local worker resident over this many MB after an episode is replaced before its next
    /// one; `None`: never. An execution key, like `executor`.
    #[serde(default)]
    pub max_worker_rss_mb: Option<u64>,
}

impl RunConfig {
    /// The tasks file to read: `tasks_file` is recorded relative to the project root, or
    /// absolute (the loader makes it so; docs/install.md).
    pub fn tasks_path(&self) -> PathBuf {
        crate::sim::python::project_root().join(&self.tasks_file)
    }

    /// The rules serde cannot check; fields relative to `run`.
    pub fn validate(&self) -> Result<(), FieldError> {
        at_least_one("trials", self.trials.into())?;
        if self.tasks_file.as_os_str().is_empty() {
            return Err(FieldError::new("tasks_file", "must name a file"));
        }
        if self.tasks.as_ref().is_some_and(|t| t.is_empty()) {
            return Err(FieldError::new("tasks", "must name at least one task (or be null for all)"));
        }
        if let Some(ids) = &self.tasks {
            let mut twice: Vec<String> = Vec::new();
            for id in ids.iter().map(|id| id.to_string()) {
                if ids.iter().filter(|o| o.to_string() == id).count() > 1 && !twice.contains(&id) {
                    twice.push(id);
                }
            }
            if !twice.is_empty() {
                return Err(FieldError::new("tasks", format!("names {} more than once; give each task once", twice.join(", "))));
            }
        }
        if self.max_worker_rss_mb == Some(0) {
            return Err(FieldError::new("max_worker_rss_mb", "must be at least 1 (MB), or null for no ceiling"));
        }
        positive("wall_timeout_s", self.wall_timeout_s)
    }
}

/// The episodes of a run that get a video: each chosen one is re-run with frame capture, so
/// `none` and the successes under `failures` cost nothing.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum VideoSelect {
    #[default]
    None,
    Failures,
    All,
}

impl VideoSelect {
    /// Whether an episode that ended this way gets a video.
    pub fn wants(self, success: bool) -> bool {
        match self {
            VideoSelect::None => false,
            VideoSelect::Failures => !success,
            VideoSelect::All => true,
        }
    }
}

/// The `run` keys that say how a run is carried out: never part of a run's recorded config, so a
/// run resumes on another executor and a Ray run and a local one compare as one evaluation.
pub const EXECUTION_KEYS: [&str; 3] = ["executor", "ray_address", "max_worker_rss_mb"];

/// Where a run's episodes run: `local` worker processes (`--jobs`) or tasks on a Ray cluster.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ExecutorKind {
    #[default]
    Local,
    Ray,
}

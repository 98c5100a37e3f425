//! The config layer: the aggregate config tree (flowbench.yaml), its loading with `--config FILE`
//! and `--set key.path=value` overrides, its hash, and the rules that relate the sections. Each
//! section's struct and its own checks live in the layer it configures (`scene::config`,
//! `observe::config`, `flow::config`, `policy::config`, `control::config`, `video::config`); this
//! layer imports them, prefixes their fields and names the file.

pub mod diff;
pub mod hash;
pub mod load;
#[cfg(test)]
mod load_fuzz;
mod overrides;
pub mod recorded;
mod rules;
pub mod run;
pub mod selection;
pub mod sweep;
#[cfg(test)]
mod sweep_fuzz;
#[cfg(test)]
mod test_files;
mod tree;

use serde::{Deserialize, Serialize};
use serde_json::Value;

pub use diff::config_diff;
pub use hash::{config_hash, sha256_hex};
pub use load::{load_config, load_config_flagged, tasks_of};
pub use recorded::{recorded_before_native_osc, RENAMED_OSC};

use crate::control::config::ControlConfig;
use crate::flow::config::FlowConfig;
use crate::observe::config::ObserveConfig;
use crate::policy::config::PolicyConfig;
use crate::scene::config::CameraConfig;
use crate::sim::config::SimConfig;
use crate::spec::task::TaskFile;
use crate::video::config::VideoConfig;
use run::RunConfig;

/// The whole config tree, one section a layer. Its JSON (keys sorted) is a run's `config.json`,
/// and the hash of that JSON names the evaluation: the field names and their serde forms are
/// part of every committed result.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub run: RunConfig,
    pub camera: CameraConfig,
    pub observe: ObserveConfig,
    pub flow: FlowConfig,
    pub policy: PolicyConfig,
    pub control: ControlConfig,
    /// Rollout videos (`flowbench render`, `run.videos`): they never change an episode.
    #[serde(default)]
    pub video: VideoConfig,
    /// The engines' own options (the cloth's step). Defaulted, and recorded in config.json only
    /// when not at the default (`config::load`), so every run recorded before the knob existed
    /// keeps its hash.
    #[serde(default)]
    pub sim: SimConfig,
    /// The resolved definitions of the run's tasks (their tasks-file entries with the objects
    /// and scenes they use, in the tasks file's schema). Never set in flowbench.yaml: the run
    /// plan writes them into `config.json` (`run::runner::RunPlan`), so that its hashes cover
    /// the thresholds, masses, step sizes and budgets, and the workers run exactly these. Absent
    /// in runs recorded before they were.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task_definitions: Option<TaskFile>,
}

/// The top-level key of `config.json` that holds the run's resolved task definitions
/// (`Config::task_definitions`).
pub const TASK_DEFINITIONS_KEY: &str = "task_definitions";

/// `resolved` without its `task_definitions`: the config as the config files and flags make it.
impl Config {
    /// What `flow::build_model` needs of the config.
    pub fn model_settings(&self) -> crate::flow::build::ModelSettings<'_> {
        crate::flow::build::ModelSettings { flow: &self.flow, camera: &self.camera, wall_timeout_s: self.run.wall_timeout_s }
    }
}

pub fn without_task_definitions(resolved: &Value) -> Value {
    let mut v = resolved.clone();
    if let Some(top) = v.as_object_mut() {
        top.remove(TASK_DEFINITIONS_KEY);
    }
    v
}

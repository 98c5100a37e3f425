//! `DIR/manifest.json`: what a dataset is and how it was made (the request, the resolved config
//! and its hash, the tasks hash, the flowbench version and commit), and what each split holds.
//! Written when an export starts (so its workers and a resumed export read the same request) and
//! again when it ends, with the clips each split got.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::clip::{CandidateRule, Embodiment};
use super::schema::{PointClass, SCHEMA_VERSION};
use super::shard::ShardShape;
use super::DatasetError;

pub const MANIFEST_FILE: &str = "manifest.json";

/// The splits, in the order clips are numbered.
pub const SPLITS: [&str; 3] = ["train", "val", "test"];

/// What `flowbench export` was asked for; a resumed export must ask for the same.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportRequest {
    pub tasks: Vec<String>,
    /// The base seed of the export's own seed namespace (`spec::seed::export_seed`).
    pub seed: u64,
    /// Clips per task in each split.
    pub clips_per_task: BTreeMap<String, u32>,
    pub embodiment: Embodiment,
    /// Views (clips) of each randomised scene: the same trial, the part at different progress.
    pub clips_per_scene: u32,
    /// At most this many candidate query points per clip.
    pub candidates: usize,
    /// Where the candidates come from; manifests made before the rule existed used `object`.
    #[serde(default)]
    pub candidate_rule: CandidateRule,
    pub clips_per_shard: usize,
}

/// A clip that could not be made, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkippedClip {
    pub task: String,
    pub scene: u32,
    pub view: u32,
    pub seed: u64,
    pub reason: String,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SplitSummary {
    /// Clips planned: tasks × clips per task.
    pub planned: usize,
    /// Clips written (planned less skipped); 0 until the export finishes.
    pub clips: usize,
    /// Shard files, relative to the dataset directory.
    pub shards: Vec<String>,
    pub skipped: Vec<SkippedClip>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub schema_version: u32,
    pub flowbench_version: String,
    pub git_sha: String,
    pub git_dirty: bool,
    pub request: ExportRequest,
    pub backend: String,
    pub shape: ShardShape,
    /// `scene_label` codes and what they mean.
    pub classes: BTreeMap<String, String>,
    pub splits: BTreeMap<String, SplitSummary>,
    /// Every clip planned was attempted (written or skipped).
    pub complete: bool,
    pub tasks_sha256: String,
    pub config_sha256: String,
    /// The resolved config the clips were made with.
    pub config: Value,
}

impl Manifest {
    pub fn classes() -> BTreeMap<String, String> {
        PointClass::ALL.iter().map(|c| (c.code().to_string(), c.name().to_string())).collect()
    }

    pub fn path(dir: &Path) -> PathBuf {
        dir.join(MANIFEST_FILE)
    }

    pub fn write(&self, dir: &Path) -> Result<(), DatasetError> {
        let path = Manifest::path(dir);
        let text = serde_json::to_string_pretty(self).expect("a manifest serialises") + "\n";
        crate::results::store::write_whole(&path, &text).map_err(|error| DatasetError::Io { path, error })
    }

    /// Reads `dir`'s manifest, refusing one of another schema version.
    pub fn read(dir: &Path) -> Result<Manifest, DatasetError> {
        let path = Manifest::path(dir);
        let text = std::fs::read_to_string(&path).map_err(|error| DatasetError::Io { path: path.clone(), error })?;
        let v: Value = serde_json::from_str(&text).map_err(|e| DatasetError::Manifest { path: path.clone(), reason: e.to_string() })?;
        let version = v.get("schema_version").and_then(Value::as_u64);
        if version != Some(u64::from(SCHEMA_VERSION)) {
            let found = version.map_or_else(|| "none".to_string(), |n| n.to_string());
            return Err(DatasetError::Manifest {
                path,
                reason: format!("schema_version is {found}; this flowbench reads schema version {SCHEMA_VERSION}"),
            });
        }
        serde_json::from_value(v).map_err(|e| DatasetError::Manifest { path, reason: e.to_string() })
    }
}

//! What `flowbench score` reads of a dataset's `manifest.json`, and the checks it makes before
//! scoring anything: the schema version this build reads, the task definitions the clips were
//! made from (their hash against the current tasks file's), and the split asked for. Only the
//! fields scoring needs are read; the rest of the manifest is the exporter's (docs/dataset.md).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde_json::Value;

use super::schema::SCHEMA_VERSION;
use crate::results::provenance::tasks_sha256;
use crate::spec::Tasks;

/// The manifest's file name inside a dataset directory.
pub const MANIFEST: &str = "manifest.json";

/// Why a dataset cannot be scored. Each message is one line naming the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error("{}: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{}: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("{}: schema_version is {found}, this flowbench reads {SCHEMA_VERSION}; export the dataset again", path.display())]
    SchemaVersion { path: PathBuf, found: String },
    #[error("{}: task `{task}` of `request.tasks` is not in {}", path.display(), tasks_file.display())]
    UnknownTask { path: PathBuf, task: String, tasks_file: PathBuf },
    #[error(
        "{}: tasks_sha256 {found} does not match the tasks file {} ({current}); the clips were made from other task definitions, export again",
        path.display(), tasks_file.display()
    )]
    TasksHash { path: PathBuf, found: String, current: String, tasks_file: PathBuf },
    #[error("{}: `splits` has no split `{split}` (it has: {have})", path.display())]
    MissingSplit { path: PathBuf, split: String, have: String },
    #[error("{}: splits.{split}.clips is 0; there is nothing to score", path.display())]
    EmptySplit { path: PathBuf, split: String },
}

/// One split's entry: its clip count and its shards, relative to the dataset directory.
#[derive(Debug, Clone, Deserialize)]
pub struct SplitEntry {
    pub clips: usize,
    pub shards: Vec<PathBuf>,
}

/// The export request's fields that scoring reads.
#[derive(Debug, Clone, Deserialize)]
pub struct RequestView {
    pub tasks: Vec<String>,
}

/// The manifest's fields that scoring reads (`dataset::manifest::Manifest`; others are ignored,
/// so a dataset written by a later flowbench of the same schema still scores).
#[derive(Debug, Clone, Deserialize)]
pub struct ManifestView {
    pub schema_version: u32,
    pub tasks_sha256: String,
    pub request: RequestView,
    pub splits: BTreeMap<String, SplitEntry>,
}

/// A dataset that passed the checks, and the shards of the split to score.
#[derive(Debug, Clone)]
pub struct CheckedDataset {
    pub dir: PathBuf,
    pub manifest: ManifestView,
    pub split: String,
    pub shards: Vec<PathBuf>,
}

/// The hash a dataset's `tasks_sha256` holds: that of the whole tasks file it was made from
/// (descriptions aside, which serialise to nothing), as `export` writes it.
pub fn dataset_tasks_sha256(tasks: &Tasks) -> String {
    tasks_sha256(&tasks.file)
}

/// Reads `dir/manifest.json` and checks it against this build and `tasks`, for `split`.
pub fn check_dataset(dir: &Path, tasks: &Tasks, split: &str) -> Result<CheckedDataset, CheckError> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|source| CheckError::Read { path: path.clone(), source })?;
    let value: Value = serde_json::from_str(&text).map_err(|e| CheckError::Parse { path: path.clone(), message: e.to_string() })?;
    // The version first, so that a manifest of another schema is named as such, not as a
    // missing or mistyped field.
    match value.get("schema_version") {
        Some(v) if v.as_u64() == Some(u64::from(SCHEMA_VERSION)) => {}
        other => {
            let found = other.map_or_else(|| "missing".to_string(), Value::to_string);
            return Err(CheckError::SchemaVersion { path, found });
        }
    }
    let manifest: ManifestView =
        serde_json::from_value(value).map_err(|e| CheckError::Parse { path: path.clone(), message: e.to_string() })?;
    if let Some(task) = manifest.request.tasks.iter().find(|id| tasks.task(id).is_none()) {
        return Err(CheckError::UnknownTask { path, task: task.clone(), tasks_file: tasks.path.clone() });
    }
    let current = dataset_tasks_sha256(tasks);
    if current != manifest.tasks_sha256 {
        let found = manifest.tasks_sha256.clone();
        return Err(CheckError::TasksHash { path, found, current, tasks_file: tasks.path.clone() });
    }
    let Some(entry) = manifest.splits.get(split) else {
        let have = manifest.splits.keys().cloned().collect::<Vec<_>>().join(", ");
        return Err(CheckError::MissingSplit { path, split: split.to_string(), have });
    };
    if entry.clips == 0 || entry.shards.is_empty() {
        return Err(CheckError::EmptySplit { path, split: split.to_string() });
    }
    let shards = entry.shards.iter().map(|s| dir.join(s)).collect();
    Ok(CheckedDataset { dir: dir.to_path_buf(), manifest, split: split.to_string(), shards })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::score::tests::synthetic_clip;
    use crate::dataset::score::{score_split, ScoreOptions};
    use crate::dataset::shard::{write_shard, ShardShape};
    use crate::flow::config::SampleSelect;
    use crate::flow::Oracle;
    use crate::spec::load_tasks;
    use serde_json::json;

    fn tasks() -> Tasks {
        load_tasks(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks.yaml")).expect("tasks.yaml loads")
    }

    /// A dataset directory with a test split of two shards and a manifest edited by `edit`.
    fn dataset(name: &str, edit: impl FnOnce(&mut Value)) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("flowbench-score-check-{name}-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("test")).unwrap();
        let shape = ShardShape { scene_rows: 320, query_rows: 300, horizon: 3 };
        for (i, seeds) in [[1u64, 2], [3, 4]].iter().enumerate() {
            let clips: Vec<_> = seeds.iter().map(|&s| synthetic_clip(s, "safe-open", 100 + 50 * s as usize)).collect();
            write_shard(&dir.join(format!("test/shard-{i:05}.npz")), &clips, shape).unwrap();
        }
        let ids = vec!["safe-open".to_string()];
        let mut m = json!({
            "schema_version": SCHEMA_VERSION,
            "tasks_sha256": dataset_tasks_sha256(&tasks()),
            "request": {"tasks": ids},
            "splits": {"test": {"clips": 4, "shards": ["test/shard-00000.npz", "test/shard-00001.npz"]}},
            "flowbench_version": "0.1.0",
        });
        edit(&mut m);
        std::fs::write(dir.join(MANIFEST), serde_json::to_string_pretty(&m).unwrap()).unwrap();
        dir
    }

    fn refusal(name: &str, split: &str, edit: impl FnOnce(&mut Value)) -> String {
        let dir = dataset(name, edit);
        let e = check_dataset(&dir, &tasks(), split).unwrap_err().to_string();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(!e.contains('\n'), "one line: {e}");
        assert!(e.starts_with(&dir.join(MANIFEST).display().to_string()), "names the file: {e}");
        e
    }

    #[test]
    fn a_good_dataset_is_read_and_scored_shard_by_shard() {
        let dir = dataset("good", |_| {});
        let data = check_dataset(&dir, &tasks(), "test").unwrap();
        assert_eq!(data.shards.len(), 2);
        let opts = ScoreOptions { queries: 128, samples: None, sample_select: SampleSelect::Longest };
        let mut seen = vec![];
        let clips = score_split(&mut Oracle::new(), &data, &opts, &mut |n| seen.push(n)).unwrap();
        assert_eq!(seen, [2, 4]);
        assert_eq!(clips.iter().map(|c| (c.seed, c.queries)).collect::<Vec<_>>(), [(1, 128), (2, 128), (3, 128), (4, 128)]);
        assert!(clips.iter().all(|c| c.accuracy.unwrap().ade_cm < 1e-4));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A model that wants the images is refused before any clip: a dataset keeps none.
    #[test]
    fn a_model_that_wants_the_images_is_refused() {
        struct Images;
        impl crate::flow::FlowPredictor for Images {
            fn info(&self) -> crate::flow::ModelInfo {
                let wants = crate::flow::Wants { camera: false, rgbd: true, pixels: false };
                crate::flow::ModelInfo { wants, ..crate::flow::ModelInfo::named("images") }
            }
            fn predict(&mut self, _: &crate::flow::FlowInput<'_>) -> Result<Vec<crate::flow::Flow>, crate::flow::FlowError> {
                unreachable!("refused before any call")
            }
        }
        let dir = dataset("images", |_| {});
        let data = check_dataset(&dir, &tasks(), "test").unwrap();
        let opts = ScoreOptions { queries: 128, samples: None, sample_select: SampleSelect::Longest };
        let e = score_split(&mut Images, &data, &opts, &mut |_| {}).unwrap_err().to_string();
        assert!(e.contains("wants `rgbd`") && e.contains("flowbench run"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn another_schema_version_is_refused_naming_the_field() {
        let e = refusal("version", "test", |m| m["schema_version"] = json!(SCHEMA_VERSION + 1));
        assert!(e.contains(&format!("schema_version is {}, this flowbench reads {SCHEMA_VERSION}", SCHEMA_VERSION + 1)), "{e}");
        let e = refusal("no-version", "test", |m| {
            m.as_object_mut().unwrap().remove("schema_version");
        });
        assert!(e.contains("schema_version is missing"), "{e}");
    }

    #[test]
    fn other_task_definitions_are_refused_naming_the_hash() {
        let e = refusal("hash", "test", |m| m["tasks_sha256"] = json!("0".repeat(64)));
        assert!(e.contains("tasks_sha256 0000") && e.contains("tasks.yaml"), "{e}");
        let e = refusal("task", "test", |m| m["request"]["tasks"] = json!(["safe-open", "no-such-task"]));
        assert!(e.contains("task `no-such-task` of `request.tasks` is not in"), "{e}");
    }

    #[test]
    fn a_missing_or_empty_split_is_refused() {
        let e = refusal("split", "val", |_| {});
        assert!(e.contains("`splits` has no split `val` (it has: test)"), "{e}");
        let e = refusal("empty", "test", |m| m["splits"]["test"] = json!({"clips": 0, "shards": []}));
        assert!(e.contains("splits.test.clips is 0"), "{e}");
    }
}

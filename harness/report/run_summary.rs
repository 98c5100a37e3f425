//! A run directory's summary files: `summary.json` (the provenance and the `Summary`),
//! `table.md` and `table.csv`, written from its episodes once the run has ended, and the run
//! read back for the other reports.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::report::marks::{marked, marks};
use crate::report::summary::{summarize, Summary};
use crate::report::table::{table_csv, table_markdown};
use crate::results::provenance::Provenance;
use crate::results::record::EpisodeRecord;
use crate::results::store::{read_episodes, write_run_file, StoreError};

/// `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunSummary {
    pub provenance: Provenance,
    #[serde(flatten)]
    pub summary: Summary,
}

/// The heading of a run's `table.md`.
pub fn run_title(p: &Provenance, controller: &str) -> String {
    let trials = crate::spec::words::count(p.trials, "trial");
    format!("flowbench: {} on {} ({controller} controller), {trials} per task", marked(&p.model, &marks(p)), p.backend)
}

/// Writes summary.json, table.md and table.csv into the run directory `dir` from every episode
/// in its episodes.jsonl, the `na_tasks` apart; table.md explains the provenance's marks
/// (`report::marks`) under the table. Returns the summary and table.md's text.
pub fn write_summary(
    dir: &Path,
    provenance: Provenance,
    na_tasks: &[String],
    controller: &str,
) -> Result<(RunSummary, String), StoreError> {
    let records = read_episodes(&dir.join("episodes.jsonl"))?;
    let summary = summarize(&records, na_tasks);
    let md = table_markdown(&summary, &run_title(&provenance, controller), &marks(&provenance));
    let rs = RunSummary { provenance, summary };
    write_run_file(dir, "summary.json", &(serde_json::to_string_pretty(&rs).expect("summaries serialise") + "\n"))?;
    write_run_file(dir, "table.md", &md)?;
    write_run_file(dir, "table.csv", &table_csv(&rs.summary))?;
    Ok((rs, md))
}

/// A run directory read back for reports: its summary (provenance, n/a tasks) and every episode.
#[derive(Debug, Clone)]
pub struct RunDir {
    pub dir: PathBuf,
    pub summary: RunSummary,
    pub episodes: Vec<EpisodeRecord>,
}

/// Reads `summary.json` and `episodes.jsonl` of a finished run.
pub fn read_run(dir: &Path) -> Result<RunDir, StoreError> {
    let read_err = |what, path: &Path, message: String| StoreError::Read { what, path: path.to_path_buf(), message };
    if !dir.is_dir() {
        return Err(read_err("run directory", dir, "no such directory".to_string()));
    }
    let summary_path = dir.join("summary.json");
    let text = std::fs::read_to_string(&summary_path).map_err(|e| read_err("summary", &summary_path, e.to_string()))?;
    let summary = serde_json::from_str(&text).map_err(|e| read_err("summary", &summary_path, e.to_string()))?;
    let episodes = read_episodes(&dir.join("episodes.jsonl"))?;
    Ok(RunDir { dir: dir.to_path_buf(), summary, episodes })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn committed_summaries_and_configs_still_load() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut runs: Vec<PathBuf> = std::fs::read_dir(root.join("results/baselines")).unwrap().flatten().map(|e| e.path()).collect();
        runs.push(root.join("tests/fixtures/oracle-mujoco-run"));
        let mut read = 0;
        for dir in runs.iter().filter(|d| d.join("summary.json").is_file()) {
            let run = read_run(dir).unwrap_or_else(|e| panic!("{e}"));
            let p = &run.summary.provenance;
            // Written before the fields existed: they take their defaults.
            assert!(p.tasks_sha256.is_empty() || p.tasks_sha256.len() == 64, "{}", dir.display());
            // The leaderboard reads each config.json back (through the typed config when it can).
            let text = std::fs::read_to_string(dir.join("config.json")).unwrap();
            let config: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(crate::report::leaderboard::eval_hash(&config).len(), 16);
            match config.get(crate::config::TASK_DEFINITIONS_KEY) {
                None => assert!(!p.model_in_process && p.tasks_sha256.is_empty(), "{}", dir.display()),
                // A run recorded with its task definitions: its summary names this very config
                // (issue #12 found a config.json spliced under another run's summary).
                Some(defs) => {
                    assert_eq!(p.config_hash, crate::config::config_hash(&config), "{}", dir.display());
                    assert_eq!(p.tasks_sha256, crate::config::sha256_hex(defs), "{}", dir.display());
                }
            }
            read += 1;
        }
        assert!(read >= 2, "only {read} committed runs");
    }

    #[test]
    fn the_summary_written_reads_back_and_its_title_carries_the_marks() {
        use crate::judge::failure::FailureLabel;
        use crate::results::record::tests::rec;
        let dir = std::env::temp_dir().join(format!("flowbench-run-summary-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut store = crate::results::store::Store::create(&dir, &serde_json::json!({})).unwrap();
        for r in [rec("safe-open", 0, None), rec("safe-open", 1, Some(FailureLabel::Timeout)), rec("drawer-open", 0, None)] {
            store.append(&r).unwrap();
        }
        drop(store);
        let mut provenance = crate::report::compare::tests::provenance("oracle");
        provenance.privileged = true;
        let (written, table) = write_summary(&dir, provenance, &["drawer-open".to_string()], "joint").unwrap();
        assert_eq!((written.summary.overall.trials, written.summary.overall.successes), (2, 1), "n/a tasks are not counted");
        assert!(table.starts_with("## flowbench: oracle [privileged] on mujoco (joint controller), 10 trials per task\n"), "{table}");
        let run = read_run(&dir).unwrap();
        assert_eq!(run.summary, written);
        assert_eq!(run.episodes.len(), 3);
        assert_eq!(std::fs::read_to_string(dir.join("table.md")).unwrap(), table);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

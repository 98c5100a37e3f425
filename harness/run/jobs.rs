//! A run's plan: its config with the task definitions it runs recorded in it, the tasks in
//! the order they run, and its jobs (every (task, trial) the backend can model).

use std::path::PathBuf;

use super::protocol::Job;
use crate::config::Config;
use crate::config::{config_diff, TASK_DEFINITIONS_KEY};
use crate::episode::unsupported::unsupported_tasks;
use crate::episode::EpisodeSpec;
use crate::judge::failure::FailureLabel;
use crate::results::record::EpisodeRecord;
use crate::spec::load::Tasks;

#[derive(Debug, thiserror::Error)]
pub enum RunPlanError {
    #[error("unknown task `{0}`; `flowbench list` shows the task ids")]
    UnknownTask(String),
    #[error(
        "--resume: the tasks file no longer defines the run's tasks as its config.json records them ({}); \
         restore it, or start a new run, {}",
        diff.join(", "),
        file.display()
    )]
    TasksChanged { file: PathBuf, diff: Vec<String> },
}

pub struct RunPlan {
    pub cfg: Config,
    pub resolved: serde_json::Value,
    pub tasks: Tasks,
    /// Task ids in the order they run (`run.tasks`, else every task of the file).
    pub task_ids: Vec<String>,
    pub out: PathBuf,
    /// Continue the run in `out`: its recorded episodes are kept and skipped.
    pub resume: bool,
    /// A resumed run given more trials than it recorded (`--resume DIR --trials N`): its
    /// config.json is rewritten with the new count. The new trials' seeds are those of a fresh
    /// run with N trials (`spec::seed`), so the topped-up run is that run.
    pub top_up: bool,
    /// Trials outer, tasks inner (`flowbench soak`): every task recurs all through the run rather
    /// than one task's trials coming together. The order never changes an episode.
    pub interleaved: bool,
    /// A resumed run's episodes recorded with this failure label run again, replacing their
    /// records (`--resume DIR --rerun LABEL`).
    pub rerun: Option<FailureLabel>,
}

impl RunPlan {
    /// Checks the task ids before anything runs (the config's rules have checked the backend),
    /// and records the resolved
    /// definitions of the tasks it runs in the config (`task_definitions`), so that the config's
    /// hashes cover them and the workers run exactly them. A resumed run must still find its
    /// recorded definitions in `tasks`; one recorded before definitions were keeps its config
    /// as it was.
    pub fn new(mut cfg: Config, mut resolved: serde_json::Value, tasks: Tasks, out: PathBuf, resume: bool) -> Result<Self, RunPlanError> {
        let all: Vec<String> = tasks.ids().into_iter().map(String::from).collect();
        let task_ids = match &cfg.run.tasks {
            None => all,
            Some(ids) => {
                for id in ids {
                    if tasks.task(id).is_none() {
                        return Err(RunPlanError::UnknownTask(id.to_string()));
                    }
                }
                ids.iter().map(|id| id.to_string()).collect()
            }
        };
        let definitions = tasks.definitions(&task_ids);
        match (&cfg.task_definitions, resume) {
            (Some(recorded), true) if *recorded != definitions => {
                let as_json = |d| serde_json::to_value(d).expect("task definitions serialise");
                let diff = config_diff(&as_json(recorded), &as_json(&definitions));
                return Err(RunPlanError::TasksChanged { file: tasks.path.clone(), diff });
            }
            (Some(_), true) | (None, true) => {}
            (_, false) => {
                resolved[TASK_DEFINITIONS_KEY] = serde_json::to_value(&definitions).expect("task definitions serialise");
                cfg.task_definitions = Some(definitions);
            }
        }
        Ok(Self { cfg, resolved, tasks, task_ids, out, resume, top_up: false, interleaved: false, rerun: None })
    }

    /// Every (task, trial) to run, in plan order: the backend's n/a tasks are never run.
    pub fn jobs(&self) -> Vec<Job> {
        let na: Vec<String> = unsupported_tasks(&self.tasks, &self.task_ids, &self.cfg).into_iter().map(|(t, _)| t).collect();
        let run: Vec<&String> = self.task_ids.iter().filter(|t| !na.contains(t)).collect();
        let job = |t: &String, trial| Job { task: t.clone(), trial };
        if self.interleaved {
            (0..self.cfg.run.trials).flat_map(|trial| run.iter().map(move |t| job(t, trial))).collect()
        } else {
            run.iter().flat_map(|t| (0..self.cfg.run.trials).map(move |trial| job(t, trial))).collect()
        }
    }
}

/// The record of `job` before it runs (`EpisodeSpec::blank_record`): what a supervisor records for an
/// episode its worker could not finish. The job's task must be one of `tasks`.
pub fn blank_record(cfg: &Config, tasks: &Tasks, job: &Job, model: &str) -> EpisodeRecord {
    let spec = EpisodeSpec::of(cfg, tasks, &job.task, job.trial).expect("jobs come from the plan's validated tasks");
    spec.blank_record(model.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::config_hash;
    use crate::config::load_config;
    use crate::results::provenance::tasks_sha256;
    use crate::results::store::Store;
    use crate::spec::load_tasks;
    use std::path::Path;

    fn root() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    fn temp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("flowbench-plan-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A fresh plan of safe-open and mug-pickup from the tasks file `file`.
    fn plan_from(file: &Path, out: &Path) -> RunPlan {
        let sets = [format!("run.tasks_file={}", file.display()), "run.tasks=[safe-open, mug-pickup]".to_string()];
        let (cfg, resolved) = load_config(&root().join("flowbench.yaml"), None, &sets).unwrap();
        let tasks = load_tasks(&cfg.run.tasks_path()).unwrap();
        RunPlan::new(cfg, resolved, tasks, out.to_path_buf(), false).unwrap()
    }

    #[test]
    fn editing_a_threshold_in_a_copy_of_the_tasks_file_changes_both_hashes() {
        let dir = temp("hashes");
        let original = std::fs::read_to_string(root().join("tasks.yaml")).unwrap();
        let copy = dir.join("tasks.yaml");
        // The config hash of the plan and the provenance's tasks_sha256; the config.json a run
        // writes is the plan's config, whose task definitions the leaderboard's evaluation hash
        // covers (`report::leaderboard`'s tests).
        let hashes = |text: &str| {
            std::fs::write(&copy, text).unwrap();
            let out = dir.join("run");
            let _ = std::fs::remove_dir_all(&out);
            let plan = plan_from(&copy, &out);
            drop(Store::create(&out, &plan.resolved).unwrap());
            let saved: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
            assert_eq!(saved, plan.resolved);
            let sha = tasks_sha256(plan.cfg.task_definitions.as_ref().expect("a fresh plan records its tasks"));
            (config_hash(&plan.resolved), sha)
        };
        let unedited = hashes(&original);
        assert_eq!(hashes(&original), unedited, "the same tasks give the same hashes");
        let threshold = "min_deg: 80}";
        let at: Vec<usize> = original.match_indices(threshold).map(|(i, _)| i).collect();
        let task_at = |i: usize| original[..at[i]].rsplit("- id: ").next().unwrap().lines().next().unwrap().to_string();
        assert_eq!((task_at(0), task_at(1)), ("safe-open".to_string(), "box-open".to_string()), "tasks.yaml's layout changed");
        let edit = |i: usize| format!("{}min_deg: 70}}{}", &original[..at[i]], &original[at[i] + threshold.len()..]);
        let edited = hashes(&edit(0));
        assert_ne!(edited.0, unedited.0, "config hash");
        assert_ne!(edited.1, unedited.1, "tasks_sha256");
        assert_eq!(hashes(&edit(1)), unedited, "box-open is not run: its threshold changes nothing");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_resumed_run_refuses_changed_tasks_and_an_old_one_keeps_its_config() {
        let dir = temp("resume");
        let original = std::fs::read_to_string(root().join("tasks.yaml")).unwrap();
        let copy = dir.join("tasks.yaml");
        std::fs::write(&copy, &original).unwrap();
        let plan = plan_from(&copy, &dir.join("run"));
        let tasks = load_tasks(&copy).unwrap();
        let again = RunPlan::new(plan.cfg.clone(), plan.resolved.clone(), tasks.clone(), dir.join("run"), true).unwrap();
        assert_eq!(again.resolved, plan.resolved);
        std::fs::write(&copy, original.replacen("min_deg: 80}", "min_deg: 70}", 1)).unwrap();
        let edited = load_tasks(&copy).unwrap();
        let e = RunPlan::new(plan.cfg.clone(), plan.resolved.clone(), edited, dir.join("run"), true).err().expect("refused");
        let msg = e.to_string();
        assert!(msg.contains("tasks[1].success.min_deg: 80.0 → 70.0") && msg.ends_with(&copy.display().to_string()), "{msg}");
        // A run recorded before task definitions were resumes with its config.json as it is.
        let (old_cfg, old) = load_config(&root().join("flowbench.yaml"), None, &[]).unwrap();
        let resumed = RunPlan::new(old_cfg, old.clone(), tasks, dir.join("old"), true).unwrap();
        assert_eq!(resumed.resolved, old);
        assert!(resumed.cfg.task_definitions.is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

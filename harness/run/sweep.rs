//! Running a sweep: each point is an ordinary run directory under the sweep's output, made by
//! the same driver and options as `flowbench run`. Rerunning resumes: finished points are
//! skipped, partial ones continue through the run's own resume, and a point whose config changed
//! is refused before any episode runs. The CLI writes each point's summary after it ran
//! (`report::run_summary`), and the sweep's tables after the last.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use super::jobs::{RunPlan, RunPlanError};
use super::runner::{run, RunError, RunOptions, RunOutcome};
use crate::config::sweep::ResolvedPoint;
use crate::config::without_task_definitions;
use crate::config::{config_diff, load_config};
use crate::results::store::{read_episodes, summarized_trials, StoreError};
use crate::spec::{load_tasks, SpecError};

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(
        "point `{label}` was run with another config ({}); remove its directory or write the sweep elsewhere with --out, {}",
        diff.join(", "),
        dir.display()
    )]
    ConfigChanged { label: String, dir: PathBuf, diff: Vec<String> },
    #[error("point `{label}`: cannot read its saved config: {message}, {}", path.display())]
    SavedConfig { label: String, path: PathBuf, message: String },
    #[error("point `{label}`: {source}")]
    Spec { label: String, source: SpecError },
    #[error("point `{label}`: {source}")]
    Store { label: String, source: StoreError },
    #[error("point `{label}`: {source}")]
    Plan { label: String, source: RunPlanError },
    #[error("point `{label}`: {source}")]
    Run { label: String, source: RunError },
}

/// What became of one point.
pub enum PointStatus {
    /// Every episode was already recorded and summarised: nothing ran.
    Finished,
    /// Ran (fresh, or resumed with `skipped > 0`).
    Ran(Box<RunOutcome>),
}

/// Where a point's run directory is.
pub fn point_dir(out: &Path, p: &ResolvedPoint) -> PathBuf {
    out.join(&p.point.label)
}

/// A point's plan, resuming when its directory already holds a run of the same config.
fn plan(out: &Path, p: &ResolvedPoint) -> Result<RunPlan, SweepError> {
    let label = || p.point.label.clone();
    let dir = point_dir(out, p);
    let saved = dir.join("config.json");
    let resume = saved.is_file();
    let (mut cfg, mut resolved) = (p.cfg.clone(), p.resolved.clone());
    if resume {
        // Through the loader, as `run --resume` reads it: a point saved before a knob existed
        // has the knob's default, not a change.
        let (saved_cfg, old) = load_config(&saved, None, &[]).map_err(|e| SweepError::SavedConfig {
            label: label(),
            path: saved.clone(),
            message: e.to_string(),
        })?;
        // The task definitions the point recorded are checked against the tasks file by the
        // run plan; the rest must be what the sweep resolves now.
        let diff = config_diff(&without_task_definitions(&old), &p.resolved);
        if !diff.is_empty() {
            return Err(SweepError::ConfigChanged { label: label(), dir, diff });
        }
        cfg.task_definitions = saved_cfg.task_definitions;
        resolved = old;
    }
    let tasks = load_tasks(&p.cfg.run.tasks_path()).map_err(|source| SweepError::Spec { label: label(), source })?;
    RunPlan::new(cfg, resolved, tasks, dir, resume).map_err(|source| SweepError::Plan { label: label(), source })
}

/// Whether every episode of the plan is recorded and the summary counts them all (a run stopped
/// before its summary has none, or an older one).
fn finished(plan: &RunPlan) -> Result<bool, StoreError> {
    let (summary, episodes) = (plan.out.join("summary.json"), plan.out.join("episodes.jsonl"));
    if !plan.resume || !summary.is_file() || !episodes.is_file() {
        return Ok(false);
    }
    let recorded: BTreeSet<(String, u32)> = read_episodes(&episodes)?.into_iter().map(|r| (r.task, r.trial)).collect();
    let jobs = plan.jobs();
    if !jobs.iter().all(|j| recorded.contains(&(j.task.clone(), j.trial))) {
        return Ok(false);
    }
    let counted = summarized_trials(&plan.out)?.unwrap_or(0) as usize;
    Ok(counted == jobs.len())
}

/// Every point's plan, its directory `out/<label>/`: every point's saved config is checked
/// first, so a changed point stops the sweep before any episode runs.
pub fn plan_points(points: &[ResolvedPoint], out: &Path) -> Result<Vec<RunPlan>, SweepError> {
    points.iter().map(|p| plan(out, p)).collect()
}

/// Runs one point of [`plan_points`] with `opts` (the same options a run takes), unless it is
/// finished already.
pub fn run_point(p: &ResolvedPoint, plan: &RunPlan, opts: &RunOptions) -> Result<PointStatus, SweepError> {
    let label = || p.point.label.clone();
    if finished(plan).map_err(|source| SweepError::Store { label: label(), source })? {
        return Ok(PointStatus::Finished);
    }
    Ok(PointStatus::Ran(Box::new(run(plan, opts).map_err(|source| SweepError::Run { label: label(), source })?)))
}

//! A fresh worker's first scene (`flowbench perf`, docs/perf.md): trial 0 of one task, run by a
//! worker of its own with an empty scene-template cache (the scene compiled: MuJoCo's first
//! compile in its process reads and processes the robot's meshes) and with the cache that run
//! filled (the template loaded and edited), cold and warm in turn; the episode's `scene` stage.

use std::path::{Path, PathBuf};

use serde_json::json;

use super::request::PerfRequest;
use crate::results::store::{read_episodes, StoreError};
use crate::run::jobs::{RunPlan, RunPlanError};
use crate::run::progress::ProgressMode;
use crate::run::runner::{run, Executor, RunError, RunOptions};
use crate::sim::mujoco::CACHE_VAR;
use crate::spec::id::TaskId;

/// Cold and warm runs each, alternated: the medians stand.
const REPEATS: usize = 3;

#[derive(Debug, thiserror::Error)]
pub enum FirstSceneError {
    #[error(transparent)]
    Plan(#[from] RunPlanError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Read(#[from] StoreError),
    #[error("the first-scene run recorded no scene time: {}", dir.display())]
    NoScene { dir: PathBuf },
    #[error("clearing the first-scene cache {}: {source}", dir.display())]
    Clear { dir: PathBuf, source: std::io::Error },
}

/// Medians of the first scene's seconds with an empty cache and with a filled one.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstScene {
    pub task: String,
    pub cold_s: f64,
    pub warm_s: f64,
}

/// Measures `task`'s first scene, its runs in `dir`. The runs' cache is a temporary folder of
/// their own, removed after: the user's is never emptied, and no model file is left in `dir`.
pub fn measure_first_scene(plan: &PerfRequest, exe: &Path, task: &TaskId, dir: &Path) -> Result<FirstScene, FirstSceneError> {
    let cache = std::env::temp_dir().join(format!("flowbench-first-scene-{}", std::process::id()));
    let (mut cold, mut warm) = (Vec::new(), Vec::new());
    for i in 0..REPEATS {
        clear(&cache)?;
        cold.push(scene_s(plan, exe, task, &cache, &dir.join(format!("cold{i}")))?);
        warm.push(scene_s(plan, exe, task, &cache, &dir.join(format!("warm{i}")))?);
    }
    clear(&cache)?;
    cold.sort_by(f64::total_cmp);
    warm.sort_by(f64::total_cmp);
    Ok(FirstScene { task: task.as_str().to_string(), cold_s: cold[REPEATS / 2], warm_s: warm[REPEATS / 2] })
}

fn clear(cache: &Path) -> Result<(), FirstSceneError> {
    match std::fs::remove_dir_all(cache) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(FirstSceneError::Clear { dir: cache.to_path_buf(), source: e }),
        _ => Ok(()),
    }
}

/// One run of trial 0 of `task` on one worker with its template cache in `cache`: the seconds of
/// its scene stage.
fn scene_s(plan: &PerfRequest, exe: &Path, task: &TaskId, cache: &Path, out: &Path) -> Result<f64, FirstSceneError> {
    let _ = std::fs::remove_dir_all(out);
    let mut cfg = plan.cfg.clone();
    cfg.run.tasks = Some(vec![task.clone()]);
    cfg.run.trials = 1;
    let mut resolved = plan.resolved.clone();
    if let Some(run) = resolved.get_mut("run").and_then(|r| r.as_object_mut()) {
        run.insert("tasks".into(), json!([task.as_str()]));
        run.insert("trials".into(), json!(1));
    }
    let run_plan = RunPlan::new(cfg, resolved, plan.tasks.clone(), out.to_path_buf(), false)?;
    let opts = RunOptions {
        jobs: 1,
        exe: exe.to_path_buf(),
        progress: ProgressMode::Quiet,
        executor: Executor::Local,
        worker_env: vec![(CACHE_VAR.to_string(), cache.to_path_buf())],
        // The cold figure is a worker's own compile, which the pre-pass would do instead.
        template_prepass: false,
    };
    run(&run_plan, &opts)?;
    let records = read_episodes(&out.join("episodes.jsonl"))?;
    let ms = records.first().and_then(|r| r.stage_wall_ms.get("scene")).copied();
    ms.map(|ms| ms / 1e3).ok_or_else(|| FirstSceneError::NoScene { dir: out.to_path_buf() })
}

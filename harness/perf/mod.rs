//! `flowbench perf`: the speed and memory benchmark. Runs the oracle benchmark at each worker
//! count, reads the per-stage timings the episodes recorded, and writes
//! `results/perf/<YYYY-MM-DD>-<machine>/perf.csv` (stable columns: metric, jobs, value, unit,
//! target, met) and `perf.md`, with the runs themselves under `runs/jobs<N>/`, and criterion's
//! estimates of the pure-Rust benchmarks in `criterion.csv` when they have been run.
//!
//! | file                 | what it measures or writes                                            |
//! |----------------------|-----------------------------------------------------------------------|
//! | `request.rs`         | what perf is asked: the oracle config, its tasks, the worker counts   |
//! | `metrics.rs`         | a run's rows, the floor's, the export's, the first scene's; targets   |
//! | `bare_engine.rs`           | episodes in this process beside the bare engine's floor               |
//! | `cloth_cost.rs`      | the fold's physics step beside its floor                              |
//! | `controller_cost.rs` | the OSC's episodes beside the joint controller's                      |
//! | `first_scene.rs`     | a fresh worker's first scene, with an empty and a filled template cache |
//! | `criterion.rs`       | criterion's estimates of the benchmarks, and the plugin call's row    |
//! | `targets.rs`         | one met / missed line per target, a miss with its reason              |
//! | `row.rs`             | one row of perf.csv and its target, and the CSV                       |
//! | `markdown.rs`        | perf.md: the table, the verdicts, the floor's episodes                |
//! | `host.rs`            | the machine's name and load                                           |
//!
//! This file runs them in turn (`perf`) and none of them imports it; among themselves they import
//! only what they read (the measurements' results and `row.rs`; `targets.rs` reads the floor's and
//! the fold's), so the files form no circle.

pub mod bare_engine;
pub mod cloth_cost;
pub mod controller_cost;
pub mod criterion;
pub mod first_scene;
pub mod host;
pub mod markdown;
pub mod metrics;
pub mod request;
pub mod row;
pub mod targets;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use self::bare_engine::{
    bare_engine_tasks, measure_bare_engine, summarize_bare_engine, BareEngineError, BareEngineSample, BareEngineSummary,
};
use self::cloth_cost::{cloth_rows, with_cloth, CLOTH_TASK};
use self::controller_cost::{controller_cost_rows, measure_controller_cost, ControllerCost};
use self::criterion::{criterion_csv, plugin_row};
use self::first_scene::{measure_first_scene, FirstScene};
use self::host::{load_1m, machine};
use self::markdown::markdown;
use self::metrics::{bare_engine_rows, export_rows, first_scene_rows, run_rows, ExportSpeed, SPEEDUP_TARGET};
use self::request::PerfRequest;
use self::row::{csv, Row};
use self::targets::target_lines;
use crate::results::provenance::{unix_now, utc_timestamp};
use crate::results::store::read_episodes;
use crate::run::jobs::RunPlan;
use crate::run::progress::ProgressMode;
use crate::run::runner::{run, Executor, RunOptions, RunOutcome};

/// The plan's tasks, in order.
fn planned(plan: &PerfRequest) -> Vec<String> {
    match &plan.cfg.run.tasks {
        Some(ids) => ids.iter().map(|t| t.as_str().to_string()).collect(),
        None => plan.tasks.ids().into_iter().map(String::from).collect(),
    }
}

/// The OSC's cost beside the joint controller's, on the floor's tasks.
fn controller_cost(plan: &PerfRequest) -> Result<Vec<ControllerCost>> {
    let ids = bare_engine_tasks(&planned(plan));
    eprintln!("perf: the OSC against the joint controller on {}", ids.join(", "));
    measure_controller_cost(&plan.cfg, &plan.tasks, &ids).context("the controllers' cost")
}

/// The first scene of the floor's first task, on MuJoCo (whose scenes have templates); `None`
/// on SAPIEN.
fn first_scene(plan: &PerfRequest, exe: &Path, dir: &Path) -> Result<Option<FirstScene>> {
    if plan.cfg.run.backend != crate::sim::Backend::Mujoco {
        eprintln!("perf: no first-scene measurement: SAPIEN builds every scene afresh");
        return Ok(None);
    }
    let Some(task) = bare_engine_tasks(&planned(plan)).first().and_then(|id| plan.tasks.task(id)).map(|t| t.id.clone()) else {
        return Ok(None);
    };
    eprintln!("perf: a fresh worker's first scene of {}, with an empty template cache and a filled one", task.as_str());
    measure_first_scene(plan, exe, &task, dir).map(Some).context("the first-scene measurement")
}

/// The floor episodes of the plan's tasks, each of its trials in a worker's order, and the fold's
/// trial 0 when the plan has it (its rows apart, `cloth_cost.rs`; the summary is the floor
/// tasks'); `None`, with a note, on an engine without a floor.
fn bare_engine(plan: &PerfRequest) -> Result<Option<(Vec<BareEngineSample>, BareEngineSummary)>> {
    let planned = planned(plan);
    let floor_ids = bare_engine_tasks(&planned);
    // The fold's episode is 5 s: its trial 0 alone, unless it is one of the floor tasks.
    let cloth: Vec<String> = with_cloth(&floor_ids, &planned).split_off(floor_ids.len());
    let trials = plan.cfg.run.trials;
    eprintln!(
        "perf: the engine floor on {} ({} each){}",
        floor_ids.join(", "),
        crate::spec::words::count(u64::from(trials), "trial"),
        cloth.first().map(|c| format!(" and {c}'s trial 0")).unwrap_or_default()
    );
    let measured = measure_bare_engine(&plan.cfg, &plan.tasks, &floor_ids, trials).and_then(|mut samples| {
        samples.extend(measure_bare_engine(&plan.cfg, &plan.tasks, &cloth, 1)?);
        Ok(samples)
    });
    match measured {
        Ok(samples) => {
            let floor_samples: Vec<BareEngineSample> = samples.iter().filter(|s| floor_ids.contains(&s.task)).cloned().collect();
            Ok(summarize_bare_engine(&floor_samples).map(|s| (samples, s)))
        }
        Err(BareEngineError::BareRun { source: source @ crate::sim::SimError::Unsupported { .. }, .. }) => {
            eprintln!("perf: no engine floor: {source}");
            Ok(None)
        }
        Err(e) => Err(e).context("the engine floor"),
    }
}

/// Runs the benchmark and writes its folder; returns the folder. `summarize` writes each run's
/// summary files once it has run (the CLI's `report::run_summary`, as after `flowbench run`).
/// `export(dir)` makes a small dataset export in `dir` and says how fast it went.
pub fn perf(
    plan: &PerfRequest,
    exe: &Path,
    progress: ProgressMode,
    mut summarize: impl FnMut(&RunPlan, &RunOutcome) -> Result<()>,
    export: impl FnOnce(&Path) -> Result<ExportSpeed>,
) -> Result<PathBuf> {
    let started = unix_now();
    let out =
        plan.out.clone().unwrap_or_else(|| PathBuf::from("results/perf").join(format!("{}-{}", &utc_timestamp(started)[..10], machine())));
    let (cfg, resolved, tasks) = (&plan.cfg, &plan.resolved, &plan.tasks);
    let load_before = load_1m();
    let mut rows = Vec::new();
    let mut speed = Vec::new();
    for &jobs in &plan.jobs {
        let dir = out.join("runs").join(format!("jobs{jobs}"));
        // perf owns its run folders: a previous measurement is replaced.
        let _ = std::fs::remove_dir_all(&dir);
        let run_plan = RunPlan::new(cfg.clone(), resolved.clone(), tasks.clone(), dir.clone(), false)?;
        let opts = RunOptions {
            jobs: jobs as usize,
            exe: exe.to_path_buf(),
            progress,
            executor: Executor::Local,
            worker_env: Vec::new(),
            template_prepass: true,
        };
        let outcome = run(&run_plan, &opts).with_context(|| format!("the perf run at --jobs {jobs}, {}", dir.display()))?;
        summarize(&run_plan, &outcome).with_context(|| format!("the perf run at --jobs {jobs}, {}", dir.display()))?;
        let records = read_episodes(&dir.join("episodes.jsonl"))?;
        eprintln!("perf: --jobs {jobs}: {} in {:.1} s", crate::spec::words::count(records.len() as u64, "episode"), outcome.wall_s);
        speed.push((jobs, records.len() as f64 / outcome.wall_s));
        rows.extend(run_rows(jobs, &outcome, &records));
    }
    if let [(j1, a), (j2, b), ..] = speed[..] {
        rows.push(Row::new(format!("speedup_jobs{j2}_over_jobs{j1}"), None, b / a, "x").target(">=", SPEEDUP_TARGET));
    }
    let speed = export(&out.join("export")).context("the perf export")?;
    eprintln!("perf: export at --jobs {}: {} clips in {:.1} s", speed.jobs, speed.clips, speed.wall_s);
    rows.extend(export_rows(&speed));
    rows.extend(first_scene(plan, exe, &out.join("first-scene"))?.as_ref().map(first_scene_rows).unwrap_or_default());
    let floor = bare_engine(plan)?;
    rows.extend(floor.as_ref().map(|(_, f)| bare_engine_rows(f)).unwrap_or_default());
    let cloth = floor.as_ref().and_then(|(samples, _)| samples.iter().find(|s| s.task == CLOTH_TASK));
    rows.extend(cloth.map(cloth_rows).unwrap_or_default());
    rows.extend(controller_cost_rows(&controller_cost(plan)?));
    rows.push(Row::new("load_avg_1m_before", None, load_before, "load"));
    rows.push(Row::new("load_avg_1m_after", None, load_1m(), "load"));
    rows.push(Row::new("cores", None, crate::run::runner::default_jobs() as f64, "cores"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    // The criterion benchmarks, if `cargo bench --bench pure --bench plugin` has run (`make perf`
    // runs it first): the pure-Rust parts and a plugin call, sealed and in process.
    if let Some(text) = criterion_csv(&crate::sim::python::project_root().join("target/criterion")) {
        rows.extend(plugin_row(&text));
        std::fs::write(out.join("criterion.csv"), text).with_context(|| format!("writing {}", out.join("criterion.csv").display()))?;
    }
    for line in target_lines(&rows, floor.as_ref().map(|(_, f)| f)) {
        eprintln!("perf: {}", line.trim_start_matches("- ").replace("**", ""));
    }
    std::fs::write(out.join("perf.csv"), csv(&rows)).with_context(|| format!("writing {}", out.join("perf.csv").display()))?;
    let header = format!(
        "# flowbench perf, {} on {}\n\n`flowbench perf --trials {}{} --jobs {}`: the oracle on MuJoCo. Stage times are wall ms per policy step (setup amortised), summed over the run's episodes; `other` is what no named stage covers. `overhead_over_engine` = other / (scene + render + physics); `harness_over_engine` counts cloud, reference, kabsch, ik and ruckig as harness too; `worker_busy_share` is the share of the workers' wall time spent inside episodes; `cores_used` = the workers' CPU time / wall time (what the shared machine gave the run). The engine floor: a few tasks' trials run again in the perf process, task by task as a worker runs them, each followed by the bare engine (a Python loop over `mj_step`, the observation's render pass) on the same scene for the same physics steps and renders, the steps replayed from the states the episode's chunks of at most 100 steps started in; `episode_over_floor` = the episodes' wall time / the floor's, `episode_over_floor.last_state` the same against the floor's first definition (its physics stepped from the episode's last state), and `episode_over_floor.trial0` the same over each task's trial 0 alone (its scene structure's first in the process, loaded from its template). The fold (`cloth_*`, when the run has it): its trial 0 beside its own floor in the same way, ms and solver iterations per physics step, and its wall time (`cloth_episode_s`). The same tasks' trial 0 under the joint controller and the native OSC, in the perf process: `osc_over_joint_episode_s` = the OSC's episodes' wall time / the joint controller's. `first_scene_s` is a fresh worker's first scene (trial 0 of the floor's first task, a worker of its own) with an empty scene-template cache and with the one that run filled, medians of three. The machine's 1-minute load average was {:.1} before and {:.1} after (2 cores, shared).",
        utc_timestamp(started),
        machine(),
        cfg.run.trials,
        cfg.run.tasks.as_ref().map(|t| format!(" --tasks {}", t.join(","))).unwrap_or_default(),
        plan.jobs.iter().map(|j| j.to_string()).collect::<Vec<_>>().join(","),
        load_before,
        load_1m()
    );
    let floor = floor.as_ref().map(|(samples, f)| (samples.as_slice(), f));
    std::fs::write(out.join("perf.md"), markdown(&rows, &header, floor))
        .with_context(|| format!("writing {}", out.join("perf.md").display()))?;
    Ok(out)
}

//! `flowbench perf`: the speed and memory benchmark. Runs the oracle benchmark at each worker
//! count, reads the per-stage timings the episodes recorded, and writes
//! `results/perf/<YYYY-MM-DD>-<machine>/perf.csv` (stable columns: metric, jobs, value, unit,
//! target, met) and `perf.md`, with the runs themselves under `runs/jobs<N>/`, and criterion's
//! estimates of the pure-Rust benchmarks in `criterion.csv` when they have been run.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::cloth_cost::{cloth_rows, with_cloth, CLOTH_TASK};
use super::controller_cost::{controller_cost_rows, measure_controller_cost, ControllerCost};
use super::first_scene::{measure_first_scene, FirstScene};
use super::floor::{floor_tasks, measure_floor, summarize_floor, FloorError, FloorSample, FloorSummary};
use super::plan::RunPlan;
use super::progress::ProgressMode;
use super::runner::{run, Executor, RunOptions, RunOutcome};
use super::targets::target_lines;
use crate::config::Config;
use crate::episode::stages::{ENGINE_STAGES, STAGES};
use crate::results::provenance::{unix_now, utc_timestamp};
use crate::results::record::EpisodeRecord;
use crate::results::store::read_episodes;
use crate::spec::Tasks;

/// The targets (docs/perf.md): the full benchmark's wall time at `FULL_RUN_JOBS` workers, the
/// harness's own overhead, the speed-up of a second worker, a worker's peak memory, episodes over
/// their engine floor, a fresh worker's first scene from the template cache, and a sealed plugin
/// call's overhead.
pub const FULL_RUN_TARGET_S: f64 = 45.0;
pub const FULL_RUN_JOBS: u32 = 2;
pub const OVERHEAD_TARGET: f64 = 0.15;
pub const SPEEDUP_TARGET: f64 = 1.8;
pub const RSS_TARGET_MB: f64 = 600.0;
pub const FLOOR_TARGET: f64 = 1.5;
pub const FIRST_SCENE_TARGET_S: f64 = 0.15;
pub const PLUGIN_CALL_TARGET_MS: f64 = 2.0;
/// The dataset export's throughput, at `EXPORT_JOBS` workers.
pub const EXPORT_TARGET_CLIPS_PER_S: f64 = 20.0;
pub const EXPORT_JOBS: u32 = 2;
/// The full benchmark: 18 tasks × 10 trials.
const FULL_EPISODES: usize = 180;

/// The CSV's columns, in order; never reordered, only appended to.
pub const CSV_COLUMNS: [&str; 6] = ["metric", "jobs", "value", "unit", "target", "met"];

/// What `perf` measures: the oracle config (its trials and tasks), at each worker count.
pub struct PerfPlan {
    pub cfg: Config,
    pub resolved: serde_json::Value,
    pub tasks: Tasks,
    /// The worker counts to measure; the speed-up compares the first two.
    pub jobs: Vec<u32>,
    /// The output folder (default: results/perf/<YYYY-MM-DD>-<machine>).
    pub out: Option<PathBuf>,
}

/// A dataset export's speed. The export sits above `run` in the layers, so `perf`'s caller makes
/// it (the CLI's `export`, the same code as `flowbench export`) and hands over what it measured.
pub struct ExportSpeed {
    pub jobs: u32,
    /// Clips made, in `wall_s` seconds.
    pub clips: usize,
    pub wall_s: f64,
    /// The workers' time per clip by stage (`scene`, `pose`, `scan`, `labels`), ms.
    pub ms_per_clip: Vec<(&'static str, f64)>,
}

/// One CSV row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub metric: String,
    pub jobs: Option<u32>,
    pub value: f64,
    pub unit: &'static str,
    /// `(comparison, bound)`: `("<=", 90.0)`.
    pub target: Option<(&'static str, f64)>,
}

impl Row {
    pub fn new(metric: impl Into<String>, jobs: Option<u32>, value: f64, unit: &'static str) -> Self {
        Self { metric: metric.into(), jobs, value, unit, target: None }
    }

    pub fn target(mut self, cmp: &'static str, bound: f64) -> Self {
        self.target = Some((cmp, bound));
        self
    }

    pub fn met(&self) -> Option<bool> {
        self.target.map(|(cmp, b)| if cmp == "<=" { self.value <= b } else { self.value >= b })
    }
}

pub fn machine() -> String {
    std::fs::read_to_string("/etc/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

pub fn load_1m() -> f64 {
    std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok())).unwrap_or(f64::NAN)
}

/// Summed stage ms and policy steps over the records.
fn stage_totals(records: &[EpisodeRecord]) -> (BTreeMap<String, f64>, f64, f64) {
    let mut ms: BTreeMap<String, f64> = STAGES.iter().map(|s| (s.to_string(), 0.0)).collect();
    for r in records {
        for (k, v) in &r.stage_wall_ms {
            *ms.entry(k.clone()).or_insert(0.0) += v;
        }
    }
    let steps: f64 = records.iter().map(|r| f64::from(r.steps)).sum();
    let wall_ms: f64 = records.iter().map(|r| r.wall_time_s * 1e3).sum();
    (ms, steps, wall_ms)
}

/// The full benchmark's wall time, only for a run of the full benchmark; its target is for
/// `FULL_RUN_JOBS` workers, the row is there at every worker count.
pub fn full_run_row(jobs: u32, episodes: usize, wall_s: f64) -> Option<Row> {
    let row = Row::new("full_run_wall_s", Some(jobs), wall_s, "s");
    (episodes == FULL_EPISODES).then(|| if jobs == FULL_RUN_JOBS { row.target("<=", FULL_RUN_TARGET_S) } else { row })
}

/// The metrics of one run at `jobs` workers.
pub fn run_rows(jobs: u32, outcome: &RunOutcome, records: &[EpisodeRecord]) -> Vec<Row> {
    let j = Some(jobs);
    let n = records.len() as f64;
    let mut rows = vec![
        Row::new("episodes", j, n, "episodes"),
        Row::new("successes", j, records.iter().filter(|r| r.success).count() as f64, "episodes"),
        Row::new("wall_s", j, outcome.wall_s, "s"),
        Row::new("episodes_per_s", j, n / outcome.wall_s, "1/s"),
        Row::new("worker_cpu_s", j, outcome.worker_cpu_s, "s"),
        // Cores the workers actually got: on a shared machine, less than --jobs.
        Row::new("cores_used", j, outcome.worker_cpu_s / outcome.wall_s, "cores"),
        Row::new("worker_restarts", j, outcome.workers.iter().map(|w| w.restarts).sum::<usize>() as f64, "restarts"),
        Row::new("peak_rss_per_worker_mb", j, outcome.workers.iter().map(|w| w.peak_rss_kb).max().unwrap_or(0) as f64 / 1024.0, "MB")
            .target("<=", RSS_TARGET_MB),
    ];
    rows.extend(full_run_row(jobs, records.len(), outcome.wall_s));
    let (ms, steps, wall_ms) = stage_totals(records);
    for s in STAGES {
        rows.push(Row::new(format!("stage_ms_per_step.{s}"), j, ms[s] / steps.max(1.0), "ms"));
    }
    for s in STAGES {
        rows.push(Row::new(format!("stage_share.{s}"), j, 100.0 * ms[s] / wall_ms.max(1e-9), "%"));
    }
    let engine: f64 = ENGINE_STAGES.iter().map(|s| ms[*s]).sum();
    rows.push(Row::new("policy_steps_per_episode", j, steps / n.max(1.0), "steps"));
    rows.push(Row::new("episode_wall_s_mean", j, wall_ms / 1e3 / n.max(1.0), "s"));
    rows.push(Row::new("overhead_over_engine", j, ms["other"] / engine.max(1e-9), "ratio").target("<=", OVERHEAD_TARGET));
    // Everything that is neither the engine nor the model: the harness's own pipeline.
    let harness: f64 = ["cloud", "reference", "kabsch", "ik", "ruckig", "other"].iter().map(|s| ms[*s]).sum();
    rows.push(Row::new("harness_over_engine", j, harness / engine.max(1e-9), "ratio"));
    // How much of the workers' time went into episodes (the rest: start-up, the protocol, idle
    // slots at the end of the run).
    let slots = outcome.workers.len().max(1) as f64;
    rows.push(Row::new("worker_busy_share", j, 100.0 * wall_ms / 1e3 / (outcome.wall_s * slots), "%"));
    rows
}

pub fn csv(rows: &[Row]) -> String {
    let mut out = CSV_COLUMNS.join(",") + "\n";
    for r in rows {
        let target = r.target.map(|(c, b)| format!("{c}{b}")).unwrap_or_default();
        let met = r.met().map(|m| m.to_string()).unwrap_or_default();
        let jobs = r.jobs.map(|j| j.to_string()).unwrap_or_default();
        let _ = writeln!(out, "{},{jobs},{:.4},{},{target},{met}", r.metric, r.value, r.unit);
    }
    out
}

fn markdown(rows: &[Row], header: &str, floor: Option<(&[FloorSample], &FloorSummary)>) -> String {
    let mut md = format!("{header}\n\n| metric | jobs | value | unit | target | met |\n|---|---|---|---|---|---|\n");
    for r in rows {
        let target = r.target.map(|(c, b)| format!("{c} {b}")).unwrap_or_default();
        let met = match r.met() {
            Some(true) => "yes",
            Some(false) => "**no**",
            None => "",
        };
        let jobs = r.jobs.map(|j| j.to_string()).unwrap_or_default();
        let _ = writeln!(md, "| {} | {jobs} | {:.3} | {} | {target} | {met} |", r.metric, r.value, r.unit);
    }
    let lines = target_lines(rows, floor.map(|(_, f)| f));
    if !lines.is_empty() {
        md += "\nTargets:\n";
        md += &(lines.join("\n") + "\n");
    }
    if let Some((samples, _)) = floor {
        md += &floor_table(samples);
    }
    md
}

/// criterion's estimates of the pure-Rust benchmarks (`cargo bench --bench pure`), when they
/// have been run: one CSV row per benchmark with the columns `bench, median_ns, median_low_ns,
/// median_high_ns, mean_ns` (95 % intervals, criterion's own numbers).
pub fn criterion_csv(root: &Path) -> Option<String> {
    let mut rows = Vec::new();
    for group in std::fs::read_dir(root).ok()?.flatten() {
        for bench in std::fs::read_dir(group.path()).ok()?.flatten() {
            let est = bench.path().join("new/estimates.json");
            let Some(v) = std::fs::read_to_string(&est).ok().and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok()) else {
                continue;
            };
            let num = |p: &str| v.pointer(p).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
            rows.push(format!(
                "{}/{},{:.0},{:.0},{:.0},{:.0}",
                group.file_name().to_string_lossy(),
                bench.file_name().to_string_lossy(),
                num("/median/point_estimate"),
                num("/median/confidence_interval/lower_bound"),
                num("/median/confidence_interval/upper_bound"),
                num("/mean/point_estimate")
            ));
        }
    }
    rows.sort();
    (!rows.is_empty()).then(|| format!("bench,median_ns,median_low_ns,median_high_ns,mean_ns\n{}\n", rows.join("\n")))
}

/// The floor's rows (docs/perf.md): per-step and per-frame costs in the episodes and on the bare
/// engine, their ratios, and episode / floor against its target.
pub fn floor_rows(f: &FloorSummary) -> Vec<Row> {
    vec![
        Row::new("floor_episodes", None, f.episodes as f64, "episodes"),
        Row::new("physics_us_per_step.episode", None, f.physics_us_harness, "us"),
        Row::new("physics_us_per_step.in_engine", None, f.physics_us_in_engine, "us"),
        Row::new("physics_us_per_step.floor", None, f.physics_us_floor, "us"),
        Row::new("physics_over_floor", None, f.physics_over_floor(), "ratio"),
        Row::new("render_ms_per_frame.episode", None, f.render_ms_harness, "ms"),
        Row::new("render_ms_per_frame.floor", None, f.render_ms_floor, "ms"),
        Row::new("render_over_floor", None, f.render_over_floor(), "ratio"),
        Row::new("episode_over_floor", None, f.episode_over_floor, "ratio").target("<=", FLOOR_TARGET),
    ]
}

/// The export's rows: clips per second against its target at `EXPORT_JOBS` workers, and the
/// workers' time per clip by stage, which the miss line reads.
pub fn export_rows(e: &ExportSpeed) -> Vec<Row> {
    let rate = Row::new("export_clips_per_s", Some(e.jobs), e.clips as f64 / e.wall_s.max(1e-9), "1/s");
    let mut rows = vec![
        Row::new("export_clips", Some(e.jobs), e.clips as f64, "clips"),
        if e.jobs == EXPORT_JOBS { rate.target(">=", EXPORT_TARGET_CLIPS_PER_S) } else { rate },
    ];
    rows.extend(e.ms_per_clip.iter().map(|(stage, ms)| Row::new(format!("export_ms_per_clip.{stage}"), Some(e.jobs), *ms, "ms")));
    rows
}

/// A fresh worker's first scene with an empty template cache and with a filled one, the latter
/// against its target.
pub fn first_scene_rows(f: &FirstScene) -> Vec<Row> {
    vec![
        Row::new("first_scene_s.cold", None, f.cold_s, "s"),
        Row::new("first_scene_s.warm", None, f.warm_s, "s").target("<=", FIRST_SCENE_TARGET_S),
    ]
}

/// The sealed plugin call's median from criterion's estimates (`criterion_csv`), as a row
/// against its target, when `cargo bench --bench plugin` has run.
pub fn plugin_row(criterion: &str) -> Option<Row> {
    let ns: f64 = criterion.lines().find_map(|l| l.strip_prefix("plugin/sealed,"))?.split(',').next()?.parse().ok()?;
    Some(Row::new("plugin_call_ms.sealed", None, ns / 1e6, "ms").target("<=", PLUGIN_CALL_TARGET_MS))
}

/// One line per floor episode, for perf.md.
fn floor_table(samples: &[FloorSample]) -> String {
    let mut md = "\nThe engine floor, per episode (trial 0, in the perf process; physics µs per step in the episode / inside its engine calls / on the bare engine, solver iterations per step in the episode / on the bare engine, render ms per frame in the episode / on the bare engine):\n\n| task | physics steps | renders | physics | solver iterations | render | episode s | floor s | episode / floor |\n|---|---|---|---|---|---|---|---|---|\n".to_string();
    for s in samples {
        let (h, f) = (&s.harness, &s.floor);
        let floor_s = f.physics_s + f.render_s;
        let (steps, frames) = (h.physics_steps.max(1) as f64, h.renders.max(1) as f64);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.1} / {:.1} / {:.1} | {:.1} / {:.1} | {:.1} / {:.1} | {:.3} | {:.3} | {:.2} |",
            s.task,
            h.physics_steps,
            h.renders,
            1e6 * h.physics_s / steps,
            1e6 * h.physics_in_engine_s / steps,
            1e6 * f.physics_s / steps,
            h.solver_iterations as f64 / steps,
            f.solver_iterations as f64 / steps,
            1e3 * h.render_s / frames,
            1e3 * f.render_s / frames,
            s.episode_s,
            floor_s,
            s.episode_s / floor_s.max(1e-12)
        );
    }
    md
}

/// The plan's tasks, in order.
fn planned(plan: &PerfPlan) -> Vec<String> {
    match &plan.cfg.run.tasks {
        Some(ids) => ids.iter().map(|t| t.as_str().to_string()).collect(),
        None => plan.tasks.ids().into_iter().map(String::from).collect(),
    }
}

/// The OSC's cost beside the joint controller's, on the floor's tasks.
fn controller_cost(plan: &PerfPlan) -> Result<Vec<ControllerCost>> {
    let ids = floor_tasks(&planned(plan));
    eprintln!("perf: the OSC against the joint controller on {}", ids.join(", "));
    measure_controller_cost(&plan.cfg, &plan.tasks, &ids).context("the controllers' cost")
}

/// The first scene of the floor's first task, on MuJoCo (whose scenes have templates); `None`
/// on SAPIEN.
fn first_scene(plan: &PerfPlan, exe: &Path, dir: &Path) -> Result<Option<FirstScene>> {
    if plan.cfg.run.backend != crate::sim::Backend::Mujoco {
        eprintln!("perf: no first-scene measurement: SAPIEN builds every scene afresh");
        return Ok(None);
    }
    let Some(task) = floor_tasks(&planned(plan)).first().and_then(|id| plan.tasks.task(id)).map(|t| t.id.clone()) else {
        return Ok(None);
    };
    eprintln!("perf: a fresh worker's first scene of {}, with an empty template cache and a filled one", task.as_str());
    measure_first_scene(plan, exe, &task, dir).map(Some).context("the first-scene measurement")
}

/// The floor episodes of the plan's tasks, and the fold's when the plan has it (its rows apart,
/// `cloth_cost.rs`; the summary is the floor tasks'); `None`, with a note, on an engine without
/// a floor.
fn engine_floor(plan: &PerfPlan) -> Result<Option<(Vec<FloorSample>, FloorSummary)>> {
    let planned = planned(plan);
    let floor_ids = floor_tasks(&planned);
    let ids = with_cloth(&floor_ids, &planned);
    eprintln!("perf: the engine floor on {}", ids.join(", "));
    match measure_floor(&plan.cfg, &plan.tasks, &ids) {
        Ok(samples) => {
            let floor_samples: Vec<FloorSample> = samples.iter().filter(|s| floor_ids.contains(&s.task)).cloned().collect();
            Ok(summarize_floor(&floor_samples).map(|s| (samples, s)))
        }
        Err(FloorError::Floor { source: source @ crate::sim::SimError::Unsupported { .. }, .. }) => {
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
    plan: &PerfPlan,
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
        let opts = RunOptions { jobs: jobs as usize, exe: exe.to_path_buf(), progress, executor: Executor::Local, worker_env: Vec::new() };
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
    let floor = engine_floor(plan)?;
    rows.extend(floor.as_ref().map(|(_, f)| floor_rows(f)).unwrap_or_default());
    let cloth = floor.as_ref().and_then(|(samples, _)| samples.iter().find(|s| s.task == CLOTH_TASK));
    rows.extend(cloth.map(cloth_rows).unwrap_or_default());
    rows.extend(controller_cost_rows(&controller_cost(plan)?));
    rows.push(Row::new("load_avg_1m_before", None, load_before, "load"));
    rows.push(Row::new("load_avg_1m_after", None, load_1m(), "load"));
    rows.push(Row::new("cores", None, super::runner::default_jobs() as f64, "cores"));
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
        "# flowbench perf, {} on {}\n\n`flowbench perf --trials {}{} --jobs {}`: the oracle on MuJoCo. Stage times are wall ms per policy step (setup amortised), summed over the run's episodes; `other` is what no named stage covers. `overhead_over_engine` = other / (scene + render + physics); `harness_over_engine` counts cloud, reference, kabsch, ik and ruckig as harness too; `worker_busy_share` is the share of the workers' wall time spent inside episodes; `cores_used` = the workers' CPU time / wall time (what the shared machine gave the run). The engine floor: a few tasks' trial 0 run again in the perf process, then the bare engine (a Python loop over `mj_step`, the observation's render pass) on the same scene for the same physics steps and renders; `episode_over_floor` = the episodes' wall time / the floor's. The fold (`cloth_*`, when the run has it): its trial 0 beside its own floor in the same way, ms and solver iterations per physics step, and its wall time (`cloth_episode_s`). The same tasks' trial 0 under the joint controller and the native OSC, in the perf process: `osc_over_joint_episode_s` = the OSC's episodes' wall time / the joint controller's. `first_scene_s` is a fresh worker's first scene (trial 0 of the floor's first task, a worker of its own) with an empty scene-template cache and with the one that run filled, medians of three. The machine's 1-minute load average was {:.1} before and {:.1} after (2 cores, shared).",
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_columns_are_stable_and_targets_judged() {
        let rows = vec![Row::new("wall_s", Some(2), 80.0, "s").target("<=", 90.0), Row::new("speedup", None, 1.5, "x").target(">=", 1.8)];
        let text = csv(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "metric,jobs,value,unit,target,met");
        assert_eq!(lines[1], "wall_s,2,80.0000,s,<=90,true");
        assert_eq!(lines[2], "speedup,,1.5000,x,>=1.8,false");
        assert!(markdown(&rows, "# t", None).contains("- **missed** `speedup`: 1.500 x against >= 1.8"));
        assert!(markdown(&rows, "# t", None).contains("- met `wall_s` (jobs 2): 80.000 s against <= 90"));
    }

    #[test]
    fn the_full_run_is_judged_only_when_it_ran_at_two_workers() {
        assert_eq!(full_run_row(2, 179, 30.0), None, "not the full benchmark: no row");
        let two = full_run_row(2, 180, 50.0).unwrap();
        assert_eq!((two.target, two.met()), (Some(("<=", 45.0)), Some(false)));
        assert_eq!(full_run_row(2, 180, 44.0).unwrap().met(), Some(true));
        let one = full_run_row(1, 180, 40.0).unwrap();
        assert_eq!((one.value, one.met()), (40.0, None));
    }

    #[test]
    fn the_plugin_call_is_read_from_criterion_when_it_ran() {
        let text = "bench,median_ns,median_low_ns,median_high_ns,mean_ns\nobserve/fps_2048,14910890,1,2,3\nplugin/in_process,400000,1,2,3\nplugin/sealed,2500000,1,2,3\n";
        let row = plugin_row(text).unwrap();
        assert_eq!((row.metric.as_str(), row.value, row.met()), ("plugin_call_ms.sealed", 2.5, Some(false)));
        assert_eq!(plugin_row("bench,median_ns\nobserve/fps_2048,1,1,1,1\n"), None);
    }

    #[test]
    fn the_export_is_judged_at_two_workers_only() {
        let speed = |jobs| ExportSpeed { jobs, clips: 72, wall_s: 12.0, ms_per_clip: vec![("scene", 120.0), ("scan", 180.0)] };
        let rows = export_rows(&speed(2));
        let rate = rows.iter().find(|r| r.metric == "export_clips_per_s").unwrap();
        assert_eq!((rate.value, rate.met()), (6.0, Some(false)));
        assert_eq!(rows.iter().filter(|r| r.metric.starts_with("export_ms_per_clip.")).count(), 2);
        assert!(export_rows(&speed(1)).iter().all(|r| r.target.is_none()));
    }

    #[test]
    fn the_floor_rows_carry_the_ratios_and_one_target() {
        let f = FloorSummary {
            episodes: 3,
            physics_us_harness: 114.0,
            physics_us_in_engine: 100.0,
            physics_us_floor: 80.0,
            render_ms_harness: 40.0,
            render_ms_floor: 32.0,
            episode_over_floor: 1.4,
            gap_ms: Vec::new(),
        };
        let rows = floor_rows(&f);
        let get = |m: &str| rows.iter().find(|r| r.metric == m).unwrap();
        assert!((get("physics_over_floor").value - 1.425).abs() < 1e-12);
        assert_eq!(get("physics_us_per_step.in_engine").value, 100.0);
        assert!((get("render_over_floor").value - 1.25).abs() < 1e-12);
        assert_eq!(get("episode_over_floor").met(), Some(true));
        assert_eq!(rows.iter().filter(|r| r.target.is_some()).count(), 1);
    }
}

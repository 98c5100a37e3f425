//! `flowbench perf`: the speed and memory benchmark. Runs the oracle benchmark at each worker
//! count, reads the per-stage timings the episodes recorded, and writes
//! `results/perf/<YYYY-MM-DD>-<machine>/perf.csv` (stable columns: metric, jobs, value, unit,
//! target, met) and `perf.md`, with the runs themselves under `runs/jobs<N>/`, and criterion's
//! estimates of the pure-Rust benchmarks in `criterion.csv` when they have been run.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::plan::RunPlan;
use super::progress::ProgressMode;
use super::runner::{run, Executor, RunOptions, RunOutcome};
use super::stages::{ENGINE_STAGES, STAGES};
use crate::config::Config;
use crate::results::provenance::{unix_now, utc_timestamp};
use crate::results::record::EpisodeRecord;
use crate::results::store::read_episodes;
use crate::spec::Tasks;

/// The targets of issue 5 (docs/perf.md).
pub const FULL_RUN_TARGET_S: f64 = 90.0;
pub const OVERHEAD_TARGET: f64 = 0.15;
pub const SPEEDUP_TARGET: f64 = 1.8;
pub const RSS_TARGET_MB: f64 = 600.0;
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
    fn new(metric: impl Into<String>, jobs: Option<u32>, value: f64, unit: &'static str) -> Self {
        Self { metric: metric.into(), jobs, value, unit, target: None }
    }

    fn target(mut self, cmp: &'static str, bound: f64) -> Self {
        self.target = Some((cmp, bound));
        self
    }

    pub fn met(&self) -> Option<bool> {
        self.target.map(|(cmp, b)| if cmp == "<=" { self.value <= b } else { self.value >= b })
    }
}

fn machine() -> String {
    std::fs::read_to_string("/etc/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

fn load_1m() -> f64 {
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
    if records.len() == FULL_EPISODES {
        rows.push(Row::new("full_run_wall_s", j, outcome.wall_s, "s").target("<=", FULL_RUN_TARGET_S));
    }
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

/// The stage that takes the largest share of the run's episode time.
fn dominant(rows: &[Row], jobs: u32) -> Option<(String, f64)> {
    rows.iter()
        .filter(|r| r.jobs == Some(jobs) && r.metric.starts_with("stage_share."))
        .max_by(|a, b| a.value.total_cmp(&b.value))
        .map(|r| (r.metric.trim_start_matches("stage_share.").to_string(), r.value))
}

fn markdown(rows: &[Row], header: &str) -> String {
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
    let missed: Vec<&Row> = rows.iter().filter(|r| r.met() == Some(false)).collect();
    if !missed.is_empty() {
        md += "\nMissed targets:\n";
        for r in missed {
            let value = |metric: &str, jobs: Option<u32>| rows.iter().find(|x| x.metric == metric && x.jobs == jobs).map(|x| x.value);
            // The run the note speaks of: the metric's own, or for the speed-up the larger one.
            let j = r.jobs.or_else(|| rows.iter().filter_map(|x| x.jobs).max());
            let why = if r.metric.starts_with("peak_rss") {
                "; memory is not a stage: it is the worker's embedded interpreter with mujoco, robosuite and Pinocchio, one compiled scene (the Panda's 330k-vertex visual meshes) and their GPU copy (docs/perf.md)".to_string()
            } else {
                let stage = j
                    .and_then(|j| dominant(rows, j))
                    .map(|(s, p)| format!("; the dominant stage is `{s}` ({p:.0}% of episode time)"))
                    .unwrap_or_default();
                let cores = match (value("cores_used", j), value("cores", None)) {
                    (Some(u), Some(c)) => format!("; the workers got {u:.2} of the machine's {c:.0} cores (CPU time / wall time)"),
                    _ => String::new(),
                };
                stage + &cores
            };
            let _ = writeln!(
                md,
                "- `{}`{}: {:.3} {} against {}{}",
                r.metric,
                r.jobs.map(|j| format!(" (jobs {j})")).unwrap_or_default(),
                r.value,
                r.unit,
                r.target.map(|(c, b)| format!("{c} {b}")).unwrap_or_default(),
                why
            );
        }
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

/// Runs the benchmark and writes its folder; returns the folder. `summarize` writes each run's
/// summary files once it has run (the CLI's `report::run_summary`, as after `flowbench run`).
pub fn perf(
    plan: &PerfPlan,
    exe: &Path,
    progress: ProgressMode,
    mut summarize: impl FnMut(&RunPlan, &RunOutcome) -> Result<()>,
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
        let outcome = run(&run_plan, &RunOptions { jobs: jobs as usize, exe: exe.to_path_buf(), progress, executor: Executor::Local })
            .with_context(|| format!("the perf run at --jobs {jobs}, {}", dir.display()))?;
        summarize(&run_plan, &outcome).with_context(|| format!("the perf run at --jobs {jobs}, {}", dir.display()))?;
        let records = read_episodes(&dir.join("episodes.jsonl"))?;
        eprintln!("perf: --jobs {jobs}: {} in {:.1} s", crate::spec::words::count(records.len() as u64, "episode"), outcome.wall_s);
        speed.push((jobs, records.len() as f64 / outcome.wall_s));
        rows.extend(run_rows(jobs, &outcome, &records));
    }
    if let [(j1, a), (j2, b), ..] = speed[..] {
        rows.push(Row::new(format!("speedup_jobs{j2}_over_jobs{j1}"), None, b / a, "x").target(">=", SPEEDUP_TARGET));
    }
    rows.push(Row::new("load_avg_1m_before", None, load_before, "load"));
    rows.push(Row::new("load_avg_1m_after", None, load_1m(), "load"));
    rows.push(Row::new("cores", None, super::runner::default_jobs() as f64, "cores"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    // The criterion benchmarks, if `cargo bench --bench pure --bench plugin` has run (`make perf`
    // runs it first): the pure-Rust parts and a plugin call, sealed and in process.
    if let Some(text) = criterion_csv(&crate::sim::python::project_root().join("target/criterion")) {
        std::fs::write(out.join("criterion.csv"), text).with_context(|| format!("writing {}", out.join("criterion.csv").display()))?;
    }
    std::fs::write(out.join("perf.csv"), csv(&rows)).with_context(|| format!("writing {}", out.join("perf.csv").display()))?;
    let header = format!(
        "# flowbench perf, {} on {}\n\n`flowbench perf --trials {}{} --jobs {}`: the oracle on MuJoCo. Stage times are wall ms per policy step (setup amortised), summed over the run's episodes; `other` is what no named stage covers. `overhead_over_engine` = other / (scene + render + physics); `harness_over_engine` counts cloud, reference, kabsch, ik and ruckig as harness too; `worker_busy_share` is the share of the workers' wall time spent inside episodes; `cores_used` = the workers' CPU time / wall time (what the shared machine gave the run). The machine's 1-minute load average was {:.1} before and {:.1} after (2 cores, shared).",
        utc_timestamp(started),
        machine(),
        cfg.run.trials,
        cfg.run.tasks.as_ref().map(|t| format!(" --tasks {}", t.join(","))).unwrap_or_default(),
        plan.jobs.iter().map(|j| j.to_string()).collect::<Vec<_>>().join(","),
        load_before,
        load_1m()
    );
    std::fs::write(out.join("perf.md"), markdown(&rows, &header)).with_context(|| format!("writing {}", out.join("perf.md").display()))?;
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
        assert!(markdown(&rows, "# t").contains("`speedup`: 1.500 x against >= 1.8"));
    }
}

//! The driver: every (task, trial) of a run not yet recorded, spread over N worker processes
//! (`run::supervisor`), with results stored as each episode ends, in completion order. The
//! driver itself never imports Python: each worker holds its own interpreter, engine and model.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::PathBuf;
use std::sync::mpsc::channel;
use std::sync::Mutex;
use std::time::Instant;

use super::episode::{blank_record, EpisodeSpec};
use super::progress::{Progress, ProgressMode};
use super::protocol::Job;
use super::record::EpisodeRecord;
use super::store::{Provenance, RunSummary, Store, StoreError};
use super::supervisor::{supervise, Event, JobSource, WorkerContext, WorkerStats};
use crate::spec::config::{Config, ExecutorKind, Isolation, RunConfig};
use crate::spec::load::{config_hash, Tasks};
use crate::spec::seed::trial_seed;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("unknown task `{0}`; `flowbench list` shows the task ids")]
    UnknownTask(String),
    #[error("unknown backend `{name}` (available: {available})")]
    UnknownBackend { name: String, available: String },
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("{0}")]
    Worker(String),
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
}

impl RunPlan {
    /// Checks the task ids and the backend before anything runs.
    pub fn new(cfg: Config, resolved: serde_json::Value, tasks: Tasks, out: PathBuf, resume: bool) -> Result<Self, RunError> {
        if !crate::sim::BACKENDS.contains(&cfg.run.backend.as_str()) {
            return Err(RunError::UnknownBackend { name: cfg.run.backend.clone(), available: crate::sim::BACKENDS.join(", ") });
        }
        let all: Vec<String> = tasks.ids().into_iter().map(String::from).collect();
        let task_ids = match &cfg.run.tasks {
            None => all,
            Some(ids) => {
                for id in ids {
                    if !all.contains(id) {
                        return Err(RunError::UnknownTask(id.clone()));
                    }
                }
                ids.clone()
            }
        };
        Ok(Self { cfg, resolved, tasks, task_ids, out, resume })
    }

    /// Every (task, trial) of the plan, in plan order.
    /// Every (task, trial) to run: the backend's n/a tasks are never run.
    pub fn jobs(&self) -> Vec<Job> {
        let na: Vec<String> = unsupported_tasks(&self.tasks, &self.task_ids, &self.cfg).into_iter().map(|(t, _)| t).collect();
        self.task_ids
            .iter()
            .filter(|t| !na.contains(t))
            .flat_map(|t| (0..self.cfg.run.trials).map(move |trial| Job { task: t.clone(), trial }))
            .collect()
    }

    /// The record of `job` before it runs (see `blank_record`).
    fn blank(&self, job: &Job, model: &str) -> EpisodeRecord {
        blank_episode(&self.cfg, &self.tasks, job, model)
    }
}

/// The record of `job` before it runs (see `blank_record`): what a supervisor records for an
/// episode its worker could not finish. The job's task must be one of `tasks`.
pub fn blank_episode(cfg: &Config, tasks: &Tasks, job: &Job, model: &str) -> EpisodeRecord {
    let spec = EpisodeSpec::of(cfg, tasks, &job.task, job.trial).expect("jobs come from the plan's validated tasks");
    blank_record(&spec, model.to_string())
}

/// Where the episodes run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Executor {
    /// `--jobs` worker processes on this machine.
    Local,
    /// One task per episode on a Ray cluster (`run::ray`); `None`: `RAY_ADDRESS`, else the
    /// cluster started on this machine.
    Ray { address: Option<String> },
}

impl Executor {
    /// The executor `run.executor` and `run.ray_address` name.
    pub fn of(run: &RunConfig) -> Self {
        match run.executor {
            ExecutorKind::Local => Executor::Local,
            ExecutorKind::Ray => Executor::Ray { address: run.ray_address.clone() },
        }
    }
}

/// How a run is carried out; none of it changes the results.
pub struct RunOptions {
    /// Worker processes (at least 1) for the local executor.
    pub jobs: usize,
    /// The flowbench executable the workers run (`flowbench worker`).
    pub exe: PathBuf,
    pub progress: ProgressMode,
    pub executor: Executor,
}

/// What a run did, besides its results files.
pub struct RunOutcome {
    pub summary: RunSummary,
    pub table: String,
    /// Episodes run now, and episodes found already recorded (a resumed run).
    pub ran: usize,
    pub skipped: usize,
    pub wall_s: f64,
    /// CPU time (user + system) the run's worker processes used, seconds.
    pub worker_cpu_s: f64,
    /// One per worker slot used.
    pub workers: Vec<WorkerStats>,
}

/// CPU seconds (user + system) of this process's waited-for children so far.
fn children_cpu_s() -> f64 {
    // SAFETY: getrusage fills the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) } != 0 {
        return 0.0;
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(u.ru_utime) + secs(u.ru_stime)
}

/// The number of cores, the default for `--jobs`.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

fn git_sha() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .current_dir(crate::sim::python::project_root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// Seconds since the Unix epoch as an ISO-8601 UTC timestamp.
pub fn utc_timestamp(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let (h, m, s) = ((secs % 86_400) / 3600, (secs % 3600) / 60, secs % 60);
    // Civil-from-days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let mo = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(mo <= 2);
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{m:02}:{s:02}Z")
}

fn episode_line(done: usize, total: usize, r: &EpisodeRecord, rate: f64) -> String {
    let outcome = if r.success { "success".to_string() } else { r.failure.map(|f| f.as_str().to_string()).unwrap_or_default() };
    let mut line = format!(
        "[{done:>3}/{total}] {} #{}: {outcome} (measure {:.3} {}, {} steps, {:.1} s) — running success {:.0}%",
        r.task,
        r.trial,
        r.measure.unwrap_or(f64::NAN),
        r.measure_unit,
        r.steps,
        r.wall_time_s,
        100.0 * rate
    );
    if let (false, Some(m)) = (r.success, &r.message) {
        if matches!(r.failure, Some(crate::judge::failure::FailureLabel::SimCrash | crate::judge::failure::FailureLabel::TimeoutWall)) {
            line += &format!(": {m}");
        }
    }
    line
}

/// Runs every episode of the plan not yet recorded, on `opts.jobs` workers or as tasks on a Ray
/// cluster (`opts.executor`), and writes the results. A worker that cannot start (a model that does not load) stops the run with its
/// error; what was recorded stays, and `--resume` continues it.
pub fn run(plan: &RunPlan, opts: &RunOptions) -> Result<RunOutcome, RunError> {
    let cfg = &plan.cfg;
    let wall = Instant::now();
    let cpu_before = children_cpu_s();
    let started = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (mut store, finished) =
        if plan.resume { Store::resume(&plan.out)? } else { (Store::create(&plan.out, &plan.resolved)?, BTreeSet::new()) };
    let all = plan.jobs();
    let total = all.len();
    let pending: VecDeque<Job> = all.into_iter().filter(|j| !finished.contains(&(j.task.clone(), j.trial))).collect();
    let mut recorded = finished;
    let skipped = total - pending.len();
    let ran = pending.len();
    let progress = Progress::new(opts.progress, skipped, total);
    let na_tasks = unsupported_tasks(&plan.tasks, &plan.task_ids, cfg);
    for (id, what) in &na_tasks {
        progress.println(&format!("[n/a] {id}: the {} backend cannot model {what}; not run, not counted", cfg.run.backend));
    }
    if skipped > 0 {
        progress.println(&format!("resuming {}: {skipped} of {total} episodes already recorded", plan.out.display()));
    }
    let videos = cfg.run.videos != crate::spec::config::VideoSelect::None;
    let ctx = WorkerContext::new(
        opts.exe.clone(),
        plan.resolved.clone(),
        Some(plan.out.clone()),
        cfg.run.wall_timeout_s,
        videos,
        progress.clone(),
    );
    let slots = opts.jobs.max(1).min(pending.len().max(1));
    let queue = Mutex::new(pending);
    let (tx, rx) = channel();
    let blank = |job: &Job, model: &str| plan.blank(job, model);
    let mut model = None;
    let mut packages = BTreeMap::new();
    let mut fatal = None;
    let mut store_error = None;
    let (mut done, mut successes) = (skipped, 0usize);
    let workers = std::thread::scope(|scope| {
        let handles: Vec<_> = match &opts.executor {
            Executor::Local => (0..slots)
                .map(|slot| {
                    let (ctx, queue, tx, blank) = (&ctx, &queue, tx.clone(), &blank);
                    scope.spawn(move || supervise(slot, ctx, queue, &tx, blank))
                })
                .collect(),
            Executor::Ray { address } => {
                let (ctx, queue, tx) = (&ctx, &queue, tx.clone());
                vec![scope.spawn(move || super::ray::drive(ctx, address.as_deref(), queue, &tx))]
            }
        };
        drop(tx);
        for event in rx {
            match event {
                Event::Ready { model: m, packages: p } => {
                    model.get_or_insert(m);
                    if packages.is_empty() {
                        packages = p;
                    }
                }
                Event::Finished { record, flows, .. } => {
                    // Exactly once: a Ray task retried after its worker was lost may come back
                    // after its first run did.
                    if !recorded.insert((record.task.clone(), record.trial)) {
                        continue;
                    }
                    // Flows first: an episode in episodes.jsonl has all its flows.
                    if let Err(e) = store.append_flows(&flows).and_then(|_| store.append(&record)) {
                        // Stop listening as well: the Ray driver already holds every job, and only
                        // a closed channel makes it (and the local supervisors) stop.
                        queue.stop();
                        store_error.get_or_insert(e);
                        break;
                    }
                    done += 1;
                    successes += usize::from(record.success);
                    let rate = successes as f64 / (done - skipped) as f64;
                    progress.episode(&episode_line(done, total, &record, rate), record.success, rate);
                }
                Event::Fatal(e) => {
                    fatal.get_or_insert(e);
                }
            }
        }
        handles.into_iter().map(|h| h.join().expect("a supervisor thread panicked")).collect::<Vec<_>>()
    });
    progress.finish();
    let worker_cpu_s = children_cpu_s() - cpu_before;
    if let Some(e) = store_error {
        return Err(e.into());
    }
    if let Some(e) = fatal {
        return Err(RunError::Worker(e));
    }
    let model = model.unwrap_or_else(|| cfg.run.model.label());
    let host = std::fs::read_to_string("/etc/hostname").map(|s| s.trim().to_string()).unwrap_or_else(|_| "unknown".into());
    let provenance = Provenance {
        flowbench_version: env!("CARGO_PKG_VERSION").to_string(),
        git_sha: git_sha(),
        backend: cfg.run.backend.clone(),
        model: model.clone(),
        base_seed: cfg.run.seed,
        trials: cfg.run.trials,
        config_hash: config_hash(&plan.resolved),
        packages,
        host,
        started_at: utc_timestamp(started),
        model_in_process: cfg.flow.isolation == Isolation::InProcess && cfg.run.model.has_python(),
    };
    let title = format!(
        "flowbench: {model} on {} ({} controller), {} trials per task",
        cfg.run.backend,
        cfg.control.controller.as_str(),
        cfg.run.trials
    );
    let na: Vec<String> = na_tasks.into_iter().map(|(t, _)| t).collect();
    let (summary, table) = store.finish(provenance, &na, &title)?;
    Ok(RunOutcome { summary, table, ran, skipped, wall_s: wall.elapsed().as_secs_f64(), worker_cpu_s, workers })
}

/// The tasks whose scene the backend cannot model, with what it lacks: they are `n/a`. Every
/// trial of a task builds the same kinds of thing, so trial 0's scene decides.
pub fn unsupported_tasks(tasks: &Tasks, ids: &[String], cfg: &Config) -> Vec<(String, &'static str)> {
    let mut out = Vec::new();
    for id in ids {
        let Some(task) = tasks.task(id) else { continue };
        let (Some(object), Some(scene)) = (tasks.object(&task.object), tasks.scene(&task.scene)) else { continue };
        let trial = crate::scene::build_trial(task, object, scene, &cfg.camera, trial_seed(cfg.run.seed, id, 0));
        if let Some(what) = crate::sim::unsupported(&cfg.run.backend, &trial.desc) {
            out.push((id.clone(), what));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::utc_timestamp;

    #[test]
    fn timestamps_are_iso_utc() {
        assert_eq!(utc_timestamp(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_timestamp(1_781_251_200), "2026-06-12T08:00:00Z");
    }
}

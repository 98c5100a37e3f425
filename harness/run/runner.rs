//! The driver: every (task, trial) of a run not yet recorded, spread over N worker processes
//! (`run::supervisor`) or Ray tasks (`run::ray`), with results stored as each episode ends, in
//! completion order. The driver itself never imports Python: each worker holds its own
//! interpreter, engine and model. The summary files are `report`'s: the CLI writes them from
//! the [`RunOutcome`] (`report::run_summary`).

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::mpsc::channel;
use std::sync::Mutex;
use std::time::Instant;

use super::jobs::{blank_record, RunPlan};
use super::progress::{Progress, ProgressMode};
use super::protocol::Job;
use super::supervisor::{supervise, Event, JobSource, WorkerContext, WorkerError, WorkerStats};
use crate::child::children_cpu_s;
use crate::config::config_hash;
use crate::config::run::{ExecutorKind, RunConfig};
use crate::episode::unsupported::unsupported_tasks;
use crate::flow::config::Isolation;
use crate::results::memory::MemorySample;
use crate::results::provenance::{cpu_name, host_name, tasks_sha256, unix_now, utc_timestamp, Checkout, Provenance};
use crate::results::record::EpisodeRecord;
use crate::results::store::{recorded_provenance, Store, StoreError};
use crate::sim::mujoco::TemplatePrepass;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Worker(#[from] WorkerError),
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
    /// Environment variables the local executor's workers get besides the driver's (`flowbench
    /// perf` points their scene-template cache at a folder of its own).
    pub worker_env: Vec<(String, PathBuf)>,
    /// Whether a MuJoCo run on this machine compiles its missing scene templates before the
    /// workers start (`run::prepass`); off only to measure a worker's own first compile.
    pub template_prepass: bool,
}

/// What a run did, besides its episodes: what its summary needs, and how it went.
pub struct RunOutcome {
    pub provenance: Provenance,
    /// The tasks the backend cannot model (`n/a`): not run, never counted.
    pub na_tasks: Vec<String>,
    /// Episodes run now, and episodes found already recorded (a resumed run).
    pub ran: usize,
    pub skipped: usize,
    pub wall_s: f64,
    /// CPU time (user + system) the run's worker processes used, seconds.
    pub worker_cpu_s: f64,
    /// One per worker slot used.
    pub workers: Vec<WorkerStats>,
    /// Each episode run now, in the order they ended, with its worker's memory after it.
    pub memory: Vec<MemorySample>,
    /// The scene-template pre-pass, if the run had one (`run::prepass`).
    pub prepass: Option<TemplatePrepass>,
}

/// The number of cores, the default for `--jobs`.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

fn episode_line(done: usize, total: usize, r: &EpisodeRecord, rate: f64) -> String {
    let mut line = format!(
        "[{done:>3}/{total}] {} #{}: {} (measure {:.3} {}, {}, {:.1} s) — running success {:.0}%",
        r.task,
        r.trial,
        r.outcome_word(),
        r.measure.unwrap_or(f64::NAN),
        r.measure_unit,
        crate::spec::words::count(r.steps as u64, "step"),
        r.wall_time_s,
        100.0 * rate
    );
    if let (false, Some(m)) = (r.success, &r.message) {
        // The harness's own faults say what happened right away.
        use crate::judge::failure::FailureLabel::{GraspDisturbed, HarnessError, SimCrash, TimeoutWall};
        if matches!(r.failure, Some(SimCrash | HarnessError | TimeoutWall | GraspDisturbed)) {
            line += &format!(": {m}");
        }
    }
    line
}

/// Runs every episode of the plan not yet recorded, on `opts.jobs` workers or as tasks on a Ray
/// cluster (`opts.executor`), and stores each as it ends. A worker that cannot start (a model
/// that does not load) stops the run with its error; what was recorded stays, and `--resume`
/// continues it.
pub fn run(plan: &RunPlan, opts: &RunOptions) -> Result<RunOutcome, RunError> {
    let cfg = &plan.cfg;
    let wall = Instant::now();
    let started = unix_now();
    // The code as it is when the run starts.
    let checkout = Checkout::of_project();
    let (store, finished, rerun) = if plan.resume {
        let r = Store::resume(&plan.out, plan.rerun)?;
        (r.store, r.finished, r.rerun)
    } else {
        (Store::create(&plan.out, &plan.resolved)?, BTreeSet::new(), 0)
    };
    if plan.top_up {
        store.rewrite_config(&plan.resolved)?;
    }
    let all = plan.jobs();
    let total = all.len();
    let pending: VecDeque<Job> = all.into_iter().filter(|j| !finished.contains(&(j.task.clone(), j.trial))).collect();
    let (skipped, ran) = (total - pending.len(), pending.len());
    let progress = Progress::new(opts.progress, skipped, total);
    let na_tasks = unsupported_tasks(&plan.tasks, &plan.task_ids, cfg);
    for (id, what) in &na_tasks {
        progress.println(&format!("[n/a] {id}: the {} backend cannot model {what}; not run, not counted", cfg.run.backend));
    }
    if let Some(label) = plan.rerun {
        progress.println(&format!("rerunning {} recorded as {}", crate::spec::words::count(rerun as u64, "episode"), label.as_str()));
    }
    if skipped > 0 {
        progress.println(&format!("resuming {}: {skipped} of {total} episodes already recorded", plan.out.display()));
    }
    let prepass = super::prepass::template_prepass(plan, opts, &pending, &progress);
    // The workers' CPU alone: the pre-pass's child has been waited for by now.
    let cpu_before = children_cpu_s();
    let mut tally =
        Tally { store, recorded: finished, model: None, packages: BTreeMap::new(), fatal: None, store_error: None, memory: Vec::new() };
    let mut counter = Counter { done: skipped, skipped, total, successes: 0, progress: &progress };
    let workers = execute(plan, opts, &progress, pending, |event, queue| tally.take(event, queue, &mut counter));
    progress.finish();
    let worker_cpu_s = children_cpu_s() - cpu_before;
    if let Some(e) = tally.store_error {
        return Err(e.into());
    }
    if let Some(e) = tally.fatal {
        // A start that failed before any episode leaves no half-made run folder behind.
        if !plan.resume && tally.recorded.is_empty() {
            tally.store.discard();
        }
        return Err(e.into());
    }
    // A resume with nothing left to run starts no worker: keep what the run recorded.
    let (model, packages) = match (tally.model, plan.resume.then(|| recorded_provenance(&plan.out)).flatten()) {
        (Some(model), _) => (model, tally.packages),
        (None, Some(recorded)) => (recorded.model, recorded.packages),
        (None, None) => (cfg.run.model.label(), tally.packages),
    };
    let provenance = provenance(plan, checkout, started, model, packages);
    let na_tasks = na_tasks.into_iter().map(|(t, _)| t).collect();
    let memory = tally.memory;
    let wall_s = wall.elapsed().as_secs_f64();
    Ok(RunOutcome { provenance, na_tasks, ran, skipped, wall_s, worker_cpu_s, workers, memory, prepass })
}

/// Starts the executor on the `pending` jobs and hands each of its events to `on_event` until
/// the executor is done or `on_event` breaks; returns the stats of each worker slot.
fn execute(
    plan: &RunPlan,
    opts: &RunOptions,
    progress: &Progress,
    pending: VecDeque<Job>,
    mut on_event: impl FnMut(Event, &Mutex<VecDeque<Job>>) -> ControlFlow<()>,
) -> Vec<WorkerStats> {
    let cfg = &plan.cfg;
    let videos = cfg.run.videos != crate::config::run::VideoSelect::None;
    let ctx = WorkerContext::new(
        opts.exe.clone(),
        plan.resolved.clone(),
        Some(plan.out.clone()),
        cfg.run.wall_timeout_s,
        videos,
        progress.clone(),
    )
    .with_memory_ceiling(cfg.run.max_worker_rss_mb)
    .with_sealed_python(cfg.flow.sealed_python.clone())
    .with_env(opts.worker_env.clone());
    let slots = opts.jobs.max(1).min(pending.len().max(1));
    let queue = Mutex::new(pending);
    let (tx, rx) = channel();
    let blank_record = |job: &Job, model: &str| blank_record(cfg, &plan.tasks, job, model);
    std::thread::scope(|scope| {
        let handles: Vec<_> = match &opts.executor {
            Executor::Local => (0..slots)
                .map(|slot| {
                    let (ctx, queue, tx, blank_record) = (&ctx, &queue, tx.clone(), &blank_record);
                    scope.spawn(move || supervise(slot, ctx, queue, &tx, blank_record))
                })
                .collect(),
            Executor::Ray { address } => {
                let (ctx, queue, tx) = (&ctx, &queue, tx.clone());
                vec![scope.spawn(move || super::ray::run_jobs(ctx, address.as_deref(), queue, &tx))]
            }
        };
        drop(tx);
        for event in rx {
            if on_event(event, &queue).is_break() {
                break;
            }
        }
        handles.into_iter().map(|h| h.join().expect("a supervisor thread panicked")).collect()
    })
}

/// What the driver gathers from the executor's events: the episodes into the store, and the
/// model and package versions the first ready worker reports.
struct Tally {
    store: Store,
    /// Every (task, trial) in the store.
    recorded: BTreeSet<(String, u32)>,
    model: Option<String>,
    packages: BTreeMap<String, String>,
    fatal: Option<WorkerError>,
    store_error: Option<StoreError>,
    memory: Vec<MemorySample>,
}

/// The progress of a run: episodes done (the resumed ones included) and their success rate.
struct Counter<'a> {
    done: usize,
    skipped: usize,
    total: usize,
    successes: usize,
    progress: &'a Progress,
}

impl Tally {
    fn take(&mut self, event: Event, queue: &Mutex<VecDeque<Job>>, counter: &mut Counter<'_>) -> ControlFlow<()> {
        match event {
            Event::Ready { model, packages } => {
                self.model.get_or_insert(model);
                if self.packages.is_empty() {
                    self.packages = packages;
                }
            }
            Event::Finished { slot, record, flows, memory, .. } => {
                // Exactly once: a Ray task retried after its worker was lost may come back
                // after its first run did.
                if !self.recorded.insert((record.task.clone(), record.trial)) {
                    return ControlFlow::Continue(());
                }
                // Flows first: an episode in episodes.jsonl has all its flows.
                if let Err(e) = self.store.append_flows(&flows).and_then(|_| self.store.append(&record)) {
                    // Stop listening as well: the Ray driver already holds every job, and only
                    // a closed channel makes it (and the local supervisors) stop.
                    queue.stop();
                    self.store_error.get_or_insert(e);
                    return ControlFlow::Break(());
                }
                counter.count(&record);
                self.memory.push(MemorySample { slot, task: record.task.clone(), trial: record.trial, memory });
            }
            Event::Fatal(e) => {
                self.fatal.get_or_insert(e);
            }
        }
        ControlFlow::Continue(())
    }
}

impl Counter<'_> {
    fn count(&mut self, record: &EpisodeRecord) {
        self.done += 1;
        self.successes += usize::from(record.success);
        let rate = self.successes as f64 / (self.done - self.skipped) as f64;
        self.progress.episode(&episode_line(self.done, self.total, record, rate), record.success, rate);
    }
}

/// Where and how the run was made: `checkout` as it was at the start (`started`, Unix seconds),
/// `model` and `packages` as the first ready worker named them.
fn provenance(plan: &RunPlan, checkout: Checkout, started: u64, model: String, packages: BTreeMap<String, String>) -> Provenance {
    let cfg = &plan.cfg;
    Provenance {
        flowbench_version: env!("CARGO_PKG_VERSION").to_string(),
        git_sha: checkout.sha,
        git_dirty: checkout.dirty,
        backend: cfg.run.backend.to_string(),
        model,
        privileged: cfg.run.model.privileged(),
        base_seed: cfg.run.seed,
        trials: cfg.run.trials,
        config_hash: config_hash(&plan.resolved),
        tasks_sha256: cfg.task_definitions.as_ref().map(tasks_sha256).unwrap_or_default(),
        packages,
        host: host_name(),
        started_at: utc_timestamp(started),
        model_in_process: cfg.flow.isolation == Isolation::InProcess && cfg.run.model.has_python(),
        cpu: cpu_name(),
    }
}

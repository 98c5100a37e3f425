//! A worker's supervisor (one thread per worker slot): starts `flowbench worker`, hands it one
//! job at a time, and turns what can go wrong with the process into labelled episodes. The
//! process dying mid-episode (a segfault, an abort, an exit) is `sim_crash`; no answer within
//! the wall timeout is `timeout_wall` (the worker is killed). Either way the worker is restarted
//! and the run goes on.

use std::collections::{BTreeMap, VecDeque};
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use super::progress::Progress;
use super::protocol::{line, Hello, Job, Reply};
use crate::child::{describe_exit, die_with_spawner, relay_stderr, StderrTail};
use crate::judge::failure::FailureLabel;
use crate::results::memory::Memory;
use crate::results::record::{EpisodeRecord, StepFlow};
use crate::sim::mujoco::SceneCounts;

/// What every worker of a run shares.
pub struct WorkerContext {
    /// The flowbench executable (the driver's own).
    pub exe: PathBuf,
    /// The resolved config, sent to each worker as it starts.
    pub config: serde_json::Value,
    /// The run directory (for the workers' videos).
    pub run_dir: Option<PathBuf>,
    /// How long a worker may take to load its model and kinematics.
    pub startup_timeout: Duration,
    /// How long one episode may go without an answer before its worker is killed.
    pub job_timeout: Duration,
    /// `run.wall_timeout_s`, for the message.
    pub wall_timeout_s: f64,
    /// `run.max_worker_rss_mb` in kB: a worker resident over it after an episode is replaced.
    pub max_rss_kb: Option<u64>,
    /// `flow.sealed_python`, sent in the hello beside `config`, which lacks it.
    pub sealed_python: Option<PathBuf>,
    /// Environment variables each worker gets besides the driver's.
    pub env: Vec<(String, PathBuf)>,
    pub progress: Progress,
}

impl WorkerContext {
    /// The context of a run's workers, from its resolved config, its directory (where the
    /// workers write videos), `run.wall_timeout_s` and whether `run.videos` films episodes.
    pub fn new(
        exe: PathBuf,
        config: serde_json::Value,
        run_dir: Option<PathBuf>,
        wall_timeout_s: f64,
        videos: bool,
        progress: Progress,
    ) -> Self {
        Self {
            exe,
            config,
            run_dir,
            startup_timeout: Duration::from_secs_f64(wall_timeout_s.max(120.0)),
            job_timeout: Self::job_timeout_for(wall_timeout_s, videos),
            wall_timeout_s,
            max_rss_kb: None,
            sealed_python: None,
            env: Vec::new(),
            progress,
        }
    }

    /// Sealed plugins run `python` (`flow.sealed_python`) instead of flowbench's venv's.
    pub fn with_sealed_python(mut self, python: Option<PathBuf>) -> Self {
        self.sealed_python = python;
        self
    }

    /// Gives each worker these environment variables besides the driver's.
    pub fn with_env(mut self, env: Vec<(String, PathBuf)>) -> Self {
        self.env = env;
        self
    }

    /// The first line to each worker.
    pub fn hello(&self) -> Hello {
        Hello { config: self.config.clone(), run_dir: self.run_dir.clone(), sealed_python: self.sealed_python.clone() }
    }

    /// Replaces a worker resident over `mb` MB after an episode (`run.max_worker_rss_mb`).
    pub fn with_memory_ceiling(mut self, mb: Option<u64>) -> Self {
        self.max_rss_kb = mb.map(|mb| mb * 1024);
        self
    }

    fn over_memory_ceiling(&self, memory: &Memory) -> bool {
        self.max_rss_kb.is_some_and(|limit| memory.rss_kb > limit)
    }

    /// The supervisor's deadline for an episode: the episode's own limit, plus a margin for the
    /// step in progress when it runs out (the episode checks between policy steps). A job with a
    /// video may run its episode twice (`run.videos: failures`), each under the episode's limit.
    pub fn job_timeout_for(wall_timeout_s: f64, videos: bool) -> Duration {
        let one = wall_timeout_s + (0.5 * wall_timeout_s).min(10.0);
        Duration::from_secs_f64(if videos { 2.0 * one } else { one })
    }
}

/// Why the workers cannot run the episodes (a worker that does not start, a Ray driver that
/// fails): the run stops with it (`Event::Fatal`).
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    #[error("cannot start a worker ({}): {error}", exe.display())]
    Spawn { exe: PathBuf, error: std::io::Error },
    /// `exit`: how the process ended (`describe_exit`); `stderr`: its last lines.
    #[error("a worker {exit} before it was ready ({error}): {stderr}")]
    NoHello { exit: String, error: std::io::Error, stderr: String },
    #[error("a worker {exit} before it was ready: {stderr}")]
    Died { exit: String, stderr: String },
    /// The worker's own report (a model that does not load), as its protocol carries it.
    #[error("{0}")]
    Reported(String),
    #[error("a worker answered out of turn while starting")]
    OutOfTurn,
    #[error("a worker was not ready within {timeout_s} s (loading the model)")]
    NotReady { timeout_s: u64 },
    /// The Ray executor's driver failed (`run::ray`).
    #[error(transparent)]
    Ray(#[from] super::ray::RayError),
}

/// What a supervisor reports to the driver.
pub enum Event {
    /// A worker started (the first one's answer names the model for the whole run).
    Ready { model: String, packages: BTreeMap<String, String> },
    /// An episode has its record, from the worker or, when the worker failed, from the supervisor
    /// (with the worker's memory after it; zeros then).
    Finished { slot: usize, record: Box<EpisodeRecord>, flows: Vec<StepFlow>, memory: Memory, scenes: SceneCounts },
    /// A worker could not start: the run stops.
    Fatal(WorkerError),
}

/// Where a slot's jobs come from: the run's shared queue (local `--jobs`), or the stream a
/// remote executor sends to its slot process (`run::slot`).
pub trait JobSource: Sync {
    /// The next job; `None` when there are no more.
    fn next_job(&self) -> Option<Job>;
    /// Hands out no more jobs: the run is stopping.
    fn stop(&self);
}

impl JobSource for Mutex<VecDeque<Job>> {
    fn next_job(&self) -> Option<Job> {
        self.lock().expect("the queue lock").pop_front()
    }

    fn stop(&self) {
        self.lock().expect("the queue lock").clear();
    }
}

/// A slot's life: episodes run, restarts after a crash or a hang, replacements of a worker over
/// `run.max_worker_rss_mb`, the largest peak RSS of its processes and how their scenes were made.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WorkerStats {
    pub episodes: usize,
    pub restarts: usize,
    pub memory_replacements: usize,
    pub peak_rss_kb: u64,
    pub scenes: SceneCounts,
}

enum FromWorker {
    Reply(Reply),
    Garbled(String),
    Closed,
}

struct WorkerProcess {
    child: Child,
    stdin: ChildStdin,
    replies: Receiver<FromWorker>,
    stderr_tail: StderrTail,
}

/// How one job ended, seen from the supervisor.
enum Answer {
    Done {
        record: Box<EpisodeRecord>,
        flows: Vec<StepFlow>,
        memory: Memory,
        scenes: SceneCounts,
    },
    /// The process is gone (or talked nonsense): the message for the record.
    Died(String),
    Hung,
}

impl WorkerProcess {
    fn spawn(ctx: &WorkerContext, slot: usize) -> Result<Self, WorkerError> {
        // The worker lives as long as this slot's thread wants it, and dies with it.
        let mut child = die_with_spawner(Command::new(&ctx.exe).arg("worker"))
            .envs(ctx.env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|error| WorkerError::Spawn { exe: ctx.exe.clone(), error })?;
        let stdin = child.stdin.take().expect("piped");
        let stdout = child.stdout.take().expect("piped");
        let stderr = child.stderr.take().expect("piped");
        let (tx, replies) = channel();
        std::thread::spawn(move || {
            for l in BufReader::new(stdout).lines() {
                let Ok(l) = l else { break };
                let msg = match serde_json::from_str::<Reply>(&l) {
                    Ok(r) => FromWorker::Reply(r),
                    Err(_) => FromWorker::Garbled(l),
                };
                if tx.send(msg).is_err() {
                    return;
                }
            }
            let _ = tx.send(FromWorker::Closed);
        });
        let progress = ctx.progress.clone();
        let stderr_tail = relay_stderr(stderr, move |l| progress.println(&format!("[worker {slot}] {l}")));
        Ok(Self { child, stdin, replies, stderr_tail })
    }

    fn send(&mut self, text: &str) -> std::io::Result<()> {
        self.stdin.write_all(text.as_bytes())?;
        self.stdin.flush()
    }

    /// Waits for the process to end by itself (after its stdout closed), then kills it.
    fn reap(&mut self) -> Option<ExitStatus> {
        let until = Instant::now() + Duration::from_secs(5);
        while Instant::now() < until {
            match self.child.try_wait() {
                Ok(Some(s)) => return Some(s),
                Ok(None) => std::thread::sleep(Duration::from_millis(20)),
                Err(_) => break,
            }
        }
        self.kill()
    }

    fn kill(&mut self) -> Option<ExitStatus> {
        let _ = self.child.kill();
        self.child.wait().ok()
    }

    fn tail(&self) -> String {
        self.stderr_tail.text()
    }

    /// Starts a worker and waits for it to be ready: its model's name and package versions.
    fn start(ctx: &WorkerContext, slot: usize) -> Result<(Self, String, BTreeMap<String, String>), WorkerError> {
        let mut w = Self::spawn(ctx, slot)?;
        let hello = line(&ctx.hello());
        if let Err(error) = w.send(&hello) {
            let exit = describe_exit(w.reap());
            return Err(WorkerError::NoHello { exit, error, stderr: w.tail() });
        }
        match w.replies.recv_timeout(ctx.startup_timeout) {
            Ok(FromWorker::Reply(Reply::Ready { model, packages })) => Ok((w, model, packages)),
            Ok(FromWorker::Reply(Reply::Fatal { error })) => {
                w.reap();
                Err(WorkerError::Reported(error))
            }
            Ok(FromWorker::Reply(_)) | Ok(FromWorker::Garbled(_)) => {
                w.kill();
                Err(WorkerError::OutOfTurn)
            }
            Ok(FromWorker::Closed) | Err(RecvTimeoutError::Disconnected) => {
                let exit = describe_exit(w.reap());
                Err(WorkerError::Died { exit, stderr: w.tail() })
            }
            Err(RecvTimeoutError::Timeout) => {
                w.kill();
                Err(WorkerError::NotReady { timeout_s: ctx.startup_timeout.as_secs() })
            }
        }
    }

    fn ask(&mut self, job: &Job, timeout: Duration, progress: &Progress, slot: usize) -> Answer {
        if self.send(&line(job)).is_err() {
            return Answer::Died(format!("the worker process {}", describe_exit(self.reap())));
        }
        let deadline = Instant::now() + timeout;
        loop {
            match self.replies.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok(FromWorker::Reply(Reply::Done { record, flows, memory, scenes })) => {
                    return Answer::Done { record, flows, memory, scenes }
                }
                // Not ours (something wrote to the protocol's descriptor): shown, and skipped.
                Ok(FromWorker::Garbled(text)) => progress.println(&format!("[worker {slot}] (not protocol) {text}")),
                Ok(FromWorker::Reply(_)) => {
                    self.kill();
                    return Answer::Died("the worker process answered out of turn and was stopped".into());
                }
                Ok(FromWorker::Closed) | Err(RecvTimeoutError::Disconnected) => {
                    return Answer::Died(format!("the worker process {} during the episode", describe_exit(self.reap())))
                }
                Err(RecvTimeoutError::Timeout) => {
                    self.kill();
                    return Answer::Hung;
                }
            }
        }
    }

    /// Closes stdin (the worker's signal to finish) and waits for it.
    fn close(mut self) {
        drop(self.stdin);
        let until = Instant::now() + Duration::from_secs(10);
        while Instant::now() < until {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Ends a worker resident over `run.max_worker_rss_mb` after its last episode, between episodes
/// as Ray's memory monitor does: that episode is recorded, and the next job starts a new worker.
fn retire_for_memory(w: WorkerProcess, ctx: &WorkerContext, slot: usize, memory: &Memory) {
    ctx.progress.println(&format!(
        "[worker {slot}] {} MB resident after its last episode (run.max_worker_rss_mb = {}); replacing the worker",
        memory.rss_kb / 1024,
        ctx.max_rss_kb.unwrap_or(0) / 1024
    ));
    w.close();
}

/// Runs jobs from `jobs` on one worker slot until there are no more. `blank_record` gives the
/// record of an episode the worker could not finish (its identity, nothing done), for the model
/// name the worker reported.
pub fn supervise(
    slot: usize,
    ctx: &WorkerContext,
    jobs: &dyn JobSource,
    events: &Sender<Event>,
    blank_record: &(dyn Fn(&Job, &str) -> EpisodeRecord + Sync),
) -> WorkerStats {
    let mut stats = WorkerStats::default();
    let mut worker: Option<(WorkerProcess, String)> = None;
    let mut last_memory = Memory::default();
    while let Some(job) = jobs.next_job() {
        if ctx.over_memory_ceiling(&last_memory) {
            if let Some((w, _)) = worker.take() {
                retire_for_memory(w, ctx, slot, &last_memory);
                stats.memory_replacements += 1;
            }
        }
        if worker.is_none() {
            match WorkerProcess::start(ctx, slot) {
                Ok((w, model, packages)) => {
                    let _ = events.send(Event::Ready { model: model.clone(), packages });
                    worker = Some((w, model));
                }
                Err(e) => {
                    jobs.stop();
                    let _ = events.send(Event::Fatal(e));
                    break;
                }
            }
        }
        let (w, model) = worker.as_mut().expect("started above");
        let answer = w.ask(&job, ctx.job_timeout, &ctx.progress, slot);
        let (record, flows, memory, scenes) = match answer {
            Answer::Done { record, flows, memory, scenes } => {
                stats.peak_rss_kb = stats.peak_rss_kb.max(memory.peak_rss_kb);
                stats.scenes.add(scenes);
                (record, flows, memory, scenes)
            }
            Answer::Died(why) => {
                let mut r = blank_record(&job, model);
                r.failure = Some(FailureLabel::SimCrash);
                r.message = Some(why);
                ctx.progress.println(&format!("[worker {slot}] {} #{}: the worker died; restarting it", job.task, job.trial));
                worker = None;
                stats.restarts += 1;
                (Box::new(r), Vec::new(), Memory::default(), SceneCounts::default())
            }
            Answer::Hung => {
                let mut r = blank_record(&job, model);
                r.failure = Some(FailureLabel::TimeoutWall);
                r.message = Some(format!(
                    "no answer within {} s of wall time (run.wall_timeout_s = {}); the worker was killed",
                    ctx.job_timeout.as_secs_f64(),
                    ctx.wall_timeout_s
                ));
                r.wall_time_s = ctx.job_timeout.as_secs_f64();
                ctx.progress.println(&format!("[worker {slot}] {} #{}: no answer in time; restarting the worker", job.task, job.trial));
                worker = None;
                stats.restarts += 1;
                (Box::new(r), Vec::new(), Memory::default(), SceneCounts::default())
            }
        };
        stats.episodes += 1;
        last_memory = memory;
        if events.send(Event::Finished { slot, record, flows, memory, scenes }).is_err() {
            break;
        }
    }
    if let Some((w, _)) = worker {
        w.close();
    }
    stats
}

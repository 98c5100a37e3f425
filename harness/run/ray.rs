//! The Ray executor, the Rust side: starts the Python driver (`cluster/ray_driver.py`) with the
//! run's hello and jobs, and turns the protocol replies it streams back, each as Ray returns an
//! episode's task, into the runner's events. Ray schedules, places and retries; each task runs
//! its episode through a `flowbench slot` (`run::slot`), the same supervisor and worker code as
//! local `--jobs`.

use std::collections::BTreeSet;
use std::ffi::OsString;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc::Sender;

use super::protocol::{line, Reply};
use super::supervisor::{Event, JobSource, WorkerContext, WorkerStats};
use crate::child::{describe_exit, die_with_spawner, relay_stderr};
use crate::sim::python::{project_root, venv_dir};

/// Why the Ray driver could not run the episodes.
#[derive(Debug, thiserror::Error)]
pub enum RayError {
    #[error("cannot start the Ray driver ({}): {error}", python.display())]
    Spawn { python: PathBuf, error: std::io::Error },
    /// The driver's or a slot's own report (a worker that cannot start), as the protocol
    /// carries it.
    #[error("{0}")]
    Reported(String),
    #[error("the Ray driver ended with {answered} of {sent} episodes answered")]
    Unanswered { answered: usize, sent: usize },
    /// `exit`: how the driver ended (`describe_exit`); `stderr`: its last lines.
    #[error("the Ray driver {exit}: {stderr}")]
    Died { exit: String, stderr: String },
}

/// How often Ray reruns an episode whose worker process or node was lost.
pub const MAX_RETRIES: u32 = 3;

/// Runs every job of `jobs` on the Ray cluster at `address`, sending the results to `events`.
/// A driver that cannot connect or whose task failed for good is one `Fatal` event.
pub fn run_jobs(ctx: &WorkerContext, address: Option<&str>, jobs: &dyn JobSource, events: &Sender<Event>) -> WorkerStats {
    let mut stats = WorkerStats::default();
    if let Err(e) = run_driver(ctx, address, jobs, events, &mut stats) {
        jobs.stop();
        let _ = events.send(Event::Fatal(e.into()));
    }
    stats
}

fn run_driver(
    ctx: &WorkerContext,
    address: Option<&str>,
    jobs: &dyn JobSource,
    events: &Sender<Event>,
    stats: &mut WorkerStats,
) -> Result<(), RayError> {
    let (root, venv) = (project_root(), venv_dir());
    let python = venv.join("bin/python");
    let mut cmd = Command::new(&python);
    cmd.arg(root.join("cluster/ray_driver.py"))
        .arg("--exe")
        .arg(&ctx.exe)
        .arg("--root")
        .arg(&root)
        .arg("--venv")
        .arg(&venv)
        .args(["--max-retries", &MAX_RETRIES.to_string()]);
    if let Some(a) = address {
        cmd.args(["--address", a]);
    }
    cmd.env("PYTHONPATH", driver_python_path(&root));
    cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped());
    // The driver ends with this process, and Ray ends its job's tasks with the driver: no
    // orphaned episodes run on after a `kill -9`.
    die_with_spawner(&mut cmd);
    let mut child = cmd.spawn().map_err(|error| RayError::Spawn { python: python.clone(), error })?;
    let progress = ctx.progress.clone();
    let tail = relay_stderr(child.stderr.take().expect("piped"), move |l| progress.println(&format!("[ray] {l}")));
    let mut input = line(&ctx.hello());
    let mut sent = 0;
    while let Some(job) = jobs.next_job() {
        input += &line(&job);
        sent += 1;
    }
    let mut answered = BTreeSet::new();
    // The driver reads all of its input before it answers; one that died early answers below.
    let mut stdin = child.stdin.take().expect("piped");
    let _ = stdin.write_all(input.as_bytes()).and_then(|_| stdin.flush());
    drop(stdin);
    for text in BufReader::new(child.stdout.take().expect("piped")).lines() {
        let Ok(text) = text else { break };
        match serde_json::from_str::<Reply>(&text) {
            Ok(Reply::Ready { model, packages }) => {
                let _ = events.send(Event::Ready { model, packages });
            }
            Ok(Reply::Done { record, flows, memory, scenes }) => {
                stats.episodes += 1;
                stats.peak_rss_kb = stats.peak_rss_kb.max(memory.peak_rss_kb);
                stats.scenes.add(scenes);
                answered.insert((record.task.clone(), record.trial));
                if events.send(Event::Finished { slot: 0, record, flows, memory, scenes }).is_err() {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Ok(());
                }
            }
            Ok(Reply::Fatal { error }) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(RayError::Reported(error));
            }
            Err(_) => ctx.progress.println(&format!("[ray] (not protocol) {text}")),
        }
    }
    let status = child.wait().ok();
    match status {
        Some(s) if s.success() && answered.len() == sent => Ok(()),
        Some(s) if s.success() => Err(RayError::Unanswered { answered: answered.len(), sent }),
        _ => Err(RayError::Died { exit: describe_exit(status), stderr: tail.text() }),
    }
}

/// The driver's PYTHONPATH: the project root, from which it imports `cluster.ray_task` as its Ray
/// workers do (the job's PYTHONPATH, docs/cluster.md), then whatever PYTHONPATH the user has.
fn driver_python_path(root: &Path) -> OsString {
    let mut path = root.as_os_str().to_owned();
    if let Some(theirs) = std::env::var_os("PYTHONPATH").filter(|p| !p.is_empty()) {
        path.push(":");
        path.push(theirs);
    }
    path
}

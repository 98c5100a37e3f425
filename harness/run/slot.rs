//! One worker slot as a process of its own (`flowbench slot`, started by a remote executor's
//! task, never by hand): the very supervisor of a local `--jobs` slot, with its `flowbench worker`
//! under it. It reads the run's hello and then jobs on stdin, and answers each job with the
//! worker's protocol replies: `ready` when its worker starts, then the episode's `done` (the
//! worker's record, or the supervisor's `sim_crash` / `timeout_wall` one), or a `fatal`. It keeps
//! its worker between jobs, so a model loads once per slot, not once per episode.

use std::io::{BufRead, Lines, Write};
use std::path::PathBuf;
use std::sync::mpsc::channel;
use std::sync::Mutex;

use super::jobs::blank_record;
use super::progress::{Progress, ProgressMode};
use super::protocol::{line, Hello, Job, Reply};
use super::supervisor::{supervise, Event, JobSource, WorkerContext};
use crate::config::tasks_of;
use crate::config::Config;
use crate::spec::SpecError;

/// The slot's own errors (a worker that cannot start is a `fatal` reply, not one of these).
#[derive(Debug, thiserror::Error)]
pub enum SlotError {
    #[error("reading the hello: {0}")]
    ReadHello(std::io::Error),
    #[error("the hello: {0}")]
    Hello(serde_json::Error),
    #[error("the hello's config: {0}")]
    Config(serde_json::Error),
    #[error(transparent)]
    Tasks(#[from] SpecError),
    #[error("writing a reply: {0}")]
    Reply(std::io::Error),
}

/// Jobs as they arrive on stdin; the end of the input ends the slot.
struct IncomingJobs<R> {
    lines: Mutex<Option<Lines<R>>>,
}

impl<R: BufRead + Send> JobSource for IncomingJobs<R> {
    fn next_job(&self) -> Option<Job> {
        let mut lines = self.lines.lock().expect("the input lock");
        let text = lines.as_mut()?.next()?.ok()?;
        match serde_json::from_str(&text) {
            Ok(job) => Some(job),
            Err(e) => {
                eprintln!("a garbled job `{text}`: {e}; the slot stops");
                *lines = None;
                None
            }
        }
    }

    fn stop(&self) {
        *self.lines.lock().expect("the input lock") = None;
    }
}

/// Serves jobs until stdin closes (or a worker cannot start: one `fatal` reply). Errors are the
/// slot's own: a hello that is not a config, a reply that cannot be written.
pub fn serve_slot(input: impl BufRead + Send, out: &mut impl Write, exe: PathBuf) -> Result<(), SlotError> {
    let mut lines = input.lines();
    let Some(hello) = lines.next() else { return Ok(()) };
    let hello = hello.map_err(SlotError::ReadHello)?;
    let hello: Hello = serde_json::from_str(&hello).map_err(SlotError::Hello)?;
    let cfg: Config = serde_json::from_value(hello.config.clone()).map_err(SlotError::Config)?;
    let tasks = tasks_of(&cfg)?;
    // Worker output goes to this process's stderr, which the executor keeps in its logs.
    let videos = cfg.run.videos != crate::config::run::VideoSelect::None;
    let progress = Progress::new(ProgressMode::Lines, 0, 0);
    let ctx = WorkerContext::new(exe, hello.config, hello.run_dir, cfg.run.wall_timeout_s, videos, progress)
        .with_sealed_python(hello.sealed_python);
    let jobs = IncomingJobs { lines: Mutex::new(Some(lines)) };
    let blank_record = |job: &Job, model: &str| blank_record(&cfg, &tasks, job, model);
    let (tx, rx) = channel();
    std::thread::scope(|scope| {
        let (ctx, jobs, blank_record) = (&ctx, &jobs, &blank_record);
        scope.spawn(move || supervise(0, ctx, jobs, &tx, blank_record));
        for event in rx {
            let reply = match event {
                Event::Ready { model, packages } => Reply::Ready { model, packages },
                Event::Finished { record, flows, memory, scenes, .. } => Reply::Done { record, flows, memory, scenes },
                Event::Fatal(error) => Reply::Fatal { error: error.to_string() },
            };
            out.write_all(line(&reply).as_bytes()).and_then(|_| out.flush()).map_err(SlotError::Reply)?;
        }
        Ok(())
    })
}

//! The worker process (`flowbench worker`, started by the driver, never by hand): one embedded
//! interpreter, one model and one kinematics model, built once; it runs the episodes it is sent,
//! one at a time, and answers on a private copy of its stdout.

use std::fs::File;
use std::io::{BufRead, Write};
use std::os::fd::FromRawFd;

use super::protocol::{line, Hello, Job, Reply};
use crate::config::run::VideoSelect;
use crate::config::tasks_of;
use crate::config::Config;
use crate::control::kinematics::{Kinematics, KinematicsError};
use crate::episode::result::EpisodeResult;
use crate::episode::rollout_video::{film_episode, same_outcome, video_path, write_video};
use crate::episode::{run_episode, EpisodeSpec};
use crate::flow::{build_model, FlowError, FlowPredictor};
use crate::results::memory::Memory;
use crate::sim::mujoco::{scene_counts, SceneCounts};
use crate::sim::SimError;
use crate::spec::{SpecError, Tasks};

/// Why a worker cannot start: sent to the driver as the `fatal` reply, which stops the run.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("the driver's hello: {0}")]
    Hello(serde_json::Error),
    #[error("the driver's config: {0}")]
    Config(serde_json::Error),
    #[error(transparent)]
    Tasks(#[from] SpecError),
    #[error(transparent)]
    Model(#[from] FlowError),
    #[error(transparent)]
    Robot(#[from] SimError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
}

/// The protocol's own errors, which end the worker (an episode never does).
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("reading the hello: {0}")]
    ReadHello(std::io::Error),
    #[error("reading a job: {0}")]
    ReadJob(std::io::Error),
    #[error("a garbled job `{text}`: {error}")]
    GarbledJob { text: String, error: serde_json::Error },
    #[error("unknown task `{0}` in a job")]
    UnknownTask(String),
    /// A reply that cannot be written: the driver is gone.
    #[error(transparent)]
    Reply(std::io::Error),
}

/// Keeps the protocol safe from anything that prints (a plugin's `print`, a library's banner):
/// returns a close-on-exec copy of stdout for the protocol and points fd 1 at stderr.
pub fn protect_stdout() -> std::io::Result<File> {
    // SAFETY: plain fd calls on the process's own descriptors, before any other thread runs.
    unsafe {
        let proto = libc::fcntl(1, libc::F_DUPFD_CLOEXEC, 3);
        if proto < 0 || libc::dup2(2, 1) < 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(File::from_raw_fd(proto))
    }
}

/// What a worker holds for its whole life.
struct Held {
    cfg: Config,
    tasks: Tasks,
    model: Box<dyn FlowPredictor>,
    kin: Kinematics,
    run_dir: Option<std::path::PathBuf>,
}

fn start(hello: &str) -> Result<Held, StartError> {
    let hello: Hello = serde_json::from_str(hello).map_err(StartError::Hello)?;
    let mut cfg: Config = serde_json::from_value(hello.config).map_err(StartError::Config)?;
    cfg.flow.sealed_python = hello.sealed_python;
    let tasks = tasks_of(&cfg)?;
    let model = build_model(&cfg.run.model, &cfg.model_settings())?;
    let kin = Kinematics::from_mjcf(crate::sim::robot_mjcf()?)?;
    Ok(Held { cfg, tasks, model, kin, run_dir: hello.run_dir })
}

fn send(out: &mut impl Write, reply: &Reply) -> std::io::Result<()> {
    out.write_all(line(reply).as_bytes())?;
    out.flush()
}

/// Runs a job's episode, with the video `run.videos` asks for: `all` films the episode itself;
/// `failures` runs it plainly and, only when it failed, once more filmed (the same seed, so the
/// same episode). A video that cannot be made is reported on stderr; the episode stands.
fn episode_with_video(
    spec: &EpisodeSpec<'_>,
    kin: &Kinematics,
    model: &mut dyn FlowPredictor,
    run_dir: Option<&std::path::Path>,
) -> EpisodeResult {
    let videos = spec.cfg.run.videos;
    let Some(dir) = run_dir.filter(|_| videos != VideoSelect::None) else { return run_episode(spec, kin, model) };
    let mut ep = if videos == VideoSelect::All { None } else { Some(run_episode(spec, kin, model)) };
    if ep.as_ref().is_some_and(|e| !videos.wants(e.record.success)) {
        return ep.expect("checked");
    }
    let name = video_path(&spec.task.id, spec.trial);
    let made = film_episode(spec, kin, model).and_then(|f| write_video(&dir.join(&name), &f.gif).map(|_| f.episode));
    match made {
        Ok(filmed) => {
            if let Some(first) = &ep {
                if !same_outcome(&first.record, &filmed.record) {
                    eprintln!("warning: the filmed rerun of {} #{} ended differently from the recorded episode", spec.task.id, spec.trial);
                }
            }
            let mut kept = ep.take().unwrap_or(filmed);
            kept.record.video = Some(name);
            kept
        }
        Err(e) => {
            eprintln!("warning: no video for {} #{}: {e}", spec.task.id, spec.trial);
            ep.unwrap_or_else(|| run_episode(spec, kin, model))
        }
    }
}

/// Serves the driver until its stdin closes. Errors are the protocol's own (a broken pipe, a
/// garbled job); an episode never fails the worker.
pub fn serve(input: impl BufRead, out: &mut impl Write) -> Result<(), ServeError> {
    let mut lines = input.lines();
    let Some(hello) = lines.next() else { return Ok(()) };
    let hello = hello.map_err(ServeError::ReadHello)?;
    let mut held = match start(&hello) {
        Ok(h) => h,
        Err(error) => return send(out, &Reply::Fatal { error: error.to_string() }).map_err(ServeError::Reply),
    };
    send(out, &Reply::Ready { model: held.model.info().name, packages: crate::sim::versions::stack_versions(held.cfg.run.backend) })
        .map_err(ServeError::Reply)?;
    let mujoco = held.cfg.run.backend == crate::sim::Backend::Mujoco;
    let mut counted = SceneCounts::default();
    for text in lines {
        let text = text.map_err(ServeError::ReadJob)?;
        let job: Job = serde_json::from_str(&text).map_err(|error| ServeError::GarbledJob { text: text.clone(), error })?;
        let Held { cfg, tasks, model, kin, run_dir } = &mut held;
        let spec = EpisodeSpec::of(cfg, tasks, &job.task, job.trial).ok_or_else(|| ServeError::UnknownTask(job.task.clone()))?;
        let ep = episode_with_video(&spec, kin, model.as_mut(), run_dir.as_deref());
        super::malloc::give_back_free_memory();
        let now = if mujoco { scene_counts() } else { SceneCounts::default() };
        let scenes = now.since(std::mem::replace(&mut counted, now));
        send(out, &Reply::Done { record: Box::new(ep.record), flows: ep.flows, memory: Memory::of_this_process(), scenes })
            .map_err(ServeError::Reply)?;
    }
    Ok(())
}

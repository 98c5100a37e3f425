//! Rollout videos of single episodes: `flowbench render` (one episode, in this process) and the
//! videos `run.videos` asks a worker for (the chosen episode filmed, as `DIR/videos/…gif`).

use std::path::{Path, PathBuf};

use super::recorder::Recorder;
use super::result::EpisodeResult;
use super::{run_episode_recorded, EpisodeSpec};
use crate::config::Config;
use crate::control::kinematics::Kinematics;
use crate::flow::{build_model, FlowPredictor};
use crate::results::record::EpisodeRecord;
use crate::sim::{BareEngine, Stage};
use crate::spec::load::Tasks;
use crate::video::draw::Overlay;
use crate::video::{Film, FilmError};

#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("unknown task `{0}`; `flowbench list` shows the task ids")]
    UnknownTask(String),
    #[error("{what}: {message}")]
    Setup { what: &'static str, message: String },
    #[error("videos need run.backend mujoco: viewer-camera rendering is not supported on {0}")]
    Unsupported(String),
    #[error(transparent)]
    Film(#[from] FilmError),
    #[error("cannot write the video: {source}, {path}")]
    Write { path: PathBuf, source: std::io::Error },
}

/// The film as the episode's recorder: a frame before each physics chunk while filming (from the
/// loop's start), the policy step's flow and plan drawn in, and a last frame at the end.
impl Recorder for Film {
    fn before_physics(&mut self, engine: &mut dyn Stage, left: usize) -> usize {
        self.next_chunk(engine, left)
    }
    fn loop_started(&mut self) {
        self.start();
    }
    fn step_planned(&mut self, plan: Option<Overlay>) {
        self.show(plan);
    }
    fn episode_ended(&mut self, engine: &mut dyn BareEngine) {
        self.capture(engine);
    }
    fn render_s(&self) -> f64 {
        self.busy_s()
    }
}

/// A filmed episode: its results, the GIF and how many frames it has.
pub struct Filmed {
    pub episode: EpisodeResult,
    pub gif: Vec<u8>,
    pub frames: usize,
}

/// Runs the episode with frame capture and encodes its video.
pub fn film_episode(spec: &EpisodeSpec<'_>, kin: &Kinematics, model: &mut dyn FlowPredictor) -> Result<Filmed, VideoError> {
    let mut film = Film::new(&spec.cfg.video);
    let episode = run_episode_recorded(spec, kin, model, &mut film);
    let gif = film.gif()?;
    Ok(Filmed { episode, gif, frames: film.frames().len() })
}

/// Where a run keeps an episode's video, relative to the run directory.
pub fn video_path(task: &str, trial: u32) -> String {
    format!("videos/{task}-t{trial}.gif")
}

/// Writes `bytes` to `path`, making its folder.
pub fn write_video(path: &Path, bytes: &[u8]) -> Result<(), VideoError> {
    let write = || -> std::io::Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(path, bytes)
    };
    write().map_err(|source| VideoError::Write { path: path.to_path_buf(), source })
}

/// What a rerun must reproduce for its video to show the recorded episode: the outcome and its
/// path (the timings differ, nothing else may).
pub fn same_outcome(a: &EpisodeRecord, b: &EpisodeRecord) -> bool {
    a.success == b.success && a.failure == b.failure && a.steps == b.steps && a.measure == b.measure && a.sim_time_s == b.sim_time_s
}

/// `flowbench render`: one episode of `task_id` with `seed` (labelled `trial`), filmed, its GIF
/// written to `out`. Builds the model and the kinematics here, as a worker does.
pub fn render(cfg: &Config, tasks: &Tasks, task_id: &str, trial: u32, seed: u64, out: &Path) -> Result<Filmed, VideoError> {
    tasks.task(task_id).ok_or_else(|| VideoError::UnknownTask(task_id.to_string()))?;
    if !cfg.run.backend.renders_views() {
        return Err(VideoError::Unsupported(cfg.run.backend.to_string()));
    }
    let setup = |what| move |e: &dyn std::fmt::Display| VideoError::Setup { what, message: e.to_string() };
    let mut model = build_model(&cfg.run.model, &cfg.model_settings()).map_err(|e| setup("loading the model")(&e))?;
    let xml = crate::sim::robot_mjcf().map_err(|e| setup("the robot model")(&e))?;
    let kin = Kinematics::from_mjcf(xml).map_err(|e| setup("the kinematics")(&e))?;
    let spec = EpisodeSpec { seed, ..EpisodeSpec::of(cfg, tasks, task_id, trial).expect("the task exists: checked above") };
    let filmed = film_episode(&spec, &kin, model.as_mut())?;
    write_video(out, &filmed.gif)?;
    Ok(filmed)
}

//! The bare engine beside the benchmark (`flowbench perf`, docs/perf.md): a few tasks' episodes
//! run in this process, then, in the same interpreter and on the same compiled scene, the bare
//! engine runs the physics steps and renders those episodes ran. Its time is the episodes' engine
//! floor, the `*floor*` metrics of perf.csv (named so since the first perf.csv: its metric names
//! never change). The physics and render stages split into engine time and harness glue, and
//! episode / floor is a ratio, which holds on a loaded machine where absolute times do not.
//!
//! The floor's physics replays the episode's own chunks of at most `FLOOR_CHUNK` steps, each from
//! the state it started in (`BareEngine::bare_replay`), so that it meets the contacts the episode
//! met. Its first definition stepped the episode's last state instead (`BareEngine::bare_run`),
//! which after a release is a scene at rest, cheaper than the episode was while it held the
//! object: that floor is still measured, beside it (`*.last_state`).

use std::collections::BTreeMap;
use std::time::Instant;

use crate::config::Config;
use crate::control::kinematics::{Kinematics, KinematicsError};
use crate::episode::recorder::Recorder;
use crate::episode::stages::STAGES;
use crate::episode::{run_episode_recorded, EpisodeSpec};
use crate::flow::{build_model, FlowError};
use crate::sim::{BareEngine, EngineTime, SimError, Stage};
use crate::spec::Tasks;

/// The tasks measured when the run has them: a hinge, a slide and a free object held in the hand.
pub const BARE_ENGINE_TASKS: [&str; 3] = ["safe-open", "drawer-close", "mug-putdown"];

/// The longest chunk the floor replays from one state, steps (`CHUNK` of
/// envs/mujoco_bare_engine.py: over 0.2 s with its controls held, the arm stays close to where
/// the episode had it).
pub const FLOOR_CHUNK: usize = 100;

#[derive(Debug, thiserror::Error)]
pub enum BareEngineError {
    #[error("the robot model for the floor episodes: {0}")]
    Robot(SimError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error(transparent)]
    Model(#[from] FlowError),
    #[error("unknown task `{0}` for the floor")]
    UnknownTask(String),
    #[error("the floor episode of {task} built no scene: {message}")]
    NoScene { task: String, message: String },
    #[error("the bare-engine floor of {task}: {source}")]
    BareRun { task: String, source: SimError },
    #[error(
        "the bare-engine floor of {task} replayed {marked} physics steps of the episode's {ran}: some ran outside the recorded chunks"
    )]
    Unmarked { task: String, marked: u64, ran: u64 },
}

/// One task's episode beside its floor.
#[derive(Debug, Clone, PartialEq)]
pub struct BareEngineSample {
    pub task: String,
    pub trial: u32,
    /// The episode's wall time, s, without the floor's own measurement.
    pub episode_s: f64,
    /// The episode's stages, ms (its record's `stage_wall_ms`, the same correction in `other`).
    pub stage_ms: BTreeMap<String, f64>,
    /// What the engine spent inside the episode, and on how many steps and renders.
    pub harness: EngineTime,
    /// The bare engine on the same steps (replayed from their chunks' states) and renders.
    pub bare: EngineTime,
    /// The bare engine's physics on as many steps from the episode's last state (the floor's
    /// first definition), s.
    pub last_state_physics_s: f64,
}

/// Marks each physics chunk (at most `FLOOR_CHUNK` steps) and measures the floor at the
/// episode's end: the marked chunks replayed, the renders and the last-state physics from the
/// last state.
#[derive(Default)]
struct BareEngineRecorder {
    /// The episode's engine time, the floor's (replayed physics, renders), the last state's.
    measured: Option<Result<(EngineTime, EngineTime, EngineTime), SimError>>,
    /// A mark that failed: the floor would be short of its steps.
    mark_failed: Option<SimError>,
    /// Wall time of the marks and the floor, which the episode's time leaves out.
    spent_s: f64,
}

impl Recorder for BareEngineRecorder {
    fn before_physics(&mut self, _: &mut dyn Stage, left: usize) -> usize {
        left.min(FLOOR_CHUNK)
    }
    fn physics_chunk(&mut self, engine: &mut dyn BareEngine, steps: usize) {
        let started = Instant::now();
        if let Err(e) = engine.bare_mark(steps as u64) {
            self.mark_failed.get_or_insert(e);
        }
        self.spent_s += started.elapsed().as_secs_f64();
    }
    fn episode_ended(&mut self, engine: &mut dyn BareEngine) {
        let started = Instant::now();
        self.measured = Some(match self.mark_failed.take() {
            Some(e) => Err(e),
            None => floor(engine),
        });
        self.spent_s += started.elapsed().as_secs_f64();
    }
}

/// The episode's engine time, its floor (the marked chunks replayed, the renders from the last
/// state) and the last state's physics floor.
fn floor(engine: &mut dyn BareEngine) -> Result<(EngineTime, EngineTime, EngineTime), SimError> {
    let harness = engine.busy();
    let replayed = engine.bare_replay()?;
    let last = engine.bare_run(harness.physics_steps, harness.renders)?;
    Ok((harness, EngineTime { render_s: last.render_s, renders: last.renders, ..replayed }, last))
}

/// The tasks to measure: those of `BARE_ENGINE_TASKS` in `planned`, else the first three planned.
pub fn bare_engine_tasks(planned: &[String]) -> Vec<String> {
    let known: Vec<String> = BARE_ENGINE_TASKS.iter().filter(|t| planned.iter().any(|p| p == *t)).map(|t| t.to_string()).collect();
    if known.is_empty() {
        planned.iter().take(BARE_ENGINE_TASKS.len()).cloned().collect()
    } else {
        known
    }
}

/// Trials `0..trials` of each task with the configured model (perf's oracle), in this process and
/// in a worker's order (task by task), each beside its floor.
///
/// A task's trial 0 is the first scene of its structure in the process, which loads its template
/// from disk; a run's later trials mostly edit a model the worker kept (envs/mujoco_models.py).
/// Measuring only trial 0 weighed that one load as if every episode paid it: in a 180-episode
/// run, 76–84 % of the episodes edit a kept model. The trials in the run's order weigh both as a
/// run does, and the trial-0 episodes are still summarised apart.
pub fn measure_bare_engine(cfg: &Config, tasks: &Tasks, ids: &[String], trials: u32) -> Result<Vec<BareEngineSample>, BareEngineError> {
    let kin = Kinematics::from_mjcf(crate::sim::robot_mjcf().map_err(BareEngineError::Robot)?)?;
    let mut model = build_model(&cfg.run.model, &cfg.model_settings())?;
    // The process's first episode makes its GL context and loads robosuite: one episode first,
    // unmeasured, so that the measured ones cost what a warm worker's do.
    if let Some(spec) = ids.first().and_then(|id| EpisodeSpec::of(cfg, tasks, id, 0)) {
        run_episode_recorded(&spec, &kin, model.as_mut(), &mut crate::episode::recorder::NoRecorder);
    }
    let mut samples = Vec::new();
    for (id, trial) in ids.iter().flat_map(|id| (0..trials.max(1)).map(move |t| (id, t))) {
        let spec = EpisodeSpec::of(cfg, tasks, id, trial).ok_or_else(|| BareEngineError::UnknownTask(id.clone()))?;
        let mut rec = BareEngineRecorder::default();
        let record = run_episode_recorded(&spec, &kin, model.as_mut(), &mut rec).record;
        let Some(measured) = rec.measured else {
            return Err(BareEngineError::NoScene { task: id.clone(), message: record.message.unwrap_or_default() });
        };
        let (harness, bare, last) = measured.map_err(|source| BareEngineError::BareRun { task: id.clone(), source })?;
        if bare.physics_steps != harness.physics_steps {
            return Err(BareEngineError::Unmarked { task: id.clone(), marked: bare.physics_steps, ran: harness.physics_steps });
        }
        let mut stage_ms = record.stage_wall_ms;
        if let Some(other) = stage_ms.get_mut("other") {
            *other = (*other - 1e3 * rec.spent_s).max(0.0);
        }
        let episode_s = record.wall_time_s - rec.spent_s;
        samples.push(BareEngineSample {
            task: id.clone(),
            trial,
            episode_s,
            stage_ms,
            harness,
            bare,
            last_state_physics_s: last.physics_s,
        });
    }
    Ok(samples)
}

/// The samples together: per-step and per-frame costs, their ratios to the floor, and where the
/// gap between the episodes and their floor goes.
#[derive(Debug, Clone, PartialEq)]
pub struct BareEngineSummary {
    pub episodes: usize,
    pub physics_us_harness: f64,
    /// Of `physics_us_harness`, the time inside the engine's step calls.
    pub physics_us_in_engine: f64,
    pub physics_us_bare: f64,
    /// The bare engine's physics per step from the episodes' last states (the first floor).
    pub physics_us_bare_last_state: f64,
    pub render_ms_harness: f64,
    pub render_ms_bare: f64,
    /// The episodes' wall time over their floor's (bare physics and bare renders).
    pub episode_over_floor: f64,
    /// The same over each task's trial 0 alone: its structure's first scene in the process.
    pub first_trial_over_floor: f64,
    /// The episodes' wall time over the first floor's (physics from the last states).
    pub episode_over_last_state_floor: f64,
    /// ms per episode by which each stage exceeds its floor, largest first: render, its glue;
    /// physics in two parts, `physics_glue` (the step loop's own work around the engine's calls)
    /// and `physics_engine` (the engine's calls in the episode over the bare loop's, which
    /// replays the episode's chunks with their controls held); every other stage in full, the
    /// floor has none of it.
    pub gap_ms: Vec<(String, f64)>,
}

impl BareEngineSummary {
    pub fn physics_over_floor(&self) -> f64 {
        self.physics_us_harness / self.physics_us_bare
    }
    pub fn render_over_floor(&self) -> f64 {
        self.render_ms_harness / self.render_ms_bare
    }
}

/// `None` without samples. Sums over the samples, then ratios (each episode weighs its time).
pub fn summarize_bare_engine(samples: &[BareEngineSample]) -> Option<BareEngineSummary> {
    if samples.is_empty() {
        return None;
    }
    let sum = |f: &dyn Fn(&BareEngineSample) -> f64| samples.iter().map(f).sum::<f64>();
    let steps = sum(&|s| s.harness.physics_steps as f64).max(1.0);
    let frames = sum(&|s| s.harness.renders as f64).max(1.0);
    let floor_s = |s: &BareEngineSample| s.bare.physics_s + s.bare.render_s;
    let first: Vec<&BareEngineSample> = samples.iter().filter(|s| s.trial == 0).collect();
    let first_over_floor = first.iter().map(|s| s.episode_s).sum::<f64>() / first.iter().map(|s| floor_s(s)).sum::<f64>().max(1e-12);
    let n = samples.len() as f64;
    let stage = |s: &BareEngineSample, name: &str| s.stage_ms.get(name).copied().unwrap_or(0.0);
    let mut gap_ms: Vec<(String, f64)> = STAGES
        .iter()
        .filter(|name| **name != "physics")
        .map(|name| {
            let floor_ms = |t: &EngineTime| if *name == "render" { t.render_s * 1e3 } else { 0.0 };
            (name.to_string(), sum(&|s| stage(s, name) - floor_ms(&s.bare)) / n)
        })
        .collect();
    gap_ms.push(("physics_glue".into(), sum(&|s| stage(s, "physics") - 1e3 * s.harness.physics_in_engine_s) / n));
    gap_ms.push(("physics_engine".into(), sum(&|s| 1e3 * (s.harness.physics_in_engine_s - s.bare.physics_s)) / n));
    gap_ms.sort_by(|a, b| b.1.total_cmp(&a.1));
    Some(BareEngineSummary {
        episodes: samples.len(),
        physics_us_harness: 1e6 * sum(&|s| s.harness.physics_s) / steps,
        physics_us_in_engine: 1e6 * sum(&|s| s.harness.physics_in_engine_s) / steps,
        physics_us_bare: 1e6 * sum(&|s| s.bare.physics_s) / steps,
        physics_us_bare_last_state: 1e6 * sum(&|s| s.last_state_physics_s) / steps,
        render_ms_harness: 1e3 * sum(&|s| s.harness.render_s) / frames,
        render_ms_bare: 1e3 * sum(&|s| s.bare.render_s) / frames,
        episode_over_floor: sum(&|s| s.episode_s) / sum(&floor_s).max(1e-12),
        first_trial_over_floor: if first.is_empty() { f64::NAN } else { first_over_floor },
        episode_over_last_state_floor: sum(&|s| s.episode_s) / sum(&|s| s.last_state_physics_s + s.bare.render_s).max(1e-12),
        gap_ms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `physics`: the episode's physics stage, the part of it inside the engine's calls, the floor's.
    fn sample(task: &str, physics: (f64, f64, f64), render: (f64, f64), scene_ms: f64) -> BareEngineSample {
        let stage_ms: BTreeMap<String, f64> = [("scene", scene_ms), ("physics", physics.0 * 1e3), ("render", render.0 * 1e3)]
            .iter()
            .map(|(k, v)| (k.to_string(), *v))
            .collect();
        BareEngineSample {
            task: task.into(),
            trial: 0,
            episode_s: physics.0 + render.0 + scene_ms / 1e3,
            stage_ms,
            harness: EngineTime {
                physics_s: physics.0,
                physics_in_engine_s: physics.1,
                physics_cpu_s: 0.0,
                render_s: render.0,
                physics_steps: 1000,
                renders: 4,
                solver_iterations: 0,
            },
            bare: EngineTime {
                physics_s: physics.2,
                physics_in_engine_s: physics.2,
                physics_cpu_s: 0.0,
                render_s: render.1,
                physics_steps: 1000,
                renders: 4,
                solver_iterations: 0,
            },
            last_state_physics_s: physics.2 / 2.0,
        }
    }

    #[test]
    fn the_summary_splits_physics_and_render_into_floor_and_glue() {
        // 2 episodes: physics 0.12 s, 0.11 s of it inside the engine's calls, against a 0.08 s
        // floor over 1000 steps each; renders 0.16 s against 0.12 s over 4 frames; and 0.2 s of
        // scene building that the floor does not have.
        let a = sample("a", (0.12, 0.11, 0.08), (0.16, 0.12), 200.0);
        let s = summarize_bare_engine(&[a.clone(), BareEngineSample { task: "b".into(), ..a }]).unwrap();
        assert_eq!(s.episodes, 2);
        assert!((s.physics_us_harness - 120.0).abs() < 1e-9 && (s.physics_us_bare - 80.0).abs() < 1e-9, "{s:?}");
        assert!((s.physics_us_in_engine - 110.0).abs() < 1e-9, "{s:?}");
        assert!((s.physics_over_floor() - 1.5).abs() < 1e-9);
        assert!((s.render_ms_harness - 40.0).abs() < 1e-9 && (s.render_over_floor() - 4.0 / 3.0).abs() < 1e-9, "{s:?}");
        // (0.12 + 0.16 + 0.2) / (0.08 + 0.12)
        assert!((s.episode_over_floor - 2.4).abs() < 1e-9, "{s:?}");
        // The last state's physics floor, half the replay's here: (0.48) / (0.04 + 0.12).
        assert!((s.physics_us_bare_last_state - 40.0).abs() < 1e-9, "{s:?}");
        assert!((s.episode_over_last_state_floor - 3.0).abs() < 1e-9, "{s:?}");
        // The gap per episode: scene 200 ms, render glue 40 ms, the engine's calls 30 ms over the
        // floor's, the step loop's own 10 ms, nothing else.
        let gap: Vec<(&str, f64)> = s.gap_ms.iter().map(|(k, v)| (k.as_str(), (v * 1e6).round() / 1e6)).collect();
        assert_eq!(gap[..4], [("scene", 200.0), ("render", 40.0), ("physics_engine", 30.0), ("physics_glue", 10.0)]);
        assert!(gap[4..].iter().all(|(_, v)| *v == 0.0), "{gap:?}");
        assert_eq!(summarize_bare_engine(&[]), None);
    }

    /// A task's later trials, which edit a kept model, count beside its trial 0, whose first
    /// scene is summarised apart.
    #[test]
    fn later_trials_count_and_trial_zero_is_summarised_apart() {
        let first = sample("a", (0.12, 0.11, 0.08), (0.16, 0.12), 200.0);
        let later = BareEngineSample { trial: 1, ..sample("a", (0.12, 0.11, 0.08), (0.16, 0.12), 0.0) };
        let s = summarize_bare_engine(&[first, later]).unwrap();
        // (0.48 + 0.28) / 0.4 over both, 0.48 / 0.2 over trial 0.
        assert!((s.episode_over_floor - 1.9).abs() < 1e-9, "{s:?}");
        assert!((s.first_trial_over_floor - 2.4).abs() < 1e-9, "{s:?}");
        let only_later = summarize_bare_engine(&[BareEngineSample { trial: 2, ..sample("b", (0.1, 0.1, 0.1), (0.1, 0.1), 0.0) }]).unwrap();
        assert!(only_later.first_trial_over_floor.is_nan());
    }

    #[test]
    fn the_floor_tasks_are_the_planned_ones() {
        let planned = |ids: &[&str]| ids.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(bare_engine_tasks(&planned(&["mug-putdown", "laptop-open", "safe-open"])), ["safe-open", "mug-putdown"]);
        assert_eq!(bare_engine_tasks(&planned(&["a", "b", "c", "d"])), ["a", "b", "c"]);
        assert!(bare_engine_tasks(&[]).is_empty());
    }
}

//! One episode, as named steps. `run_episode` builds the trial's scene, runs the scripted grasp
//! phase (`grasp_phase.rs`), then the closed loop, one policy step at a time, until success,
//! failure or the budget:
//!
//! | step      | file         | what it does                                                        |
//! |-----------|--------------|---------------------------------------------------------------------|
//! | `observe` | `observe.rs` | render, back-project, clean and cap the cloud, pick the query points |
//! | `predict` | `predict.rs` | the model's flow for the query points, and the oracle's reference   |
//! | `plan`    | `plan.rs`    | the flow, aligned by Kabsch, as TCP targets in the robot's frame    |
//! | `execute` | `execute.rs` | the controller's motion to each target, then a settle               |
//! | `judge`   | `judge.rs`   | hold check, release and settle (`task_kind.rs`), verdict, checks    |
//!
//! Each step returns `Result<_, Ending>`: `Err` ends the episode (`ending.rs`). A `Recorder`
//! (`recorder.rs`) watches the episode (filming); what it ends as is written by `result.rs`, with
//! its per-stage timings (`stages.rs`) and, for a study, its engine work (`engine_counts.rs`).
//!
//! The layer is one episode in this process, below the driver that runs many (`run`): which tasks
//! a backend cannot run (`unsupported.rs`), a filmed episode (`rollout_video.rs`, `flowbench
//! render` and a worker's videos) and an episode up to its first model call (`first_call.rs`,
//! `flowbench observe`) sit here too.

mod ending;
pub mod engine_counts;
mod execute;
pub mod first_call;
pub mod grasp_phase;
mod judge;
pub mod observe;
mod plan;
mod predict;
pub mod recorder;
pub mod release;
pub mod result;
pub mod rollout_video;
pub mod stages;
pub mod task_kind;
pub mod unsupported;

use std::collections::HashSet;

use nalgebra::Isometry3;

use self::ending::Ending;
use self::grasp_phase::{grasp_phase, Grasped};
use self::recorder::{NoRecorder, RecordedEngine, Recorder};
use self::result::{EpisodeResult, Tally};
use self::task_kind::{task_kind, TaskKind};
use crate::config::Config;
use crate::control::controller::Controller;
use crate::control::kinematics::Kinematics;
use crate::flow::FlowPredictor;
use crate::judge::failure::FailureLabel;
use crate::judge::state::ReleaseState;
use crate::scene::{build_trial, TrialScene};
use crate::sim::measure::PartStart;
use crate::sim::{self, labels_of, Step};
use crate::spec::load::Tasks;
use crate::spec::seed::{splitmix64, trial_seed, SeedRng};
use crate::spec::task::{ObjectSpec, SceneSpec, TaskSpec};

/// Everything one episode needs; the model and the kinematics live as long as the worker.
pub struct EpisodeSpec<'a> {
    pub cfg: &'a Config,
    pub task: &'a TaskSpec,
    pub object: &'a ObjectSpec,
    pub scene: &'a SceneSpec,
    pub trial: u32,
    pub seed: u64,
}

impl<'a> EpisodeSpec<'a> {
    /// Trial `trial` of task `task_id` in `tasks`, seeded from `cfg.run.seed`; `None` for a
    /// task the file does not have.
    pub fn of(cfg: &'a Config, tasks: &'a Tasks, task_id: &str, trial: u32) -> Option<Self> {
        let task = tasks.task(task_id)?;
        Some(EpisodeSpec {
            cfg,
            task,
            object: tasks.object(&task.object).expect("validated: the task's object exists"),
            scene: tasks.scene(&task.scene).expect("validated: the task's scene exists"),
            trial,
            seed: trial_seed(cfg.run.seed, task_id, trial),
        })
    }

    /// The trial's scene, as the episode builds it.
    pub fn trial_scene(&self) -> TrialScene {
        build_trial(self.task, self.object, self.scene, &self.cfg.camera, self.seed)
    }
}

/// Runs one episode to its end. Never panics on a bad model or bad physics: those become labels.
pub fn run_episode(spec: &EpisodeSpec<'_>, kin: &Kinematics, model: &mut dyn FlowPredictor) -> EpisodeResult {
    run_episode_recorded(spec, kin, model, &mut NoRecorder)
}

/// `run_episode` with `recorder` watching (see `Recorder`): a recorder that only watches (a
/// film) leaves the episode as `run_episode` runs it.
pub fn run_episode_recorded(
    spec: &EpisodeSpec<'_>,
    kin: &Kinematics,
    model: &mut dyn FlowPredictor,
    recorder: &mut dyn Recorder,
) -> EpisodeResult {
    let mut tally = Tally::start(spec, model.info().name, kin);
    let trial = spec.trial_scene();
    let opened = tally.stages.time("scene", || sim::open(spec.cfg.run.backend, &trial.desc, &spec.cfg.sim));
    let mut engine = match opened {
        Ok(inner) => RecordedEngine { inner, recorder },
        Err(e) => return tally.no_scene(e),
    };
    match grasp_phase(spec, kin, &mut engine, &trial, &mut tally.record) {
        Ok(grasped) => Episode::new(spec, kin, model, engine, trial, grasped, tally).run(),
        Err(ending) => finish(engine, tally, ending, kin),
    }
}

/// The recorder's last look, then the record.
fn finish(mut engine: RecordedEngine<'_>, tally: Tally, ending: Ending, kin: &Kinematics) -> EpisodeResult {
    engine.recorder.episode_ended(engine.inner.as_mut());
    tally.finish(engine, ending, kin)
}

/// A running episode after its grasp phase: the engine (with its recorder), the controller, the
/// model, and what the loop keeps between steps.
pub struct Episode<'a> {
    spec: &'a EpisodeSpec<'a>,
    kin: &'a Kinematics,
    model: &'a mut dyn FlowPredictor,
    engine: RecordedEngine<'a>,
    ctl: Box<dyn Controller + 'a>,
    trial: TrialScene,
    /// What the loop does for this kind of task besides the five steps.
    kind: TaskKind,
    /// The part at the trial's start, the reference of every measure.
    start: PartStart,
    /// Where the fingers closed in the grasp phase (see `release::is_held`).
    grip_m: f64,
    release: ReleaseState,
    ik_failures: u32,
    /// Policy steps in a row without query points.
    empty_queries: u32,
    camera: Isometry3<f64>,
    /// The instructed object's segmentation labels (the query points' source).
    object_labels: HashSet<i32>,
    /// The moving part's labels (the reference's `on_part`).
    moving_labels: HashSet<i32>,
    /// Sim time when the closed loop started.
    t0: f64,
    tally: Tally,
}

impl<'a> Episode<'a> {
    fn new(
        spec: &'a EpisodeSpec<'a>,
        kin: &'a Kinematics,
        model: &'a mut dyn FlowPredictor,
        engine: RecordedEngine<'a>,
        trial: TrialScene,
        grasped: Grasped<'a>,
        tally: Tally,
    ) -> Self {
        engine.recorder.loop_started();
        let t0 = engine.time();
        let object_labels = labels_of(&engine, &trial.object_bodies);
        let moving_labels = labels_of(&engine, &trial.moving_bodies);
        Episode {
            spec,
            kin,
            model,
            ctl: grasped.ctl,
            camera: trial.desc.camera.pose_optical,
            kind: task_kind(spec.task.action),
            start: grasped.start,
            grip_m: grasped.grip_m,
            release: ReleaseState::default(),
            ik_failures: 0,
            empty_queries: 0,
            object_labels,
            moving_labels,
            t0,
            engine,
            trial,
            tally,
        }
    }

    /// The closed loop until the episode ends, then its result.
    fn run(mut self) -> EpisodeResult {
        let ending = self.steps().err().unwrap_or_else(|| {
            Ending::fail(FailureLabel::Timeout, format!("{} policy steps without success", self.spec.task.budget.steps))
        });
        finish(self.engine, self.tally, ending, self.kin)
    }

    /// Every policy step of the budget; `Err` with the ending as soon as the episode ends.
    fn steps(&mut self) -> Result<(), Ending> {
        for step in 1..=self.spec.task.budget.steps {
            self.step(step)?;
        }
        Ok(())
    }

    /// One policy step: observe → predict → plan → execute → judge (a step without query points
    /// holds the arm instead of predicting).
    fn step(&mut self, step: u32) -> Result<(), Ending> {
        self.tally.record.steps = step;
        let limit_s = self.spec.cfg.run.wall_timeout_s;
        if self.tally.wall.elapsed().as_secs_f64() > limit_s {
            return Err(Ending::fail(FailureLabel::TimeoutWall, format!("over {limit_s} s of wall time")));
        }
        let rng = SeedRng::new(splitmix64(self.spec.seed ^ u64::from(step)));
        let obs = self.observe(&rng)?;
        if obs.query.is_empty() {
            self.hold_without_queries(obs.shortfall)?;
        } else {
            self.empty_queries = 0;
            let flow = self.predict(&obs, step, &rng)?;
            let targets = self.plan(&flow, &obs)?;
            self.execute(&targets)?;
        }
        self.judge()
    }
}

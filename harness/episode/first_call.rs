//! What a model is handed at an episode's first prediction, and the oracle's flow for the same
//! points (`flowbench observe`, the Python API's `flowbench.observe`), so a model can be debugged
//! on the real inputs before a run.
//!
//! The episode itself runs, up to that call, with a stand-in model (`Capture`) that declares
//! every input (`Wants`), keeps a copy of what it is handed and ends the episode there. Taking
//! the copy from the episode's own code path, rather than observing the scene again beside it,
//! is what makes it the same arrays a real model's first call gets: the grasp phase, any steps
//! without query points before it, and every seeded draw are the episode's.

use std::path::{Path, PathBuf};

use super::unsupported::unsupported_tasks;
use super::{run_episode, EpisodeSpec};
use crate::config::Config;
use crate::control::kinematics::Kinematics;
use crate::flow::wire::{query_buffer, scene_buffer, Extras, WireCamera};
use crate::flow::{Flow, FlowError, FlowInput, FlowPredictor, ModelInfo, Oracle, Wants};
use crate::results::npz::{plain, string, write_npz};
use crate::spec::load::Tasks;
use crate::spec::seed::trial_seed;

/// The message the stand-in model ends its episode with.
const STOP: &str = "flowbench observe: stopped at the first model call";

/// The first model call of an episode: which episode and step, its inputs, and the oracle's flow
/// for its query points.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstCall {
    pub task: String,
    pub trial: u32,
    /// The episode's seed (`trial_seed` of run.seed, the task and the trial).
    pub episode_seed: u64,
    /// The policy step of the call: 1, unless steps without query points came first.
    pub step: u32,
    pub inputs: Inputs,
    /// The oracle's flow for the query points, the reference a run scores ADE/FDE against.
    pub oracle: Flow,
}

/// A call's inputs, as a plugin that wants every input gets them.
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    /// (N_s, 6) float32, XYZ then RGB per point.
    pub scene: Vec<f32>,
    /// (N_q, 3) float64.
    pub query: Vec<f64>,
    pub instruction: String,
    pub horizon: usize,
    /// The seed of the model's `rng` for this call.
    pub seed: u64,
    pub camera: WireCamera,
    /// (H, W) float32, metres, 0 where the cloud takes no point.
    pub depth: Vec<f32>,
    /// (H, W, 3) uint8; `None` when the scan rendered no colour (`needs_rgb` false).
    pub rgb: Option<Vec<u8>>,
    /// (N_q, 2) float64, the (u, v) of each query point.
    pub query_pixels: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum FirstCallError {
    #[error("unknown task `{0}`; `flowbench list` shows the task ids")]
    UnknownTask(String),
    #[error("--task {task} needs {what}, which the {backend} backend does not model")]
    Unsupported { task: String, what: &'static str, backend: String },
    #[error("the robot model: {0}")]
    Kinematics(String),
    #[error("{task} #{trial} ended before its first model call, at step {steps}: {reason}")]
    NoCall { task: String, trial: u32, steps: u32, reason: String },
    #[error("cannot write {}: {error}", path.display())]
    Write { path: PathBuf, error: std::io::Error },
}

/// The stand-in model: wants every input, reads simulator truth only to compute the oracle's
/// flow, and ends the episode at its first call.
struct Capture {
    needs_rgb: bool,
    got: Option<(Inputs, Flow)>,
}

impl FlowPredictor for Capture {
    fn info(&self) -> ModelInfo {
        let wants = Wants { camera: true, rgbd: true, pixels: true };
        ModelInfo { needs_rgb: self.needs_rgb, needs_privileged: true, wants, ..ModelInfo::named("observe") }
    }
    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        let camera = input.camera.ok_or_else(|| FlowError::model("an episode's step has a camera"))?;
        let oracle = Oracle::new().predict(input)?.remove(0);
        let extras = Extras::of(self.info().wants, input);
        let inputs = Inputs {
            scene: scene_buffer(input.scene),
            query: query_buffer(input.query),
            instruction: input.instruction.to_string(),
            horizon: input.horizon,
            seed: input.seed,
            camera: WireCamera::of(camera),
            depth: extras.depth.unwrap_or_default(),
            rgb: extras.rgb,
            query_pixels: extras.query_pixels.unwrap_or_default(),
        };
        self.got = Some((inputs, oracle));
        Err(FlowError::model(STOP))
    }
}

/// The first model call of trial `trial` of `task_id` under `cfg` (its backend, controller,
/// observation settings and run.seed), for a model whose `needs_rgb` is `needs_rgb`.
pub fn first_call(cfg: &Config, tasks: &Tasks, task_id: &str, trial: u32, needs_rgb: bool) -> Result<FirstCall, FirstCallError> {
    let spec = EpisodeSpec::of(cfg, tasks, task_id, trial).ok_or_else(|| FirstCallError::UnknownTask(task_id.to_string()))?;
    if let Some((_, what)) = unsupported_tasks(tasks, &[task_id.to_string()], cfg).into_iter().next() {
        return Err(FirstCallError::Unsupported { task: task_id.to_string(), what, backend: cfg.run.backend.to_string() });
    }
    let xml = crate::sim::robot_mjcf().map_err(|e| FirstCallError::Kinematics(e.to_string()))?;
    let kin = Kinematics::from_mjcf(xml).map_err(|e| FirstCallError::Kinematics(e.to_string()))?;
    let mut capture = Capture { needs_rgb, got: None };
    let record = run_episode(&spec, &kin, &mut capture).record;
    let Some((inputs, oracle)) = capture.got else {
        let label = record.failure.map(|f| f.as_str().to_string()).unwrap_or_else(|| "success".into());
        let reason = record.message.map(|m| format!("{label}: {m}")).unwrap_or(label);
        return Err(FirstCallError::NoCall { task: task_id.to_string(), trial, steps: record.steps, reason });
    };
    Ok(FirstCall {
        task: task_id.to_string(),
        trial,
        episode_seed: trial_seed(cfg.run.seed, task_id, trial),
        step: record.steps,
        inputs,
        oracle,
    })
}

/// Writes `call` to `path` as an npz (docs/python.md, "observe", lists the arrays).
pub fn write_first_call(path: &Path, call: &FirstCall) -> Result<(), FirstCallError> {
    let i = &call.inputs;
    let (n, t1) = (i.query.len() / 3, i.horizon + 1);
    let (w, h) = (i.camera.width, i.camera.height);
    let c = &i.camera;
    write_npz(path, |z| {
        string(z, "task", &call.task)?;
        plain(z, "trial", &[], [call.trial])?;
        plain(z, "episode_seed", &[], [call.episode_seed])?;
        plain(z, "step", &[], [call.step])?;
        plain(z, "scene", &[i.scene.len() / 6, 6], i.scene.iter().copied())?;
        plain(z, "query", &[n, 3], i.query.iter().copied())?;
        string(z, "instruction", &i.instruction)?;
        plain(z, "horizon", &[], [i.horizon as i64])?;
        plain(z, "seed", &[], [i.seed])?;
        plain(z, "intrinsics", &[3, 3], c.intrinsics.iter().flatten().copied())?;
        plain(z, "image_size", &[2], [w as i64, h as i64])?;
        plain(z, "camera_pose", &[4, 4], c.pose.iter().flatten().copied())?;
        plain(z, "gravity", &[3], c.gravity)?;
        plain(z, "depth", &[h, w], i.depth.iter().copied())?;
        if let Some(rgb) = &i.rgb {
            plain(z, "rgb", &[h, w, 3], rgb.iter().copied())?;
        }
        plain(z, "query_pixels", &[n, 2], i.query_pixels.iter().copied())?;
        let flow = call.oracle.tracks.iter().flatten().flat_map(|p| [p.x, p.y, p.z]);
        plain(z, "oracle_flow", &[n, t1, 3], flow)
    })
    .map_err(|error| FirstCallError::Write { path: path.to_path_buf(), error })
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

    use super::*;
    use crate::flow::{Privileged, StepCamera};
    use crate::observe::{Cloud, Intrinsics};

    /// The stand-in copies every input a plugin that wants them all gets, computes the oracle's
    /// flow from the privileged state, and ends the episode with its own message.
    #[test]
    fn the_capture_keeps_the_calls_inputs_and_the_oracles_flow_and_stops() {
        let cloud = Cloud {
            points: vec![Point3::new(0.1, 0.0, 1.0), Point3::new(0.0, 0.1, 1.2)],
            colors: vec![[1.0, 0.5, 0.0], [0.0, 0.0, 1.0]],
            labels: vec![1, 2],
        };
        let query = [cloud.points[0]];
        let k = Intrinsics::from_fovy(4, 3, 45.0);
        let depth = vec![0.5f32; 12];
        let rgb = vec![7u8; 36];
        let camera = StepCamera { intrinsics: k, pose: Isometry3::identity(), depth: Some(&depth), rgb: Some(&rgb) };
        let slide = Isometry3::from_parts(Translation3::new(0.01, 0.0, 0.0), UnitQuaternion::identity());
        let privileged = Privileged {
            increments_world: vec![Isometry3::identity(), slide, slide * slide],
            camera_pose: Isometry3::identity(),
            on_part: vec![true],
        };
        let input = FlowInput {
            scene: &cloud,
            query: &query,
            instruction: "open Safe",
            horizon: 2,
            seed: 42,
            privileged: Some(&privileged),
            camera: Some(&camera),
        };
        let mut capture = Capture { needs_rgb: true, got: None };
        let e = capture.predict(&input).unwrap_err().to_string();
        assert!(e.contains(STOP), "{e}");
        let (got, oracle) = capture.got.unwrap();
        assert_eq!(got.scene, [0.1, 0.0, 1.0, 1.0, 0.5, 0.0, 0.0, 0.1, 1.2, 0.0, 0.0, 1.0]);
        assert_eq!((got.query, got.instruction.as_str(), got.horizon, got.seed), (vec![0.1, 0.0, 1.0], "open Safe", 2, 42));
        assert_eq!((got.camera.width, got.camera.height), (4, 3));
        assert_eq!((&got.depth, &got.rgb), (&depth, &Some(rgb.clone())));
        let px = k.pixel(&query[0]);
        assert_eq!(got.query_pixels, vec![px.x, px.y]);
        assert_eq!(oracle, Oracle::new().predict(&input).unwrap().remove(0));
        assert!(oracle.tracks[0][2].x > query[0].x, "the part's slide moves the point: {oracle:?}");
    }
}

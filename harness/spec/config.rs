//! The global config tree (flowbench.yaml), with `--config FILE` and `--set key.path=value`
//! overrides merged as JSON values before the typed, validated parse.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::model::ModelSpec;
use super::task::TaskFile;
use crate::observe::query::QueryConfig;
use crate::observe::robot_mask::RobotMaskConfig;
use crate::policy::PolicyConfig;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub run: RunConfig,
    pub camera: CameraConfig,
    pub observe: ObserveConfig,
    pub flow: FlowConfig,
    pub policy: PolicyConfig,
    pub control: ControlConfig,
    /// Rollout videos (`flowbench render`, `run.videos`): they never change an episode.
    #[serde(default)]
    pub video: VideoConfig,
    /// The resolved definitions of the run's tasks (their tasks-file entries with the objects
    /// and scenes they use, in the tasks file's schema). Never set in flowbench.yaml: the run
    /// plan writes them into `config.json` (`run::runner::RunPlan`), so that its hashes cover
    /// the thresholds, masses, step sizes and budgets, and the workers run exactly these. Absent
    /// in runs recorded before they were.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task_definitions: Option<TaskFile>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    pub backend: String,
    pub model: ModelSpec,
    pub trials: u32,
    pub seed: u64,
    pub tasks_file: PathBuf,
    /// The task ids to run, in order (`--tasks`); `None`: every task of the tasks file. Part of
    /// the config so that `--resume` rebuilds the same plan from `config.json`.
    #[serde(default)]
    pub tasks: Option<Vec<String>>,
    /// Per-episode wall-clock limit: the episode checks it between policy steps, and the
    /// worker's supervisor kills a worker that has not answered soon after it (`timeout_wall`).
    pub wall_timeout_s: f64,
    /// Also write every policy step's query points and acted-on flow to `flows.jsonl`.
    pub record_flows: bool,
    /// Which episodes also get a rollout video in `DIR/videos/` (`--videos`).
    #[serde(default)]
    pub videos: VideoSelect,
    /// Where the episodes run (`--executor`). How a run is carried out, not what it evaluates:
    /// left out of `config.json` and its hash, like `--jobs` (see [`EXECUTION_KEYS`]).
    #[serde(default)]
    pub executor: ExecutorKind,
    /// The Ray cluster for `executor: ray` (`--ray-address`); `None`: `RAY_ADDRESS`, else the
    /// cluster started on this machine.
    #[serde(default)]
    pub ray_address: Option<String>,
}

/// The episodes of a run that get a video: each chosen one is re-run with frame capture, so
/// `none` and the successes under `failures` cost nothing.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum VideoSelect {
    #[default]
    None,
    Failures,
    All,
}

impl VideoSelect {
    /// Whether an episode that ended this way gets a video.
    pub fn wants(self, success: bool) -> bool {
        match self {
            VideoSelect::None => false,
            VideoSelect::Failures => !success,
            VideoSelect::All => true,
        }
    }
}

/// The rollout video: a fixed third-person viewer camera, its image size and the sim-time frame
/// rate, and whether the query points, the flow and the planned TCP path are drawn in.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VideoConfig {
    pub width: usize,
    pub height: usize,
    /// Frames per second of simulated time (also the GIF's playback rate).
    pub fps: f64,
    pub overlay: bool,
    pub camera: ViewerCameraConfig,
}

/// Where the viewer camera stands and what it looks at (robot base frame), with world z up.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ViewerCameraConfig {
    pub position_m: [f64; 3],
    pub look_at_m: [f64; 3],
    pub fovy_deg: f64,
}

impl Default for VideoConfig {
    /// flowbench.yaml's values, for configs saved before videos existed.
    fn default() -> Self {
        Self {
            width: 320,
            height: 240,
            fps: 10.0,
            overlay: true,
            camera: ViewerCameraConfig { position_m: [1.25, -0.8, 0.75], look_at_m: [0.45, 0.05, 0.25], fovy_deg: 45.0 },
        }
    }
}

/// The `run` keys that say how a run is carried out: never part of a run's recorded config, so a
/// run resumes on another executor and a Ray run and a local one compare as one evaluation.
pub const EXECUTION_KEYS: [&str; 2] = ["executor", "ray_address"];

/// Where a run's episodes run: `local` worker processes (`--jobs`) or tasks on a Ray cluster.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ExecutorKind {
    #[default]
    Local,
    Ray,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    pub position_m: [f64; 3],
    pub quat_wxyz: [f64; 4],
    pub width: usize,
    pub height: usize,
    pub fovy_deg: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObserveConfig {
    pub voxel_m: f64,
    pub max_points: usize,
    pub min_depth_m: f64,
    pub max_depth_m: f64,
    /// The workspace box in the robot base frame, `[[x0, x1], [y0, y1], [z0, z1]]`.
    pub workspace_m: [[f64; 2]; 3],
    pub remove_robot: bool,
    /// Segmentation errors of the robot mask that `remove_robot` uses (no effect without it).
    /// Defaulted, so a run's config.json from before the knob still resumes.
    #[serde(default)]
    pub robot_mask: RobotMaskConfig,
    /// RealSense-like depth noise: σ(z) = depth_noise_m · z², so the σ at 1 m, metres.
    #[serde(default)]
    pub depth_noise_m: f64,
    pub query: QueryConfig,
    pub max_empty_queries: u32,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FlowConfig {
    pub horizon: usize,
    /// How one flow is chosen when a model returns M samples.
    pub sample_select: SampleSelect,
    /// A model server's reply, or a sealed plugin's, must arrive within this many seconds (else
    /// `model_error`).
    pub server_timeout_s: f64,
    /// Where a Python plugin runs. Defaulted, so a run's config.json from before the knob resumes.
    #[serde(default)]
    pub isolation: Isolation,
}

/// Where a Python plugin (`python:…`) runs: `process`, sealed in a child process of its worker
/// that sees only the model's inputs; or `in_process`, in the worker's own interpreter beside the
/// simulator, for debugging (the run's provenance says so: `model_in_process`).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Isolation {
    #[default]
    Process,
    InProcess,
}

/// The rule that picks the flow the policy acts on from M samples.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SampleSelect {
    /// The sample with the largest mean path length (the official code's rule).
    Longest,
    /// The point-wise mean of the samples.
    Mean,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControlConfig {
    /// How the arm tracks the plan's TCP targets: joint tracking or robosuite's OSC (docs/controllers.md).
    pub controller: ControllerKind,
    pub physics_dt_s: f64,
    pub control_hz: f64,
    pub settle_s: f64,
    pub limit_scale: f64,
    pub kp: [f64; 7],
    pub kd: [f64; 7],
    pub ik: IkConfig,
    pub grasp: GraspConfig,
}

/// The controller that executes a plan: `joint` (Pinocchio IK, Ruckig joint segments, joint
/// impedance) or `osc` (Ruckig Cartesian segments tracked by robosuite's operational-space
/// controller; MuJoCo only).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    Joint,
    Osc,
}

impl ControllerKind {
    /// The config value (`joint`, `osc`).
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Joint => "joint",
            ControllerKind::Osc => "osc",
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IkConfig {
    pub tol_m: f64,
    pub tol_deg: f64,
    pub max_iters: u32,
    pub damping: f64,
    pub max_failures: u32,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ConfigSearch {
    IdealPath,
    Nearest,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GraspConfig {
    pub config_search: ConfigSearch,
    /// IK seeds always tried (each with the hand in both orientations).
    pub seeds: u32,
    /// `ideal_path` goes on drawing seeds, up to this many, while no feasible configuration
    /// keeps the arm out of the camera's line of sight to the gripper.
    pub max_seeds: u32,
}

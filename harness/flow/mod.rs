//! Flow predictors: the `FlowPredictor` trait, what a model declares of itself (`info.rs`), how
//! it fails (`error.rs`), the validation every prediction passes, the built-in models (`oracle`,
//! `null`, `reversed`), the `noisy` error model, Python plugins (sealed in a child process, in
//! flowbench's venv or the user's own, or in process for debugging), the model-server client,
//! the protocol both speak (`wire.rs`), and the reading of a model's answer (`answer.rs`), its
//! pixels lifted to 3D (`lift.rs`).

pub mod accuracy;
pub mod answer;
pub mod build;
pub mod builtin;
pub mod config;
pub mod error;
pub mod info;
pub mod interpreter;
pub mod lift;
pub mod noisy;
pub mod pipe_message;
pub mod python;
#[cfg(test)]
mod reply_fuzz;
pub mod sealed;
pub mod sealed_check;
mod sealed_process;
pub mod select;
pub mod server;
pub mod validate;
pub mod wire;

use nalgebra::{Isometry3, Point3, Vector3};

use crate::observe::{Cloud, Intrinsics};

pub use build::build_model;
pub use builtin::{NullModel, Oracle};
pub use error::{FlowError, InvalidFlow, LoadError, ModelFailure};
pub use info::{ModelInfo, Wants};
pub use validate::{predict_checked, validate_flow};

/// Predicted flow: `tracks[i][k]` is the position of query point `i` at step `k`, in the camera's
/// OpenCV optical frame (x right, y down, z forward), metres. `tracks[i][0]` is the query point.
#[derive(Debug, Clone, PartialEq)]
pub struct Flow {
    pub tracks: Vec<Vec<Point3<f64>>>,
}

impl Flow {
    /// Number of query points.
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }

    /// Horizon T: the number of future steps (each track holds T + 1 positions).
    pub fn horizon(&self) -> usize {
        self.tracks.first().map_or(0, |t| t.len().saturating_sub(1))
    }

    /// The positions of every point at step `k`.
    pub fn step(&self, k: usize) -> Vec<Point3<f64>> {
        self.tracks.iter().map(|t| t[k]).collect()
    }
}

/// Simulator truth that only the built-in reference models may read (never a plugin): the ideal
/// motion of the moving part over the horizon, and which query points lie on that part.
#[derive(Debug, Clone, PartialEq)]
pub struct Privileged {
    /// World-frame increments T_k of the moving part, k = 0..horizon.
    pub increments_world: Vec<Isometry3<f64>>,
    /// The camera's optical frame in the world.
    pub camera_pose: Isometry3<f64>,
    /// For each query point: does it lie on the moving part (by its segmentation label)?
    pub on_part: Vec<bool>,
}

/// The camera of a policy step: what every model may know about it, and the image it took.
pub struct StepCamera<'a> {
    pub intrinsics: Intrinsics,
    /// The camera's optical frame in the robot base frame.
    pub pose: Isometry3<f64>,
    /// H×W linear depth (z, metres), row 0 at the top, the depth noise included; 0 where the
    /// cloud took no point (no surface, or outside `observe.min_depth_m`..`max_depth_m`).
    /// `None` where there is no image (the offline score: a dataset keeps only the camera).
    pub depth: Option<&'a [f32]>,
    /// H×W×3 colour bytes, when the step rendered colour (the model reads RGB).
    pub rgb: Option<&'a [u8]>,
}

impl StepCamera<'_> {
    /// The direction of gravity in the camera's optical frame (the base frame's z is up).
    pub fn gravity(&self) -> Vector3<f64> {
        self.pose.inverse_transform_vector(&-Vector3::z())
    }

    /// The pixel (u, v) of each point (`Intrinsics::pixel`).
    pub fn pixels(&self, points: &[Point3<f64>]) -> Vec<[f64; 2]> {
        points.iter().map(|p| self.intrinsics.pixel(p)).map(|px| [px.x, px.y]).collect()
    }
}

/// One prediction request: what the paper's model gets, in the camera frame.
pub struct FlowInput<'a> {
    /// The scene cloud (XYZ in `scene.points`, RGB in `scene.colors`).
    pub scene: &'a Cloud,
    pub query: &'a [Point3<f64>],
    pub instruction: &'a str,
    pub horizon: usize,
    /// Seed for any sampling the model does, fixed per (trial, step).
    pub seed: u64,
    pub privileged: Option<&'a Privileged>,
    /// The step's camera and image; `None` where there is no camera.
    pub camera: Option<&'a StepCamera<'a>>,
}

/// A flow model. One instance serves one worker; `predict` is called once per policy step and
/// returns one flow, or M samples for the harness to choose from (`flow.sample_select`).
pub trait FlowPredictor {
    /// What the model declares of itself (`ModelInfo`), read at every step.
    fn info(&self) -> ModelInfo;
    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError>;
}

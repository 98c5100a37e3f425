//! Flow predictors: the `FlowPredictor` trait, the validation every prediction passes, the
//! built-in models (`oracle`, `null`, `reversed`), the `noisy` error model, Python plugins (sealed
//! in a child process, or in process for debugging) and the model-server client.

pub mod accuracy;
pub mod build;
pub mod builtin;
pub mod config;
pub mod exit;
pub mod frame;
pub mod noisy;
pub mod python;
pub mod sealed;
pub mod select;
pub mod server;
pub mod validate;

use nalgebra::{Isometry3, Point3};

use crate::observe::Cloud;

pub use build::build_model;
pub use builtin::{NullModel, Oracle};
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
}

#[derive(Debug, thiserror::Error)]
pub enum FlowError {
    #[error("the model failed: {0}")]
    Model(String),
    #[error("invalid prediction: {0}")]
    Invalid(String),
    #[error("{0}")]
    Load(String),
}

/// A flow model. One instance serves one worker; `predict` is called once per policy step and
/// returns one flow, or M samples for the harness to choose from (`flow.sample_select`).
pub trait FlowPredictor {
    /// The name results are reported under (`oracle`, `null`, …).
    fn name(&self) -> String;
    /// Whether the model reads RGB; the harness skips rendering colour when no model needs it.
    fn needs_rgb(&self) -> bool {
        true
    }
    /// Whether the model is a built-in reference that reads simulator truth.
    fn needs_privileged(&self) -> bool {
        false
    }
    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError>;
}

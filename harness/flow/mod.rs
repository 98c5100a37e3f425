//! Flow predictors: the `FlowPredictor` trait, the prediction's validation, and the built-in
//! models (`oracle`, `null`, `reversed`).

use nalgebra::Point3;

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

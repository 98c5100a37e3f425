//! The rollout video's knobs (`video.*`): image size, frame rate, overlay and the viewer camera.
//! Videos never change an episode.

use serde::{Deserialize, Serialize};

use crate::spec::field::{field_of_view, FieldError};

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
            width: 640,
            height: 480,
            fps: 10.0,
            overlay: true,
            camera: ViewerCameraConfig { position_m: [1.25, -0.8, 0.75], look_at_m: [0.45, 0.05, 0.25], fovy_deg: 45.0 },
        }
    }
}

impl VideoConfig {
    /// The rules serde cannot check; fields relative to `video`.
    pub fn validate(&self) -> Result<(), FieldError> {
        // MuJoCo renders offscreen into a buffer of at least 640×480 (sim/mujoco.rs).
        if !(16..=640).contains(&self.width) {
            return Err(FieldError::new("width", format!("must be in [16, 640], got {}", self.width)));
        }
        if !(16..=480).contains(&self.height) {
            return Err(FieldError::new("height", format!("must be in [16, 480], got {}", self.height)));
        }
        if !(self.fps > 0.0 && self.fps <= 50.0) {
            return Err(FieldError::new("fps", format!("must be in (0, 50] (a GIF's frame delay is at least 20 ms), got {}", self.fps)));
        }
        self.camera.validate().map_err(|e| e.within("camera"))
    }
}

impl ViewerCameraConfig {
    fn validate(&self) -> Result<(), FieldError> {
        if !self.position_m.iter().chain(&self.look_at_m).all(|x| x.is_finite()) {
            return Err(FieldError::new("position_m", "must be finite, as must look_at_m"));
        }
        let d: Vec<f64> = (0..3).map(|i| self.look_at_m[i] - self.position_m[i]).collect();
        let (dist, horizontal) = ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(), (d[0] * d[0] + d[1] * d[1]).sqrt());
        if dist < 1e-3 || horizontal < 1e-3 * dist {
            return Err(FieldError::new("look_at_m", "must differ from position_m and not be straight above or below it (z is up)"));
        }
        field_of_view("fovy_deg", self.fovy_deg)
    }
}

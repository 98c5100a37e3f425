//! The observation camera (`camera.*`): where the trial's scene puts it and what it sees.

use serde::{Deserialize, Serialize};

use crate::spec::field::{field_of_view, FieldError};

/// The largest image side the camera may have (the D455 takes 1280 × 800).
pub const MAX_IMAGE_PX: usize = 4096;

/// The fixed observation camera, in the robot base frame.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    pub position_m: [f64; 3],
    pub quat_wxyz: [f64; 4],
    pub width: usize,
    pub height: usize,
    pub fovy_deg: f64,
}

impl CameraConfig {
    /// The rules serde cannot check; fields relative to `camera`.
    pub fn validate(&self) -> Result<(), FieldError> {
        if !self.position_m.iter().all(|x| x.is_finite()) {
            return Err(FieldError::new("position_m", "must be finite"));
        }
        let norm = self.quat_wxyz.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(norm.is_finite() && (norm - 1.0).abs() <= 0.01) {
            return Err(FieldError::new("quat_wxyz", format!("must be a unit quaternion, got norm {norm}")));
        }
        // Seen in the generated `--set`s' first run (config/load_fuzz.rs): `camera.height=
        // 0x7fffffffffffffff` was accepted, an image no renderer can allocate.
        for (field, px) in [("width", self.width), ("height", self.height)] {
            if !(1..=MAX_IMAGE_PX).contains(&px) {
                return Err(FieldError::new(field, format!("must be in [1, {MAX_IMAGE_PX}] pixels, got {px}")));
            }
        }
        field_of_view("fovy_deg", self.fovy_deg)
    }
}

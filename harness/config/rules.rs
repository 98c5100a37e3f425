//! The config rules: each section's own checks (its layer's `validate`), named from the top of
//! the tree, then the rules that relate sections, asked of the backend's capabilities.

use super::run::VideoSelect;
use super::Config;
use crate::control::config::ControllerKind;
use crate::spec::field::FieldError;

/// The rules serde cannot check, the first broken one with its dotted field.
pub(super) fn validate_config(c: &Config) -> Result<(), FieldError> {
    c.run.validate().map_err(|e| e.within("run"))?;
    c.camera.validate().map_err(|e| e.within("camera"))?;
    c.observe.validate().map_err(|e| e.within("observe"))?;
    c.flow.validate().map_err(|e| e.within("flow"))?;
    c.policy.validate().map_err(|e| e.within("policy"))?;
    let backend = c.run.backend;
    if c.control.controller == ControllerKind::OscRobosuite && !backend.has_robosuite_osc() {
        return Err(FieldError::new(
            "control.controller",
            format!("`osc-robosuite` (robosuite's controller) needs run.backend mujoco, got `{backend}`; `osc` runs on every backend"),
        ));
    }
    c.control.validate().map_err(|e| e.within("control"))?;
    if c.run.videos != VideoSelect::None && !backend.renders_views() {
        return Err(FieldError::new("run.videos", format!("videos need run.backend mujoco (viewer-camera rendering), got `{backend}`")));
    }
    c.video.validate().map_err(|e| e.within("video"))?;
    c.sim.validate().map_err(|e| e.within("sim"))
}

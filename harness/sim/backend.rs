//! The physics backends this build can run, and what each can model: the config rules and the
//! run plan ask a backend's capabilities instead of comparing its name.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A physics backend (`run.backend`), spelled in the config and the results as `mujoco` or
/// `sapien` (docs/backends.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    Mujoco,
    Sapien,
}

impl Backend {
    /// Every backend, in the order the docs and the error messages list them.
    pub const ALL: [Backend; 2] = [Backend::Mujoco, Backend::Sapien];

    /// The name the config and the results spell (the serde name).
    pub fn as_str(self) -> &'static str {
        match self {
            Backend::Mujoco => "mujoco",
            Backend::Sapien => "sapien",
        }
    }

    /// Whether it simulates cloth (a MuJoCo flex); SAPIEN has no cloth simulation.
    pub fn models_cloth(self) -> bool {
        self == Backend::Mujoco
    }

    /// Whether it renders viewer cameras (`Render::render_view`), which rollout videos need.
    pub fn renders_views(self) -> bool {
        self == Backend::Mujoco
    }

    /// Whether it has robosuite's operational-space controller (`control.controller:
    /// osc-robosuite`), which drives a MuJoCo model. The native `osc` runs on every backend.
    pub fn has_robosuite_osc(self) -> bool {
        self == Backend::Mujoco
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A name no backend has.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown backend `{0}` (backends: mujoco, sapien)")]
pub struct UnknownBackend(pub String);

impl FromStr for Backend {
    type Err = UnknownBackend;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Backend::ALL.into_iter().find(|b| b.as_str() == name).ok_or_else(|| UnknownBackend(name.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_serde_names_and_parse_back() {
        for b in Backend::ALL {
            assert_eq!(serde_json::to_value(b).unwrap(), serde_json::json!(b.as_str()));
            assert_eq!(b.as_str().parse::<Backend>(), Ok(b));
            assert_eq!(b.to_string(), b.as_str());
        }
        assert_eq!("gazebo".parse::<Backend>(), Err(UnknownBackend("gazebo".into())));
        assert!(serde_json::from_value::<Backend>(serde_json::json!("MuJoCo")).is_err());
    }

    #[test]
    fn only_mujoco_has_cloth_viewer_cameras_and_robosuite_osc() {
        assert!(Backend::Mujoco.models_cloth() && Backend::Mujoco.renders_views() && Backend::Mujoco.has_robosuite_osc());
        assert!(!Backend::Sapien.models_cloth() && !Backend::Sapien.renders_views() && !Backend::Sapien.has_robosuite_osc());
    }
}

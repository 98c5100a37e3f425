//! The controller's knobs (`control.*`): which controller, its rates and gains, the IK and the
//! grasp-phase search.

use serde::{Deserialize, Serialize};

use crate::spec::field::{at_least_one, non_negative, positive, FieldError};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControlConfig {
    /// How the arm tracks the plan's TCP targets: joint tracking, the native operational-space
    /// controller, or robosuite's (docs/controllers.md).
    pub controller: ControllerKind,
    /// Validated but read by nothing: the engines fix their own physics step. Kept because it is
    /// part of every recorded config.json, so of every committed config hash.
    pub physics_dt_s: f64,
    pub control_hz: f64,
    pub settle_s: f64,
    pub limit_scale: f64,
    pub kp: [f64; 7],
    pub kd: [f64; 7],
    pub ik: IkConfig,
    pub grasp: GraspConfig,
    /// The native OSC's gains (`controller: osc`). Defaulted, and recorded in config.json only
    /// when that controller runs (`config::load`), so a run of another controller hashes as it
    /// did before the knob existed.
    #[serde(default)]
    pub osc: OscConfig,
}

impl ControlConfig {
    /// The rules serde cannot check; fields relative to `control`. Whether the backend has the
    /// controller is the config layer's cross-field rule.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("physics_dt_s", self.physics_dt_s)?;
        positive("control_hz", self.control_hz)?;
        non_negative("settle_s", self.settle_s)?;
        if !(self.limit_scale > 0.0 && self.limit_scale <= 1.0) {
            return Err(FieldError::new("limit_scale", format!("must be in (0, 1], got {}", self.limit_scale)));
        }
        for (name, gains) in [("kp", &self.kp), ("kd", &self.kd)] {
            for (i, g) in gains.iter().enumerate() {
                non_negative(&format!("{name}[{i}]"), *g)?;
            }
        }
        self.ik.validate().map_err(|e| e.within("ik"))?;
        self.grasp.validate().map_err(|e| e.within("grasp"))?;
        self.osc.validate().map_err(|e| e.within("osc"))
    }
}

/// The controller that executes a plan: `joint` (Pinocchio IK, Ruckig joint segments, joint
/// impedance), `osc` (Ruckig Cartesian segments tracked by flowbench's own operational-space law,
/// Deoxys's OSC_POSE, on either engine) or `osc-robosuite` (the same segments tracked by
/// robosuite's OSC; MuJoCo only; what `osc` meant before the native one).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    Joint,
    Osc,
    #[serde(rename = "osc-robosuite")]
    OscRobosuite,
}

impl ControllerKind {
    /// The config value (`joint`, `osc`, `osc-robosuite`).
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Joint => "joint",
            ControllerKind::Osc => "osc",
            ControllerKind::OscRobosuite => "osc-robosuite",
        }
    }
}

/// The native OSC's gains (`control.osc`). The defaults are Deoxys's `osc-pose-controller.yml`
/// (the paper's real robot) and robosuite's nullspace gain; the damping is Deoxys's, 2√kp, not a
/// knob (docs/controllers.md).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OscConfig {
    /// Translational stiffness, 1/s²: the law scales it by the task-space inertia, so it is the
    /// square of the natural frequency whatever the arm's pose.
    pub kp_translation: f64,
    /// Rotational stiffness, 1/s², on Deoxys's orientation error (about half the angle).
    pub kp_rotation: f64,
    /// Added to the mass matrix's diagonal before anything is computed from it, kg·m² per joint.
    pub residual_mass: [f64; 7],
    /// Stiffness of the nullspace pull towards the configuration the controller took over at,
    /// 1/s² (robosuite's form: mass-weighted, critically damped).
    pub posture_kp: f64,
    /// Position and orientation each through its own task-space inertia, as Deoxys and robosuite
    /// do, instead of through the whole one (docs/controllers.md: on robosuite's Panda this lets
    /// the two parts push each other).
    pub decoupled: bool,
}

impl Default for OscConfig {
    fn default() -> Self {
        Self {
            kp_translation: 150.0,
            kp_rotation: 250.0,
            residual_mass: [0.0, 0.0, 0.0, 0.0, 0.1, 0.5, 0.5],
            posture_kp: 10.0,
            decoupled: false,
        }
    }
}

impl OscConfig {
    fn validate(&self) -> Result<(), FieldError> {
        non_negative("kp_translation", self.kp_translation)?;
        non_negative("kp_rotation", self.kp_rotation)?;
        non_negative("posture_kp", self.posture_kp)?;
        for (i, m) in self.residual_mass.iter().enumerate() {
            non_negative(&format!("residual_mass[{i}]"), *m)?;
        }
        Ok(())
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

impl IkConfig {
    fn validate(&self) -> Result<(), FieldError> {
        positive("tol_m", self.tol_m)?;
        positive("tol_deg", self.tol_deg)?;
        at_least_one("max_iters", self.max_iters.into())?;
        non_negative("damping", self.damping)?;
        at_least_one("max_failures", self.max_failures.into())
    }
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

impl GraspConfig {
    fn validate(&self) -> Result<(), FieldError> {
        at_least_one("seeds", self.seeds.into())?;
        if self.max_seeds < self.seeds {
            return Err(FieldError::new("max_seeds", format!("must be at least control.grasp.seeds ({})", self.seeds)));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_fields_are_named_from_control() {
        let base: ControlConfig = serde_saphyr::from_str(
            "{controller: joint, physics_dt_s: 0.002, control_hz: 20, settle_s: 0, limit_scale: 1, kp: [1,1,1,1,1,1,1], \
             kd: [1,1,1,1,1,1,1], ik: {tol_m: 0.001, tol_deg: 1, max_iters: 10, damping: 0, max_failures: 1}, \
             grasp: {config_search: nearest, seeds: 2, max_seeds: 2}}",
        )
        .unwrap();
        assert_eq!(base.validate(), Ok(()));
        let mut c = base.clone();
        c.kd[2] = -1.0;
        assert_eq!(c.validate().unwrap_err().field, "kd[2]");
        let mut c = base.clone();
        c.ik.max_iters = 0;
        assert_eq!(c.validate().unwrap_err(), FieldError::new("ik.max_iters", "must be at least 1"));
        let mut c = base.clone();
        c.grasp.max_seeds = 1;
        assert_eq!(c.validate().unwrap_err().field, "grasp.max_seeds");
        assert_eq!(base.osc, OscConfig::default(), "a config without control.osc gets Deoxys's gains");
        let mut c = base;
        c.osc.residual_mass[6] = -0.5;
        assert_eq!(c.validate().unwrap_err().field, "osc.residual_mass[6]");
    }

    #[test]
    fn controller_names_are_the_config_values() {
        for k in [ControllerKind::Joint, ControllerKind::Osc, ControllerKind::OscRobosuite] {
            assert_eq!(serde_json::to_value(k).unwrap(), serde_json::json!(k.as_str()));
            assert_eq!(serde_json::from_value::<ControllerKind>(serde_json::json!(k.as_str())).unwrap(), k);
        }
        assert!(serde_json::from_value::<ControllerKind>(serde_json::json!("osc_robosuite")).is_err());
    }
}

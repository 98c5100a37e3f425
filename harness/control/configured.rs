//! The controller the config names (`control.controller`), built for one episode.

use super::controller::Controller;
use super::joint::JointController;
use super::kinematics::Kinematics;
use super::osc::OscController;
use super::osc_law::OscGains;
use super::osc_robosuite::RobosuiteOscController;
use crate::control::config::{ControlConfig, ControllerKind};
use crate::sim::{Inspect, SimError};

/// The configured controller, taking over after the grasp phase: the arm was placed at `q_grasp`
/// and holds there.
pub fn controller_for<'a>(
    cfg: &'a ControlConfig,
    kin: &'a Kinematics,
    q_grasp: [f64; 7],
    engine: &dyn Inspect,
) -> Result<Box<dyn Controller + 'a>, SimError> {
    Ok(match cfg.controller {
        ControllerKind::Joint => Box::new(JointController::new(cfg, kin, q_grasp)),
        ControllerKind::Osc => Box::new(OscController::new(cfg, OscGains::from_config(&cfg.osc), engine)?),
        ControllerKind::OscRobosuite => Box::new(RobosuiteOscController::new(cfg, engine)?),
    })
}

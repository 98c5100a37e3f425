//! The `Controller` trait: what executes a plan's TCP targets on the engine, so the episode loop
//! is the same for joint tracking and for operational-space control. The controllers (`joint`,
//! `osc`, `osc_robosuite`) implement it; `configured` picks one.

use nalgebra::Isometry3;

use super::kinematics::{IkResult, KinematicsError};
use super::trajectory::TrajectoryError;
use crate::sim::{Engine, SimError, Step};

#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
}

/// How a move ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Reach {
    /// The segment was executed; the target is the new command.
    Moved,
    /// The target has no IK solution from the current command; nothing moved. Only a controller
    /// that solves IK reports it.
    Unreachable(IkResult),
}

/// Executes TCP targets (base frame) as rest-to-rest segments, each tracked at every physics step.
pub trait Controller {
    /// Moves from the last command to `target` as one rest-to-rest segment.
    fn move_to(&mut self, engine: &mut dyn Engine, target: &Isometry3<f64>) -> Result<Reach, ControlError>;
    /// Holds the last command for `seconds`.
    fn hold(&mut self, engine: &mut dyn Engine, seconds: f64) -> Result<(), SimError>;
}

/// Whole physics steps in `seconds`.
pub(crate) fn steps_for(engine: &dyn Step, seconds: f64) -> usize {
    (seconds / engine.physics_dt()).round().max(0.0) as usize
}

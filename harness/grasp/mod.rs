//! Grasp planning: the scripted grasp phase, standing in for the paper's manual arm
//! positioning. It takes the grasp pose and the ideal TCP path of the task's motion (`pose`),
//! searches IK configurations at the grasp pose for one from which that path stays solvable with
//! the camera's view of the gripper clear (`search`, scored by `sight`), then places the arm there
//! with privileged setters and closes the fingers (`place`). It must not do the task; the episode
//! records how much the task measure moved during it. The kinematics, trajectories and
//! controllers it uses are `control`'s.

mod place;
mod pose;
mod search;
mod sight;

use crate::control::kinematics::KinematicsError;
use crate::sim::SimError;

pub use place::execute_grasp;
pub use pose::{grasp_pose, ideal_tcp_path, steps_to_follow};
pub use search::{search_configuration, GraspPlan};

#[derive(Debug, thiserror::Error)]
pub enum GraspError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error("no IK solution at the grasp pose from {seeds} seeds (best {pos_mm:.1} mm, {rot_deg:.1}°)")]
    Unreachable { seeds: u32, pos_mm: f64, rot_deg: f64 },
}

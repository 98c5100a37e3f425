//! Control: kinematics (Pinocchio), jerk-limited trajectories (Ruckig), joint tracking, and the
//! scripted grasp phase.

pub mod grasp;
pub mod kinematics;
pub mod tracking;
pub mod trajectory;

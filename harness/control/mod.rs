//! Control: kinematics (Pinocchio), jerk-limited trajectories (Ruckig), and the controllers that
//! execute a plan (joint tracking, the native OSC and its law, robosuite's OSC). The grasp phase
//! that uses them to place the arm is `grasp`'s.

pub mod config;
pub mod configured;
pub mod controller;
pub mod joint;
pub mod kinematics;
pub mod osc;
pub mod osc_law;
pub mod osc_robosuite;
pub mod tracking;
pub mod trajectory;

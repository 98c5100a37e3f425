//! Policy layer: turns a predicted flow into gripper motions (weighted Kabsch per step, the 5 cm rule).

pub mod config;
pub mod kabsch;
pub mod kabsch_motion;

pub use kabsch::{weighted_kabsch, KabschError};
pub use kabsch_motion::{plan_from_flow, scale_screw, se3_exp, se3_log, Plan, PlanError, NUMERICAL_ZERO_M};

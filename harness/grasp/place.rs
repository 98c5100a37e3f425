//! Placing the arm at the chosen configuration and closing the fingers, the task held still.

use nalgebra::Isometry3;

use super::GraspPlan;
use crate::control::config::ControlConfig;
use crate::control::controller::steps_for;
use crate::control::tracking::hold;
use crate::scene::{Part, TrialScene};
use crate::sim::{SimError, Stage};

/// How long the grasp phase runs, from placing the arm to the loop's start.
const GRASP_SETTLE_S: f64 = 0.6;

/// What the grasp phase holds while the fingers close, so that closing them neither does nor
/// undoes the task: as a person hands an object over, or steadies a door, until the grip is made.
enum Hold<'a> {
    /// An in-hand object's weight is carried; contacts still move it, so it centres between the
    /// pads. Without this the held car fell free until the grip caught it, 1.0–1.4 cm on SAPIEN.
    Weight(&'a str),
    /// An object on the table stays where it is (re-placed, at rest, after every step).
    Pose(&'a str, Isometry3<f64>),
    /// A part's joint stays at its coordinate, so fingers hitting the handle cannot swing it.
    Joint(&'a str, f64),
    /// The cloth: the assisted grasp attaches it where it lies.
    Nothing,
}

/// How long the fingers get to close on the held object and reach their force.
const CLOSE_S: f64 = 0.3;
/// How long everything then settles with the object let go, before the loop starts.
const SETTLE_S: f64 = GRASP_SETTLE_S - CLOSE_S;

/// Places the arm at `plan.q`, sets the fingers as the grasp asks, holds the task object while
/// they close (`Hold`), then lets it go and lets everything settle with the arm holding still.
/// `in_hand` objects are put between the fingers first (putdown starts with the object held).
pub fn execute_grasp(
    engine: &mut dyn Stage,
    trial: &TrialScene,
    plan: &GraspPlan,
    in_hand_object: Option<(&str, Isometry3<f64>)>,
    cfg: &ControlConfig,
) -> Result<(), SimError> {
    engine.set_arm(&plan.q)?;
    if let Some((body, pose)) = in_hand_object {
        engine.set_free_pose(body, &pose)?;
    }
    engine.set_fingers(Some(trial.grasp.start_opening_m), trial.grasp.fingers)?;
    if !trial.grasp.attach.is_empty() {
        engine.set_attached(&trial.grasp.attach, true)?;
    }
    let held = match (&trial.part, in_hand_object) {
        (Part::Free { .. }, Some((body, _))) => Hold::Weight(body),
        (Part::Free { body, .. }, None) => Hold::Pose(body, engine.body_pose(body)?),
        (Part::Revolute { joint, .. } | Part::Prismatic { joint, .. }, _) => Hold::Joint(joint, engine.joint_q(joint)?),
        (Part::Cloth { .. }, _) => Hold::Nothing,
    };
    if let Hold::Weight(body) = held {
        engine.set_weightless(body, true)?;
    }
    let dt = engine.physics_dt();
    for _ in 0..steps_for(engine, CLOSE_S) {
        hold(engine, &plan.q, dt, cfg)?;
        match held {
            Hold::Pose(body, pose) => engine.set_free_pose(body, &pose)?,
            Hold::Joint(joint, q) => engine.set_joint(joint, q)?,
            Hold::Weight(_) | Hold::Nothing => {}
        }
    }
    if let Hold::Weight(body) = held {
        engine.set_weightless(body, false)?;
    }
    hold(engine, &plan.q, SETTLE_S, cfg)
}

//! A trial's task object put in its drawn initial state, on any engine. The episode's grasp phase
//! starts from it, and the dataset's clips return to it before each pose, so both begin where an
//! evaluation does.

use nalgebra::Isometry3;

use super::{SimError, Stage};
use crate::scene::{Part, TrialScene};

/// putdown: the held object's body and its pose in the hand.
pub type HeldObject = (String, Isometry3<f64>);

/// Puts the task object in the trial's initial state: an articulated part at its drawn
/// coordinate, a putdown object at its drawn height. Returns, for putdown, the held object's body
/// and pose.
pub fn set_initial_state(engine: &mut dyn Stage, trial: &TrialScene) -> Result<Option<HeldObject>, SimError> {
    if let Some((joint, q)) = &trial.initial.joint {
        engine.set_joint(joint, *q)?;
    }
    Ok(match (&trial.part, trial.initial.held_height_m) {
        (Part::Free { body, .. }, Some(h)) => {
            let pose = Isometry3::translation(0.0, 0.0, h) * engine.body_pose(body)?;
            engine.set_free_pose(body, &pose)?;
            Some((body.clone(), pose))
        }
        _ => None,
    })
}

//! Where the grasp is and where the task's motion would take the TCP from it.

use nalgebra::Isometry3;

use crate::scene::motion::{ideal_increments, PartState};
use crate::scene::Grasp;
use crate::sim::{Inspect, SimError};
use crate::spec::task::{Action, Criterion, Motion, TaskSpec};

/// At most this many flow steps of ideal motion are checked for reachability.
const MAX_PATH_STEPS: usize = 60;

/// How many flow steps of ideal motion the arm must be able to follow: up to the success
/// threshold plus one policy step of overshoot for the unbounded motions (lifting, pushing,
/// opening towards a far limit); bounded motions (closing, sliding, lowering, folding) end by
/// themselves.
pub fn steps_to_follow(task: &TaskSpec, plan_step: usize) -> usize {
    let n = match (&task.success, &task.motion) {
        (Criterion::Lifted { min_m }, Motion::Lift { step_m }) | (Criterion::Pushed { min_m }, Motion::Push { step_m }) => {
            (min_m / step_m).ceil() as usize
        }
        (Criterion::RevoluteOpen { min_deg }, Motion::Rotate { step_deg }) => (min_deg / step_deg).ceil() as usize,
        _ => return MAX_PATH_STEPS,
    };
    (n + plan_step).min(MAX_PATH_STEPS)
}

/// The TCP pose the grasp asks for, from the engine's current state of the grasped body.
pub fn grasp_pose(engine: &dyn Inspect, grasp: &Grasp) -> Result<Isometry3<f64>, SimError> {
    let body = engine.body_pose(&grasp.body)?;
    Ok(if grasp.position_only {
        Isometry3::from_parts((body.translation.vector + grasp.tcp_in_body.translation.vector).into(), grasp.tcp_in_body.rotation)
    } else {
        body * grasp.tcp_in_body
    })
}

/// TCP poses along the ideal motion, starting at `start_tcp` (X_{k+1} = T_k · X_k), for at most
/// `steps` flow steps.
pub fn ideal_tcp_path(start_tcp: &Isometry3<f64>, motion: &Motion, action: Action, state: &PartState, steps: usize) -> Vec<Isometry3<f64>> {
    let mut path = vec![*start_tcp];
    let mut x = *start_tcp;
    for t in ideal_increments(motion, action, state, steps) {
        if t.translation.vector.norm() < 1e-6 && t.rotation.angle() < 1e-6 {
            break;
        }
        x = t * x;
        path.push(x);
    }
    path
}

//! Posing a view of a built scene, kinematically: the task's part carried a seeded progress along
//! its ideal motion (a joint set, a free body moved, the cloth folded like a page), then the
//! embodiment put at the grasp TCP.

use nalgebra::{Isometry3, Point3};

use super::{ClipError, Embodiment, SceneRequest};
use crate::control::kinematics::Kinematics;
use crate::grasp::search_configuration;
use crate::scene::hand_proxy::HAND_PROXY_BODY;
use crate::scene::motion::{advance, joint_goal, PartState};
use crate::scene::{Part, TrialScene};
use crate::sim::measure::{part_state, PartStart};
use crate::sim::{Posing, SimError};
use crate::spec::seed::SeedRng;
use crate::spec::task::{Criterion, Motion, TaskSpec};

/// The arm folded back and to the side when it is not the embodiment: its wrist and hand out of
/// the camera's view, its lower links still in part of it (cut out of the cloud with the robot).
const PARKED_Q: [f64; 7] = [-2.6, -0.3, 0.0, -2.4, 0.0, 2.0, 0.8];

/// How many flow steps of ideal motion lie between the part's start and the task's goal: the
/// success distance for lifting and pushing, the joint's far limit for opening and closing, the
/// table for lowering, the far edge for folding.
fn steps_to_goal(task: &TaskSpec, state: &PartState) -> f64 {
    let success_m = match task.success {
        Criterion::Lifted { min_m } | Criterion::Pushed { min_m } => min_m,
        _ => 0.0,
    };
    match (&task.motion, state) {
        (Motion::Rotate { step_deg }, PartState::Joint { q, range, .. }) => {
            (joint_goal(task.action, range) - q).abs() / step_deg.to_radians()
        }
        (Motion::Slide { step_m }, PartState::Joint { q, range, .. }) => (joint_goal(task.action, range) - q).abs() / step_m,
        (Motion::Lift { step_m } | Motion::Push { step_m }, _) => success_m / step_m,
        (Motion::Lower { step_m }, PartState::Free { bottom_z, .. }) => bottom_z.max(0.0) / step_m,
        (Motion::Fold { step_deg }, _) => 180.0 / step_deg,
        _ => 0.0,
    }
}

/// Carries the part `progress` of the way to the goal along its ideal motion.
pub(super) fn pose_part(
    engine: &mut dyn Posing,
    trial: &TrialScene,
    task: &TaskSpec,
    start: &PartStart,
    progress: f64,
) -> Result<(), SimError> {
    let state = part_state(engine, trial, start)?;
    let steps = progress * steps_to_goal(task, &state);
    let (moved, after) = advance(&task.motion, task.action, &state, steps);
    match (&trial.part, after) {
        (Part::Revolute { joint, .. } | Part::Prismatic { joint, .. }, PartState::Joint { q, .. }) => engine.set_joint(joint, q),
        (Part::Free { body, .. }, _) => {
            let pose = moved * engine.body_pose(body)?;
            engine.set_free_pose(body, &pose)
        }
        (Part::Cloth { .. }, PartState::Cloth { near_start, far_start, .. }) => {
            let angle = (steps * fold_step_rad(&task.motion)).min(std::f64::consts::PI);
            fold_cloth(engine, trial, &near_start, &far_start, angle)
        }
        _ => Ok(()),
    }
}

fn fold_step_rad(motion: &Motion) -> f64 {
    match motion {
        Motion::Fold { step_deg } => step_deg.to_radians(),
        _ => 0.0,
    }
}

/// The cloth folded like a page turned by `angle` over the fold line (midway between the near
/// and far edges): each near-half vertex swings on a circle about the line, so the grasped edge's
/// middle runs along the ideal fold arc. A few millimetres of lift at the end keep the two halves
/// apart.
fn fold_cloth(engine: &mut dyn Posing, trial: &TrialScene, near: &Point3<f64>, far: &Point3<f64>, angle: f64) -> Result<(), SimError> {
    let cloth = trial.desc.cloth.as_ref().ok_or_else(|| SimError::UnknownName { kind: "cloth", name: "(none)".into() })?;
    let mut u = far - near;
    u.z = 0.0;
    let u = u.normalize();
    let center = Point3::new((near.x + far.x) / 2.0, (near.y + far.y) / 2.0, near.z);
    let lift = 0.004 * (1.0 - angle.cos()) / 2.0;
    let mut positions = Vec::new();
    for v in 0..cloth.count * cloth.count {
        let p = Point3::from(engine.body_pose(&cloth.vertex_body(v))?.translation.vector);
        let s = (p - center).dot(&u);
        positions.push(if s < 0.0 {
            let r = -s;
            p + u * (r - r * angle.cos()) + nalgebra::Vector3::z() * (r * angle.sin() + lift)
        } else {
            p
        });
    }
    engine.set_cloth_vertices(&cloth.name, &positions)
}

/// Puts the embodiment at the grasp TCP: the hand proxy, the Panda by IK, or nothing (the arm
/// parked out of view unless it is the embodiment).
pub(super) fn place_embodiment(
    engine: &mut dyn Posing,
    kin: Option<&Kinematics>,
    req: &SceneRequest<'_>,
    trial: &TrialScene,
    tcp: &Isometry3<f64>,
    root: &SeedRng,
) -> Result<(), ClipError> {
    if !req.embodiment.is_robot() {
        engine.set_arm(&PARKED_Q)?;
    }
    match req.embodiment {
        Embodiment::Hand => engine.place_kinematic(HAND_PROXY_BODY, tcp)?,
        Embodiment::Robot | Embodiment::RobotMasked => {
            let kin = kin.ok_or(ClipError::NoKinematics)?;
            let eye = Point3::from(trial.desc.camera.pose_optical.translation.vector);
            let plan = search_configuration(kin, std::slice::from_ref(tcp), &req.cfg.control, Some(&eye), &mut root.fork("embodiment-ik"))?;
            engine.set_arm(&plan.q)?;
            engine.set_fingers(Some(trial.grasp.start_opening_m), trial.grasp.fingers)?;
        }
        Embodiment::None => {}
    }
    Ok(())
}

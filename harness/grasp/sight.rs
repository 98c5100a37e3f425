//! The camera's line of sight to the gripper, and how far the arm keeps out of it: the paper's
//! camera stands behind the robot, and an elbow or a forearm in that line hides the gripper's
//! surroundings, which are the flow model's query points.

use nalgebra::Point3;

use crate::control::kinematics::{Kinematics, KinematicsError};

/// The arm's skeleton for the occlusion score: shoulder, elbow, wrist and flange link origins,
/// then the TCP (robosuite's Panda frame names, the same in Pinocchio).
pub(super) const SKELETON: [&str; 6] = ["robot0_link3", "robot0_link4", "robot0_link5", "robot0_link6", "robot0_link7", "gripper0_eef"];
/// The last part of the line of sight, next to the TCP, is always behind the hand; the score
/// looks at the rest of it (the hand itself is the same in every configuration).
const SIGHT_SKIP_M: f64 = 0.15;
fn point_segment_distance(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared().max(1e-12)).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// The camera's position and the Pinocchio ids of the `SKELETON` frames, for `sight_clearance`.
pub(super) struct Sight<'a> {
    pub(super) eye: &'a Point3<f64>,
    pub(super) skeleton: Vec<usize>,
}

/// How far the arm's skeleton (without the hand) stays from the camera's line of sight to the
/// TCP, sampled along each link: the paper's camera stands behind the robot, and an elbow or a
/// forearm in that line hides the gripper's surroundings, which are the flow model's query points.
pub(super) fn sight_clearance(kin: &Kinematics, q: &[f64; 7], sight: &Sight<'_>) -> Result<f64, KinematicsError> {
    let eye = sight.eye;
    let pts = kin.frame_positions(q, &sight.skeleton)?;
    let tcp = pts[pts.len() - 1];
    let dir = (eye - tcp).try_normalize(1e-9).unwrap_or_else(nalgebra::Vector3::z);
    let near = tcp + dir * SIGHT_SKIP_M;
    let mut best = f64::INFINITY;
    // The links up to the flange (link7); the hand below it is fixed relative to the TCP.
    for w in pts[..pts.len() - 1].windows(2) {
        for i in 0..=10 {
            let p = w[0] + (w[1] - w[0]) * (f64::from(i) / 10.0);
            best = best.min(point_segment_distance(&p, &near, eye));
        }
    }
    Ok(best)
}

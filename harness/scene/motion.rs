//! The ideal motion of a task's moving part: the world-frame rigid increments, one per flow step,
//! that carry the part from its current state towards the task's goal. The oracle predicts them,
//! and the grasp phase checks that the gripper can follow them.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::spec::task::{Action, Motion};

/// The moving part's state, in the world frame, as the engine reports it.
#[derive(Debug, Clone, PartialEq)]
pub enum PartState {
    /// A hinge or slide: its coordinate, the axis direction in which the coordinate grows, the
    /// anchor (a point on a hinge's axis) and the coordinate's range [closed, fully open].
    Joint { q: f64, axis: Unit<Vector3<f64>>, anchor: Point3<f64>, range: [f64; 2], revolute: bool },
    /// A free body: its pose and the height of its lowest point above the table.
    Free { pose: Isometry3<f64>, forward: Vector3<f64>, bottom_z: f64 },
    /// The cloth: the grasped point now, and the grasped and far edges' middles at the start.
    Cloth { grasped: Point3<f64>, near_start: Point3<f64>, far_start: Point3<f64> },
}

fn rotation_about(anchor: &Point3<f64>, axis: &Unit<Vector3<f64>>, angle: f64) -> Isometry3<f64> {
    let r = UnitQuaternion::from_axis_angle(axis, angle);
    let a = Translation3::from(anchor.coords);
    let b = Translation3::from(-anchor.coords);
    Isometry3::from_parts(a, UnitQuaternion::identity())
        * Isometry3::from_parts(Translation3::identity(), r)
        * Isometry3::from_parts(b, UnitQuaternion::identity())
}

/// The fold arc: a half circle from the grasped edge's middle over the fold line onto the far
/// edge's middle. Returns (centre, horizontal unit direction near → far, radius).
fn fold_arc(near: &Point3<f64>, far: &Point3<f64>) -> (Point3<f64>, Vector3<f64>, f64) {
    let mut d = far - near;
    d.z = 0.0;
    let radius = d.norm() / 2.0;
    let center = Point3::new((near.x + far.x) / 2.0, (near.y + far.y) / 2.0, near.z);
    (center, d / (2.0 * radius).max(1e-9), radius)
}

fn arc_point(center: &Point3<f64>, u: &Vector3<f64>, radius: f64, phi: f64) -> Point3<f64> {
    center + u * (-radius * phi.cos()) + Vector3::z() * (radius * phi.sin())
}

/// `n` consecutive ideal increments from `state`, each mapping the part's pose at flow step k to
/// step k+1 (X_{k+1} = T_k · X_k). Increments become the identity once the goal is reached.
pub fn ideal_increments(motion: &Motion, action: Action, state: &PartState, n: usize) -> Vec<Isometry3<f64>> {
    let mut out = Vec::with_capacity(n);
    let mut state = state.clone();
    for _ in 0..n {
        let (t, next) = one_increment(motion, action, &state);
        out.push(t);
        state = next;
    }
    out
}

/// The part carried `steps` flow steps (fractional allowed) along its ideal motion in one move:
/// the increment and the state it leads to. Data generation poses the part here.
pub fn advance(motion: &Motion, action: Action, state: &PartState, steps: f64) -> (Isometry3<f64>, PartState) {
    let scaled = match *motion {
        Motion::Rotate { step_deg } => Motion::Rotate { step_deg: step_deg * steps },
        Motion::Slide { step_m } => Motion::Slide { step_m: step_m * steps },
        Motion::Lift { step_m } => Motion::Lift { step_m: step_m * steps },
        Motion::Lower { step_m } => Motion::Lower { step_m: step_m * steps },
        Motion::Push { step_m } => Motion::Push { step_m: step_m * steps },
        Motion::Fold { step_deg } => Motion::Fold { step_deg: step_deg * steps },
    };
    one_increment(&scaled, action, state)
}

/// Where a joint's motion ends: closed for closing, fully open otherwise.
pub fn joint_goal(action: Action, range: &[f64; 2]) -> f64 {
    if action == Action::Close {
        range[0]
    } else {
        range[1]
    }
}

fn one_increment(motion: &Motion, action: Action, state: &PartState) -> (Isometry3<f64>, PartState) {
    let id = Isometry3::identity();
    match (motion, state) {
        (Motion::Rotate { step_deg: step }, PartState::Joint { q, axis, anchor, range, revolute: true })
        | (Motion::Slide { step_m: step }, PartState::Joint { q, axis, anchor, range, revolute: false }) => {
            let step = if matches!(motion, Motion::Rotate { .. }) { step.to_radians() } else { *step };
            let goal = joint_goal(action, range);
            let dq = (goal - q).clamp(-step, step);
            let t = if let Motion::Rotate { .. } = motion {
                rotation_about(anchor, axis, dq)
            } else {
                Isometry3::from_parts(Translation3::from(axis.into_inner() * dq), UnitQuaternion::identity())
            };
            let next = PartState::Joint {
                q: q + dq,
                axis: *axis,
                anchor: t * anchor,
                range: *range,
                revolute: matches!(motion, Motion::Rotate { .. }),
            };
            (t, next)
        }
        (Motion::Lift { step_m } | Motion::Lower { step_m } | Motion::Push { step_m }, PartState::Free { pose, forward, bottom_z }) => {
            let v = match motion {
                Motion::Lift { .. } => Vector3::z() * *step_m,
                // Stop where the object meets the table.
                Motion::Lower { .. } => -Vector3::z() * step_m.min(bottom_z.max(0.0)),
                _ => {
                    let mut f = *forward;
                    f.z = 0.0;
                    f.try_normalize(1e-9).unwrap_or_else(Vector3::x) * *step_m
                }
            };
            let t = Isometry3::from_parts(Translation3::from(v), UnitQuaternion::identity());
            (t, PartState::Free { pose: t * pose, forward: *forward, bottom_z: bottom_z + v.z })
        }
        (Motion::Fold { step_deg }, PartState::Cloth { grasped, near_start, far_start }) => {
            let (c, u, r) = fold_arc(near_start, far_start);
            let rel = grasped - c;
            // The arc's angle, 0 at the near edge and π on the far edge. A point at or below the
            // arc's centre height counts as the nearer end: atan2 alone maps a point a hair below
            // the far end to −π, which the clamp turned into 0, restarting the fold from the
            // near edge once the grasped edge had sunk onto the table past the fold.
            let phi = rel.z.max(0.0).atan2(-rel.dot(&u));
            let target = arc_point(&c, &u, r, (phi + step_deg.to_radians()).min(PI));
            let t = Isometry3::from_parts(Translation3::from(target - grasped), UnitQuaternion::identity());
            (t, PartState::Cloth { grasped: target, near_start: *near_start, far_start: *far_start })
        }
        _ => (id, state.clone()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hinge(q: f64) -> PartState {
        PartState::Joint {
            q,
            axis: Vector3::z_axis(),
            anchor: Point3::new(0.7, -0.1, 0.0),
            range: [0.0, 110f64.to_radians()],
            revolute: true,
        }
    }

    #[test]
    fn opening_rotates_about_the_hinge_and_stops_at_the_limit() {
        let m = Motion::Rotate { step_deg: 8.0 };
        let inc = ideal_increments(&m, Action::Open, &hinge(0.0), 3);
        let total = inc[2] * inc[1] * inc[0];
        assert!((total.rotation.angle().to_degrees() - 24.0).abs() < 1e-9);
        // The anchor stays put.
        let a = Point3::new(0.7, -0.1, 0.3);
        assert!((total * a - a).norm() < 1e-12);
        let near_limit = ideal_increments(&m, Action::Open, &hinge(106f64.to_radians()), 2);
        assert!((near_limit[0].rotation.angle().to_degrees() - 4.0).abs() < 1e-9);
        assert!(near_limit[1].rotation.angle() < 1e-12);
    }

    #[test]
    fn closing_runs_towards_zero() {
        let inc = ideal_increments(&Motion::Rotate { step_deg: 8.0 }, Action::Close, &hinge(10f64.to_radians()), 2);
        let p = Point3::new(0.7, 0.1, 0.0); // on the door, +y of the hinge
        let moved = inc[0] * p;
        assert!(moved.x > p.x, "closing swings the free edge back away from the robot");
        assert!((inc[1].rotation.angle().to_degrees() - 2.0).abs() < 1e-9);
    }

    #[test]
    fn lowering_stops_at_the_table() {
        let s = PartState::Free { pose: Isometry3::translation(0.5, 0.0, 0.05), forward: Vector3::x(), bottom_z: 0.05 };
        let inc = ideal_increments(&Motion::Lower { step_m: 0.03 }, Action::Putdown, &s, 3);
        let dz: Vec<f64> = inc.iter().map(|t| t.translation.vector.z).collect();
        assert!((dz[0] + 0.03).abs() < 1e-12 && (dz[1] + 0.02).abs() < 1e-12 && dz[2].abs() < 1e-12);
    }

    #[test]
    fn pushing_follows_the_horizontal_forward_axis() {
        let s = PartState::Free { pose: Isometry3::identity(), forward: Vector3::new(1.0, 1.0, 0.3), bottom_z: 0.0 };
        let inc = ideal_increments(&Motion::Push { step_m: 0.03 }, Action::Push, &s, 1);
        let v = inc[0].translation.vector;
        assert!((v.norm() - 0.03).abs() < 1e-12 && v.z == 0.0 && (v.x - v.y).abs() < 1e-12);
    }

    #[test]
    fn the_fold_arc_ends_on_the_far_edge() {
        let near = Point3::new(0.36, 0.0, 0.01);
        let far = Point3::new(0.64, 0.0, 0.01);
        let s = PartState::Cloth { grasped: near, near_start: near, far_start: far };
        let inc = ideal_increments(&Motion::Fold { step_deg: 20.0 }, Action::Fold, &s, 10);
        let mut p = near;
        let mut top: f64 = 0.0;
        for t in &inc {
            p = t * p;
            top = top.max(p.z);
        }
        assert!((p - far).norm() < 1e-9, "ends at {p:?}");
        assert!((top - 0.01 - 0.14).abs() < 0.01, "arc height {top}");
    }

    #[test]
    fn a_finished_fold_stays_finished_even_below_the_arc_centre() {
        let near = Point3::new(0.36, 0.0, 0.01);
        let far = Point3::new(0.64, 0.0, 0.01);
        // The grasped edge has landed on the far edge and sunk 2 mm below the start height.
        let s = PartState::Cloth { grasped: Point3::new(0.64, 0.0, 0.008), near_start: near, far_start: far };
        let inc = ideal_increments(&Motion::Fold { step_deg: 20.0 }, Action::Fold, &s, 3);
        let total = inc[2] * inc[1] * inc[0];
        assert!(total.translation.vector.norm() < 0.005, "the fold restarted: {:?}", total.translation.vector);
    }
}

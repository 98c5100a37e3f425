//! Holding and letting go. The flow carries no gripper command, so letting go is part of the
//! protocol: the harness opens the hand over the table (putdown) or switches the assisted grasp
//! off over the far edge (the fold), then judges the part as it settles. Before any release the
//! hold is checked: an object that left the hand earlier was dropped, wherever it landed.

use crate::control::controller::Controller;
use crate::grasp::grasp_pose;
use crate::scene::{Fingers, Part, TrialScene};
use crate::sim::measure::{bottom_z, cloth_centroid};
use crate::sim::{Engine, SimError, Stage};
use crate::spec::task::Criterion;

use super::task_kind::Release;

/// putdown: the harness opens the gripper only once the object is this close to the table.
pub const RELEASE_HEIGHT_M: f64 = 0.015;
/// After a release, the object gets up to this long to come to rest while being judged.
pub const RELEASE_WAIT_S: f64 = 1.5;
pub const RELEASE_CHUNK_S: f64 = 0.1;
/// A held object farther than this from its grasp point has slipped out of the hand.
const DROP_DISTANCE_M: f64 = 0.05;
/// A held object keeps the fingers where they closed on it, to within this (each finger, from the
/// middle): contacts give a millimetre or so under load, while an object that left the hand lets
/// them close by its half-width (centimetres for a mug or a toy car) and a hand that opened moves
/// them out by the slack the grasp left (8 mm or more).
const GRIP_SLACK_M: f64 = 0.004;

/// Whether the harness lets go now, by the task kind's release rule: putdown opens the hand once
/// the object is within `RELEASE_HEIGHT_M` of the table; the fold lets the cloth go (the assisted
/// grasp) once the grasped edge lies over the far edge, within the criterion's horizontal reach and
/// at most `release_height_m` above it. Nothing is let go higher up, so a model that holds the
/// object or the edge in the air never succeeds.
pub fn release_due(engine: &dyn Engine, trial: &TrialScene, rule: Release, success: &Criterion) -> Result<bool, SimError> {
    Ok(match (rule, &trial.part, success) {
        (Release::OpenHandNearTable, Part::Free { body, bbox, .. }, _) => bottom_z(&engine.body_pose(body)?, bbox) <= RELEASE_HEIGHT_M,
        (Release::DetachOverFarEdge, Part::Cloth { near_edge, far_edge }, Criterion::Folded { within_m, release_height_m, .. }) => {
            let a = cloth_centroid(engine, trial, near_edge)?;
            let b = cloth_centroid(engine, trial, far_edge)?;
            (a - b).xy().norm() <= *within_m && a.z - b.z <= *release_height_m
        }
        // `Never`, and (by tasks.yaml's validation, never) a rule on a part it does not fit.
        _ => false,
    })
}

/// Lets go by the release rule: opens the hand (putdown) or switches the assisted grasp off (the fold).
pub fn let_go(engine: &mut dyn Stage, trial: &TrialScene, rule: Release) -> Result<(), SimError> {
    match rule {
        Release::DetachOverFarEdge => engine.set_attached(&trial.grasp.attach, false),
        Release::OpenHandNearTable => engine.set_fingers(None, Fingers::Open),
        Release::Never => Ok(()),
    }
}

/// Holds the arm for one settle chunk after a release and returns how fast the released part
/// moved over it: a free body's own speed at the end, or, for the cloth, its grasped edge's
/// centroid's displacement over the chunk (its vertices jitter in their contacts at 0.1–0.2 m/s
/// while the edge as a whole moves millimetres a second, so no single vertex's speed settles).
pub fn settle_chunk(engine: &mut dyn Engine, ctl: &mut dyn Controller, trial: &TrialScene) -> Result<f64, SimError> {
    match &trial.part {
        Part::Cloth { near_edge, .. } => {
            let before = cloth_centroid(engine, trial, near_edge)?;
            ctl.hold(engine, RELEASE_CHUNK_S)?;
            Ok((cloth_centroid(engine, trial, near_edge)? - before).norm() / RELEASE_CHUNK_S)
        }
        Part::Free { body, .. } => {
            ctl.hold(engine, RELEASE_CHUNK_S)?;
            engine.body_speed(body)
        }
        _ => {
            ctl.hold(engine, RELEASE_CHUNK_S)?;
            Ok(0.0)
        }
    }
}

/// The settle speed of a criterion that is judged after a release.
pub fn settle_speed(c: &Criterion) -> Option<f64> {
    match *c {
        Criterion::Placed { settle_speed_mps, .. } | Criterion::Folded { settle_speed_mps, .. } => Some(settle_speed_mps),
        _ => None,
    }
}

/// The hand holds the object (`grip_m`: each finger's opening when it closed on it): its grasp
/// point is near the TCP, and the fingers are still as far apart as when they closed on it. The distance alone is fooled by an object that fell a few
/// centimetres out of the hand and lies below it.
pub fn is_held(engine: &dyn Engine, trial: &TrialScene, grip_m: f64) -> Result<bool, SimError> {
    let want = grasp_pose(engine, &trial.grasp)?;
    let tcp = engine.tcp_pose()?;
    let near = (want.translation.vector - tcp.translation.vector).norm() < DROP_DISTANCE_M;
    Ok(near && (engine.finger_opening()? - grip_m).abs() <= GRIP_SLACK_M)
}

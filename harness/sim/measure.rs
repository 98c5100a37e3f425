//! Reads the task's moving part from any engine, in the terms of the ideal-motion model.

use nalgebra::{Isometry3, Point3};

use super::{Inspect, SimError};
use crate::scene::motion::PartState;
use crate::scene::{Part, TrialScene};

/// What the episode remembers of the part at the start of the closed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct PartStart {
    /// A free body's pose (identity otherwise).
    pub pose: Isometry3<f64>,
    /// The cloth's grasped and far edges' middles.
    pub near_mid: Point3<f64>,
    pub far_mid: Point3<f64>,
}

fn cloth_vertex(engine: &dyn Inspect, trial: &TrialScene, v: u32) -> Result<Point3<f64>, SimError> {
    let c = trial.desc.cloth.as_ref().ok_or_else(|| SimError::UnknownName { kind: "cloth", name: "(none)".into() })?;
    Ok(Point3::from(engine.body_pose(&c.vertex_body(v))?.translation.vector))
}

/// The centroid of some cloth vertices.
pub fn cloth_centroid(engine: &dyn Inspect, trial: &TrialScene, vs: &[u32]) -> Result<Point3<f64>, SimError> {
    let mut sum = nalgebra::Vector3::zeros();
    for v in vs {
        sum += cloth_vertex(engine, trial, *v)?.coords;
    }
    Ok(Point3::from(sum / vs.len().max(1) as f64))
}

fn middle(vs: &[u32]) -> u32 {
    vs[vs.len() / 2]
}

pub fn record_start(engine: &dyn Inspect, trial: &TrialScene) -> Result<PartStart, SimError> {
    Ok(match &trial.part {
        Part::Free { body, .. } => PartStart { pose: engine.body_pose(body)?, near_mid: Point3::origin(), far_mid: Point3::origin() },
        Part::Cloth { near_edge, far_edge } => PartStart {
            pose: Isometry3::identity(),
            near_mid: cloth_vertex(engine, trial, middle(near_edge))?,
            far_mid: cloth_vertex(engine, trial, middle(far_edge))?,
        },
        _ => PartStart { pose: Isometry3::identity(), near_mid: Point3::origin(), far_mid: Point3::origin() },
    })
}

/// The lowest point of a free body's bounding box, in world z.
pub fn bottom_z(pose: &Isometry3<f64>, bbox: &[Point3<f64>; 2]) -> f64 {
    let mut z = f64::INFINITY;
    for i in 0..8 {
        let p = Point3::new(
            if i & 1 == 0 { bbox[0].x } else { bbox[1].x },
            if i & 2 == 0 { bbox[0].y } else { bbox[1].y },
            if i & 4 == 0 { bbox[0].z } else { bbox[1].z },
        );
        z = z.min((pose * p).z);
    }
    z
}

pub fn part_state(engine: &dyn Inspect, trial: &TrialScene, start: &PartStart) -> Result<PartState, SimError> {
    Ok(match &trial.part {
        Part::Revolute { joint, limit, .. } => {
            let (anchor, axis) = engine.joint_axis(joint)?;
            PartState::Joint { q: engine.joint_q(joint)?, axis, anchor, range: [0.0, limit[1]], revolute: true }
        }
        Part::Prismatic { joint, travel, .. } => {
            let (anchor, axis) = engine.joint_axis(joint)?;
            PartState::Joint { q: engine.joint_q(joint)?, axis, anchor, range: [0.0, *travel], revolute: false }
        }
        Part::Free { body, bbox, forward } => {
            let pose = engine.body_pose(body)?;
            // The heading at the start, along which the judge measures a push: the ideal push is
            // a straight line, where following the current heading would steer it by any yaw the
            // pusher's contact gives the car.
            PartState::Free { pose, forward: start.pose.rotation * forward, bottom_z: bottom_z(&pose, bbox) }
        }
        Part::Cloth { near_edge, .. } => PartState::Cloth {
            grasped: cloth_vertex(engine, trial, middle(near_edge))?,
            near_start: start.near_mid,
            far_start: start.far_mid,
        },
    })
}

//! The measured state the criteria judge (`criteria::ObjectState`), read from any engine: a
//! joint's coordinate, a free body's rise, push, height and tilt against the trial's start, or
//! the cloth's two edges. Each criterion's measure (the record's `measure` column) comes from it.

use nalgebra::Vector3;

use crate::judge::criteria::ObjectState;
use crate::scene::{Part, TrialScene};
use crate::sim::measure::{bottom_z, cloth_centroid, PartStart};
use crate::sim::{Inspect, SimError};

/// Where the harness stands with a release (`released`) and the settle time so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReleaseState {
    pub released: bool,
    pub settled_s: f64,
}

/// The part's state now, measured against its state at the start of the trial (`start`).
pub fn object_state(engine: &dyn Inspect, trial: &TrialScene, start: &PartStart, release: ReleaseState) -> Result<ObjectState, SimError> {
    let mut s = ObjectState { released: release.released, settled_s: release.settled_s, ..Default::default() };
    match &trial.part {
        Part::Revolute { joint, .. } => s.joint_deg = Some(engine.joint_q(joint)?.to_degrees()),
        Part::Prismatic { joint, travel, .. } => {
            s.joint_m = Some(engine.joint_q(joint)?);
            s.travel_m = Some(*travel);
        }
        Part::Free { body, bbox, forward } => {
            let pose = engine.body_pose(body)?;
            let d = pose.translation.vector - start.pose.translation.vector;
            let mut f0 = start.pose.rotation * forward;
            f0.z = 0.0;
            let f0 = f0.try_normalize(1e-9).unwrap_or_else(Vector3::x);
            s.lift_m = d.z;
            s.forward_m = d.dot(&f0);
            s.height_m = bottom_z(&pose, bbox);
            s.tilt_deg = (pose.rotation * Vector3::z()).z.clamp(-1.0, 1.0).acos().to_degrees();
        }
        Part::Cloth { near_edge, far_edge } => {
            let a = cloth_centroid(engine, trial, near_edge)?;
            let b = cloth_centroid(engine, trial, far_edge)?;
            s.fold_gap_m = Some((a - b).xy().norm());
            s.fold_height_m = Some((a.z - b.z).abs());
        }
    }
    Ok(s)
}

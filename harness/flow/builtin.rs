//! The built-in models: `oracle` (the ideal motion of the moving part, applied to each query
//! point on it; zero elsewhere), `null` (no motion) and `reversed` (the oracle run backwards),
//! the last two for the honesty checks.

use nalgebra::Isometry3;

use super::{Flow, FlowError, FlowInput, FlowPredictor, ModelFailure, ModelInfo};

/// Predicts the true future flow from simulator state, as a perfect model would.
pub struct Oracle {
    reversed: bool,
}

impl Oracle {
    pub fn new() -> Self {
        Self { reversed: false }
    }

    /// The oracle's flow run backwards: every increment inverted.
    pub fn reversed() -> Self {
        Self { reversed: true }
    }
}

impl Default for Oracle {
    fn default() -> Self {
        Self::new()
    }
}

impl FlowPredictor for Oracle {
    fn info(&self) -> ModelInfo {
        let name = if self.reversed { "reversed" } else { "oracle" };
        ModelInfo { needs_rgb: false, needs_privileged: true, ..ModelInfo::named(name) }
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        let p = input.privileged.ok_or(ModelFailure::NoPrivileged)?;
        if p.increments_world.len() < input.horizon || p.on_part.len() != input.query.len() {
            let (increments, on_part) = (p.increments_world.len(), p.on_part.len());
            return Err(ModelFailure::PrivilegedMismatch { increments, horizon: input.horizon, on_part, query: input.query.len() }.into());
        }
        let c = p.camera_pose;
        // The same rigid increment in camera coordinates: C⁻¹ T C.
        let cam: Vec<Isometry3<f64>> = p.increments_world[..input.horizon]
            .iter()
            .map(|t| {
                let t = if self.reversed { t.inverse() } else { *t };
                c.inverse() * t * c
            })
            .collect();
        let tracks = input
            .query
            .iter()
            .zip(&p.on_part)
            .map(|(q, on)| {
                let mut track = vec![*q];
                let mut x = *q;
                for t in &cam {
                    if *on {
                        x = t * x;
                    }
                    track.push(x);
                }
                track
            })
            .collect();
        Ok(vec![Flow { tracks }])
    }
}

/// Predicts no motion at all: every point stays where it is.
pub struct NullModel;

impl FlowPredictor for NullModel {
    fn info(&self) -> ModelInfo {
        ModelInfo { needs_rgb: false, ..ModelInfo::named("null") }
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        Ok(vec![Flow { tracks: input.query.iter().map(|q| vec![*q; input.horizon + 1]).collect() }])
    }
}

#[cfg(test)]
mod tests {
    use super::super::Privileged;
    use super::*;
    use crate::observe::Cloud;
    use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};

    fn request(on: Vec<bool>) -> (Vec<Point3<f64>>, Privileged) {
        let q = vec![Point3::new(0.0, 0.0, 1.0), Point3::new(0.1, 0.0, 1.0)];
        let lift = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.04), UnitQuaternion::identity());
        let cam = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        (q, Privileged { increments_world: vec![lift; 3], camera_pose: cam, on_part: on })
    }

    #[test]
    fn the_oracle_moves_only_points_on_the_part() {
        let (q, p) = request(vec![true, false]);
        let scene = Cloud::default();
        let input =
            FlowInput { scene: &scene, query: &q, instruction: "pickup Mug", horizon: 3, seed: 0, privileged: Some(&p), camera: None };
        let f = Oracle::new().predict(&input).unwrap().remove(0);
        // World +z is camera −z for a camera looking straight down.
        assert!((f.tracks[0][3].z - (1.0 - 0.12)).abs() < 1e-12);
        assert_eq!(f.tracks[1][3], q[1]);
        let r = Oracle::reversed().predict(&input).unwrap().remove(0);
        assert!((r.tracks[0][3].z - (1.0 + 0.12)).abs() < 1e-12);
        let n = NullModel.predict(&input).unwrap().remove(0);
        assert!(n.tracks.iter().all(|t| t.iter().all(|x| *x == t[0])));
    }

    #[test]
    fn the_oracle_refuses_without_privileged_state() {
        let (q, _) = request(vec![true, true]);
        let scene = Cloud::default();
        let input = FlowInput { scene: &scene, query: &q, instruction: "x", horizon: 3, seed: 0, privileged: None, camera: None };
        assert!(Oracle::new().predict(&input).is_err());
    }
}

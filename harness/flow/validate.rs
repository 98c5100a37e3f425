//! The checks every prediction passes, built-in or plugin: shape, finite values, the start equal to
//! the query points, and no absurd jumps (docs/conventions.md: `model_error`).

use super::{Flow, FlowError, FlowInput, FlowPredictor};
use nalgebra::Point3;

/// A flow step longer than this is not a motion a gripper can follow in one step.
pub const MAX_STEP_M: f64 = 1.0;
/// Tolerance for "index 0 equals the query point".
const START_TOL_M: f64 = 1e-3;

pub fn validate_flow(flow: &Flow, query: &[Point3<f64>], horizon: usize) -> Result<(), FlowError> {
    if flow.len() != query.len() {
        return Err(FlowError::Invalid(format!("{} tracks for {} query points", flow.len(), query.len())));
    }
    for (i, (track, q)) in flow.tracks.iter().zip(query).enumerate() {
        if track.len() != horizon + 1 {
            return Err(FlowError::Invalid(format!("track {i} has {} positions, expected T+1 = {}", track.len(), horizon + 1)));
        }
        if let Some(k) = track.iter().position(|p| !p.coords.iter().all(|x| x.is_finite())) {
            return Err(FlowError::Invalid(format!("track {i} step {k} is not finite (NaN/Inf)")));
        }
        if (track[0] - q).norm() > START_TOL_M {
            return Err(FlowError::Invalid(format!("track {i} does not start at its query point ({:.4} m away)", (track[0] - q).norm())));
        }
        for k in 1..track.len() {
            let d = (track[k] - track[k - 1]).norm();
            if d > MAX_STEP_M {
                return Err(FlowError::Invalid(format!("track {i} moves {d:.2} m in step {k} (more than {MAX_STEP_M} m)")));
            }
        }
    }
    Ok(())
}

/// Calls the model and validates every sample it returns (the closed loop and the offline score
/// alike).
pub fn predict_checked(model: &mut dyn FlowPredictor, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
    let samples = model.predict(input)?;
    if samples.is_empty() {
        return Err(FlowError::Invalid("the model returned no flow".into()));
    }
    for (m, s) in samples.iter().enumerate() {
        validate_flow(s, input.query, input.horizon).map_err(|e| {
            if samples.len() > 1 {
                FlowError::Invalid(format!("sample {m}: {e}"))
            } else {
                e
            }
        })?;
    }
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flow(n: usize, t: usize, step: f64) -> (Flow, Vec<Point3<f64>>) {
        let q: Vec<_> = (0..n).map(|i| Point3::new(i as f64 * 0.01, 0.0, 1.0)).collect();
        let tracks = q.iter().map(|p| (0..=t).map(|k| p + nalgebra::Vector3::x() * step * k as f64).collect()).collect();
        (Flow { tracks }, q)
    }

    #[test]
    fn a_good_flow_passes() {
        let (f, q) = flow(5, 3, 0.02);
        validate_flow(&f, &q, 3).unwrap();
    }

    #[test]
    fn bad_shapes_nan_and_jumps_are_rejected() {
        let (f, q) = flow(5, 3, 0.02);
        assert!(validate_flow(&f, &q[..4], 3).unwrap_err().to_string().contains("4 query points"));
        assert!(validate_flow(&f, &q, 2).unwrap_err().to_string().contains("T+1"));
        let mut g = f.clone();
        g.tracks[2][1].x = f64::NAN;
        assert!(validate_flow(&g, &q, 3).unwrap_err().to_string().contains("not finite"));
        let (h, q) = flow(5, 3, 1.5);
        assert!(validate_flow(&h, &q, 3).unwrap_err().to_string().contains("more than"));
        let mut s = f.clone();
        s.tracks[0][0].z += 0.1;
        assert!(validate_flow(&s, &q, 3).unwrap_err().to_string().contains("does not start"));
    }
}

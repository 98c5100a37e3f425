//! The checks every prediction passes, built-in or plugin: shape, finite values, the start equal to
//! the query points, and no absurd jumps (docs/conventions.md: `model_error`).

use super::{Flow, FlowError, FlowInput, FlowPredictor, InvalidFlow};
use nalgebra::Point3;

/// A flow step longer than this is not a motion a gripper can follow in one step.
pub const MAX_STEP_M: f64 = 1.0;
/// Tolerance for "index 0 equals the query point".
const START_TOL_M: f64 = 1e-3;

pub fn validate_flow(flow: &Flow, query: &[Point3<f64>], horizon: usize) -> Result<(), InvalidFlow> {
    if flow.len() != query.len() {
        return Err(InvalidFlow::TrackCount { tracks: flow.len(), query: query.len() });
    }
    for (i, (track, q)) in flow.tracks.iter().zip(query).enumerate() {
        if track.len() != horizon + 1 {
            return Err(InvalidFlow::TrackLength { track: i, len: track.len(), expected: horizon + 1 });
        }
        if let Some(k) = track.iter().position(|p| !p.coords.iter().all(|x| x.is_finite())) {
            return Err(InvalidFlow::NotFinite { track: i, step: k });
        }
        let away_m = (track[0] - q).norm();
        if away_m > START_TOL_M {
            return Err(InvalidFlow::Start { track: i, away_m });
        }
        for k in 1..track.len() {
            let d = (track[k] - track[k - 1]).norm();
            if d > MAX_STEP_M {
                return Err(InvalidFlow::Jump { track: i, step: k, moved_m: d, limit_m: MAX_STEP_M });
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
        return Err(InvalidFlow::NoFlow.into());
    }
    for (m, s) in samples.iter().enumerate() {
        validate_flow(s, input.query, input.horizon).map_err(|e| e.in_sample(m, samples.len()))?;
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

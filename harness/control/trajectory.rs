//! Jerk-limited joint trajectories with Ruckig (the reference implementation, through the `ruckig`
//! crate): one rest-to-rest segment per waypoint, since community Ruckig has no intermediate
//! waypoints (DESIGN.md §1b).

use ruckig::{InputParameter, Ruckig, Trajectory};

/// Franka Emika Panda's published joint limits (velocity rad/s, acceleration rad/s², jerk rad/s³).
pub const FRANKA_MAX_VEL: [f64; 7] = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
pub const FRANKA_MAX_ACC: [f64; 7] = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0];
pub const FRANKA_MAX_JERK: [f64; 7] = [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0];

#[derive(Debug, thiserror::Error)]
#[error("ruckig could not plan the segment ({0})")]
pub struct TrajectoryError(pub String);

/// A planned rest-to-rest joint segment.
pub struct Segment {
    traj: Trajectory,
    pub duration_s: f64,
}

impl Segment {
    /// From `from` to `to`, both at rest, within Franka's limits scaled by `scale`.
    pub fn plan(from: &[f64; 7], to: &[f64; 7], scale: f64) -> Result<Self, TrajectoryError> {
        let mut input = InputParameter::new(7);
        input.current_position = from.to_vec();
        input.current_velocity = vec![0.0; 7];
        input.current_acceleration = vec![0.0; 7];
        input.target_position = to.to_vec();
        input.target_velocity = vec![0.0; 7];
        input.target_acceleration = vec![0.0; 7];
        input.max_velocity = FRANKA_MAX_VEL.iter().map(|v| v * scale).collect();
        input.max_acceleration = FRANKA_MAX_ACC.iter().map(|v| v * scale).collect();
        input.max_jerk = FRANKA_MAX_JERK.iter().map(|v| v * scale).collect();
        let mut otg = Ruckig::new_direct_and_offline(7);
        let mut traj = Trajectory::new_direct(7);
        let r = otg.calculate(&mut input, &mut traj);
        if !matches!(r, ruckig::Result::Working | ruckig::Result::Finished) {
            return Err(TrajectoryError(format!("{r:?}")));
        }
        let duration_s = traj.get_duration();
        Ok(Self { traj, duration_s })
    }

    /// Position and velocity references at time `t` (clamped to the segment).
    pub fn at(&self, t: f64) -> ([f64; 7], [f64; 7]) {
        let (p, v, _) = self.traj.at_time(t.clamp(0.0, self.duration_s));
        let mut q = [0.0; 7];
        let mut qd = [0.0; 7];
        q.copy_from_slice(&p[..7]);
        qd.copy_from_slice(&v[..7]);
        (q, qd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_starts_and_ends_at_rest_on_its_endpoints() {
        let a = [0.0, 0.2, 0.0, -2.0, 0.0, 2.0, 0.8];
        let b = [0.3, 0.1, -0.2, -1.8, 0.1, 2.2, 0.5];
        let s = Segment::plan(&a, &b, 0.2).unwrap();
        assert!(s.duration_s > 0.1 && s.duration_s < 5.0, "{}", s.duration_s);
        let (q0, v0) = s.at(0.0);
        let (q1, v1) = s.at(s.duration_s);
        for i in 0..7 {
            assert!((q0[i] - a[i]).abs() < 1e-9 && (q1[i] - b[i]).abs() < 1e-9);
            assert!(v0[i].abs() < 1e-9 && v1[i].abs() < 1e-9);
        }
        // Velocity stays within the scaled limit along the way.
        for k in 0..100 {
            let (_, v) = s.at(s.duration_s * f64::from(k) / 100.0);
            for i in 0..7 {
                assert!(v[i].abs() <= FRANKA_MAX_VEL[i] * 0.2 + 1e-9);
            }
        }
    }

    #[test]
    fn slower_limits_take_longer() {
        let a = [0.0; 7];
        let b = [0.5; 7];
        assert!(Segment::plan(&a, &b, 0.1).unwrap().duration_s > Segment::plan(&a, &b, 0.5).unwrap().duration_s);
    }
}

//! Jerk-limited trajectories with Ruckig (the reference implementation, through the `ruckig`
//! crate): one rest-to-rest segment per waypoint, since community Ruckig has no intermediate
//! waypoints (docs/conventions.md); in joint space, or along a Cartesian screw motion of the TCP.

use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use ruckig::{InputParameter, Ruckig, Synchronization, Trajectory};

/// Franka Emika Panda's published joint limits (velocity rad/s, acceleration rad/s², jerk rad/s³).
pub const FRANKA_MAX_VEL: [f64; 7] = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
pub const FRANKA_MAX_ACC: [f64; 7] = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0];
pub const FRANKA_MAX_JERK: [f64; 7] = [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0];

/// Franka Emika Panda's published Cartesian limits of the end effector: translation (m/s, m/s²,
/// m/s³) and rotation (rad/s, rad/s², rad/s³), scaled by the same `limit_scale` as the joints.
pub const FRANKA_CART_TRANS: [f64; 3] = [1.7, 13.0, 6500.0];
pub const FRANKA_CART_ROT: [f64; 3] = [2.5, 25.0, 12500.0];

#[derive(Debug, thiserror::Error)]
#[error("ruckig could not plan the segment ({0})")]
pub struct TrajectoryError(pub String);

/// Wall time spent in Ruckig's `calculate` in this process, ns: timings only (the episode's
/// `ruckig` stage is the difference across it), never read for decisions.
static PLANNING_NS: AtomicU64 = AtomicU64::new(0);

/// Seconds spent planning Ruckig segments in this process so far.
pub fn planning_seconds() -> f64 {
    PLANNING_NS.load(Ordering::Relaxed) as f64 * 1e-9
}

/// Plans a rest-to-rest trajectory of `from.len()` DoFs within the given limits.
fn rest_to_rest(
    from: &[f64],
    to: &[f64],
    limits: [Vec<f64>; 3],
    synchronization: Synchronization,
) -> Result<(Trajectory, f64), TrajectoryError> {
    let n = from.len();
    let [vel, acc, jerk] = limits;
    let mut input = InputParameter::new(n);
    input.synchronization = synchronization;
    input.current_position = from.to_vec();
    input.current_velocity = vec![0.0; n];
    input.current_acceleration = vec![0.0; n];
    input.target_position = to.to_vec();
    input.target_velocity = vec![0.0; n];
    input.target_acceleration = vec![0.0; n];
    input.max_velocity = vel;
    input.max_acceleration = acc;
    input.max_jerk = jerk;
    let started = std::time::Instant::now();
    let mut otg = Ruckig::new_direct_and_offline(n);
    let mut traj = Trajectory::new_direct(n);
    let r = otg.calculate(&mut input, &mut traj);
    PLANNING_NS.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
    if !matches!(r, ruckig::Result::Working | ruckig::Result::Finished) {
        return Err(TrajectoryError(format!("{r:?}")));
    }
    let duration_s = traj.get_duration();
    Ok((traj, duration_s))
}

/// A planned rest-to-rest joint segment.
pub struct Segment {
    traj: Trajectory,
    pub duration_s: f64,
}

impl Segment {
    /// From `from` to `to`, both at rest, within Franka's limits scaled by `scale`.
    pub fn plan(from: &[f64; 7], to: &[f64; 7], scale: f64) -> Result<Self, TrajectoryError> {
        let limits = [FRANKA_MAX_VEL, FRANKA_MAX_ACC, FRANKA_MAX_JERK].map(|l| l.iter().map(|v| v * scale).collect());
        let (traj, duration_s) = rest_to_rest(from, to, limits, Synchronization::Time)?;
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

/// A rest-to-rest Cartesian segment of the TCP: the screw motion from `from` to `to` (straight
/// translation, rotation about one fixed axis), timed by Ruckig over two DoFs, the distance
/// travelled and the angle turned, each within its own Franka limit. Phase synchronisation gives
/// both the same profile shape, so they start, peak and stop together.
pub struct CartesianSegment {
    from: Isometry3<f64>,
    /// Unit direction of the translation and unit rotation axis (world frame); zero when that
    /// part does not move.
    dir: Vector3<f64>,
    axis: Vector3<f64>,
    traj: Trajectory,
    pub duration_s: f64,
}

impl CartesianSegment {
    pub fn plan(from: &Isometry3<f64>, to: &Isometry3<f64>, scale: f64) -> Result<Self, TrajectoryError> {
        let dp = to.translation.vector - from.translation.vector;
        let dr = (to.rotation * from.rotation.inverse()).scaled_axis();
        let (len, angle) = (dp.norm(), dr.norm());
        let unit = |v: Vector3<f64>, n: f64| if n > 0.0 { v / n } else { Vector3::zeros() };
        let limits = [0, 1, 2].map(|k| vec![FRANKA_CART_TRANS[k] * scale, FRANKA_CART_ROT[k] * scale]);
        let (traj, duration_s) = rest_to_rest(&[0.0, 0.0], &[len, angle], limits, Synchronization::Phase)?;
        Ok(Self { from: *from, dir: unit(dp, len), axis: unit(dr, angle), traj, duration_s })
    }

    /// The TCP pose reference at time `t` (clamped to the segment).
    pub fn at(&self, t: f64) -> Isometry3<f64> {
        self.reference(t).0
    }

    /// The TCP pose reference at time `t` (clamped to the segment) and its velocity: linear and
    /// angular, world frame (zero outside the segment, which starts and ends at rest).
    pub fn reference(&self, t: f64) -> (Isometry3<f64>, Vector3<f64>, Vector3<f64>) {
        let (s, v, _) = self.traj.at_time(t.clamp(0.0, self.duration_s));
        let p = self.from.translation.vector + self.dir * s[0];
        let pose = Isometry3::from_parts(Translation3::from(p), UnitQuaternion::from_scaled_axis(self.axis * s[1]) * self.from.rotation);
        // A screw motion about a fixed axis: the angular velocity is that axis times the rate.
        (pose, self.dir * v[0], self.axis * v[1])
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
    fn a_cartesian_segment_is_a_screw_motion_within_the_limits() {
        let a = Isometry3::from_parts(Translation3::new(0.5, 0.1, 0.3), UnitQuaternion::from_euler_angles(3.0, 0.1, 0.2));
        let b = Isometry3::from_parts(Translation3::new(0.55, 0.08, 0.33), UnitQuaternion::from_euler_angles(2.8, 0.2, 0.5));
        let s = CartesianSegment::plan(&a, &b, 0.2).unwrap();
        assert!(s.duration_s > 0.05 && s.duration_s < 5.0, "{}", s.duration_s);
        let (dp0, dr0) = crate::control::kinematics::pose_error(&s.at(0.0), &a);
        let (dp1, dr1) = crate::control::kinematics::pose_error(&s.at(s.duration_s), &b);
        assert!(dp0 < 1e-12 && dr0 < 1e-9 && dp1 < 1e-9 && dr1 < 1e-6, "{dp0} {dr0} {dp1} {dr1}");
        // Finite differences stay within the scaled limits, and the path is a straight line.
        let n = 400;
        let dt = s.duration_s / f64::from(n);
        let dir = (b.translation.vector - a.translation.vector).normalize();
        for k in 0..n {
            let (x0, x1) = (s.at(dt * f64::from(k)), s.at(dt * f64::from(k + 1)));
            let (dp, dr) = crate::control::kinematics::pose_error(&x0, &x1);
            assert!(dp / dt <= FRANKA_CART_TRANS[0] * 0.2 * 1.001 && dr.to_radians() / dt <= FRANKA_CART_ROT[0] * 0.2 * 1.001);
            let off = x0.translation.vector - a.translation.vector;
            assert!((off - dir * off.dot(&dir)).norm() < 1e-12);
        }
        // The velocity is the path's derivative (central differences, mid-segment).
        for k in [n / 4, n / 2, 3 * n / 4] {
            let t = dt * f64::from(k);
            let (_, v, w) = s.reference(t);
            let (x0, x1) = (s.at(t - dt / 2.0), s.at(t + dt / 2.0));
            let dv = (x1.translation.vector - x0.translation.vector) / dt - v;
            let dw = (x1.rotation * x0.rotation.inverse()).scaled_axis() / dt - w;
            assert!(dv.norm() < 1e-3 * v.norm().max(1e-3) && dw.norm() < 1e-3 * w.norm().max(1e-3), "{dv} {dw}");
        }
        // No motion is a segment of no time that holds the pose; a tiny one plans too.
        let z = CartesianSegment::plan(&a, &a, 0.2).unwrap();
        let (dp, dr) = crate::control::kinematics::pose_error(&z.at(1.0), &a);
        assert!(z.duration_s < 1e-9 && dp < 1e-12 && dr < 1e-9, "{} {dp} {dr}", z.duration_s);
        let tiny = Isometry3::translation(1e-7, 0.0, 0.0) * a;
        assert!(CartesianSegment::plan(&a, &tiny, 0.2).unwrap().duration_s < 0.01);
    }

    #[test]
    fn slower_limits_take_longer() {
        let a = [0.0; 7];
        let b = [0.5; 7];
        assert!(Segment::plan(&a, &b, 0.1).unwrap().duration_s > Segment::plan(&a, &b, 0.5).unwrap().duration_s);
    }
}

//! The `osc` controller: a Ruckig Cartesian segment per TCP target, tracked at every physics step
//! by the native operational-space law (`osc_law.rs`, Deoxys's OSC_POSE) on the engine's own task
//! state, on either engine. A compliant controller: a target the arm cannot reach, or one a hinge
//! will not let it reach, is pulled towards as a spring would, never refused.

use nalgebra::Isometry3;

use super::controller::{steps_for, ControlError, Controller, Reach};
use super::osc_law::{osc_torques, OscGains, PoseRef};
use super::trajectory::CartesianSegment;
use crate::control::config::ControlConfig;
use crate::sim::{Engine, Inspect, SimError};

pub struct OscController<'a> {
    cfg: &'a ControlConfig,
    gains: OscGains,
    /// The commanded TCP pose: the end of the last segment.
    x_cmd: Isometry3<f64>,
    /// The configuration the nullspace term holds: the arm's when the controller took over.
    posture: [f64; 7],
}

impl<'a> OscController<'a> {
    /// Starts by holding the TCP and the arm where they are: where the grasp phase left them, so
    /// taking over from the grasp phase's joint hold does not jerk the arm.
    pub fn new(cfg: &'a ControlConfig, gains: OscGains, engine: &dyn Inspect) -> Result<Self, SimError> {
        Ok(Self { cfg, gains, x_cmd: engine.tcp_pose()?, posture: engine.arm_state()?.q })
    }
}

impl Controller for OscController<'_> {
    fn move_to(&mut self, engine: &mut dyn Engine, target: &Isometry3<f64>) -> Result<Reach, ControlError> {
        let seg = CartesianSegment::plan(&self.x_cmd, target, self.cfg.limit_scale)?;
        let t0 = engine.time();
        let n = steps_for(engine, seg.duration_s).max(1);
        let (posture, gains) = (&self.posture, &self.gains);
        engine.run_task(n, &mut |t, s, task| {
            let (pose, linear, angular) = seg.reference(t - t0);
            osc_torques(s, task, &PoseRef { pose, linear, angular }, posture, gains)
        })?;
        self.x_cmd = *target;
        Ok(Reach::Moved)
    }

    fn hold(&mut self, engine: &mut dyn Engine, seconds: f64) -> Result<(), SimError> {
        let r = PoseRef::at_rest(self.x_cmd);
        let (posture, gains) = (&self.posture, &self.gains);
        engine.run_task(steps_for(engine, seconds), &mut |_, s, task| osc_torques(s, task, &r, posture, gains))
    }
}

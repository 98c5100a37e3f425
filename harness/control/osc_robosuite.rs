//! The `osc-robosuite` controller: a Ruckig Cartesian segment per TCP target, tracked at every
//! physics step by robosuite's own OSC with its default gains (MuJoCo only), which compensates
//! gravity itself. What `control.controller: osc` meant before the native controller (`osc.rs`),
//! kept so those runs stay reproducible.

use nalgebra::Isometry3;

use super::controller::{steps_for, ControlError, Controller, Reach};
use super::trajectory::CartesianSegment;
use crate::control::config::ControlConfig;
use crate::sim::{Engine, Inspect, SimError};

pub struct RobosuiteOscController<'a> {
    cfg: &'a ControlConfig,
    /// The commanded TCP pose: the end of the last segment.
    x_cmd: Isometry3<f64>,
}

impl<'a> RobosuiteOscController<'a> {
    /// Starts by holding the TCP where it is: where the grasp phase left it, so taking over
    /// from the grasp phase's joint hold does not jerk the arm.
    pub fn new(cfg: &'a ControlConfig, engine: &dyn Inspect) -> Result<Self, SimError> {
        Ok(Self { cfg, x_cmd: engine.tcp_pose()? })
    }
}

impl Controller for RobosuiteOscController<'_> {
    fn move_to(&mut self, engine: &mut dyn Engine, target: &Isometry3<f64>) -> Result<Reach, ControlError> {
        let seg = CartesianSegment::plan(&self.x_cmd, target, self.cfg.limit_scale)?;
        let t0 = engine.time();
        let n = steps_for(engine, seg.duration_s).max(1);
        engine.run_pose(n, &mut |t| seg.at(t - t0))?;
        self.x_cmd = *target;
        Ok(Reach::Moved)
    }

    fn hold(&mut self, engine: &mut dyn Engine, seconds: f64) -> Result<(), SimError> {
        let x = self.x_cmd;
        engine.run_pose(steps_for(engine, seconds), &mut |_| x)
    }
}

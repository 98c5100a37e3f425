//! The plan step: how a flow becomes a motion. `policy::plan_from_flow` aligns the flow's
//! points step by step (Kabsch) into rigid transforms in the camera's frame, around the TCP; here
//! each is mapped to the robot's base frame and chained from the TCP's pose now, one TCP target
//! per plan step (X_{k+1} = T_k · X_k).

use nalgebra::Isometry3;

use super::ending::Ending;
use super::observe::Observation;
use super::Episode;
use crate::flow::Flow;
use crate::judge::failure::FailureLabel;
use crate::policy::plan_from_flow;
use crate::sim::Inspect;
use crate::video::draw::Overlay;

impl Episode<'_> {
    /// The step's TCP targets, in the base frame. A flow that cannot be aligned ends the episode
    /// as `model_error`.
    pub(super) fn plan(&mut self, flow: &Flow, obs: &Observation) -> Result<Vec<Isometry3<f64>>, Ending> {
        let policy = &self.spec.cfg.policy;
        let plan = self
            .tally
            .stages
            .time("kabsch", || plan_from_flow(flow, &obs.tcp_cam, policy))
            .map_err(|e| Ending::fail(FailureLabel::ModelError, format!("aligning the flow: {e}")))?;
        let camera = self.camera;
        let start_x = self.engine.tcp_pose()?;
        let targets: Vec<Isometry3<f64>> = plan
            .steps
            .iter()
            .scan(start_x, |x, t_cam| {
                *x = camera * t_cam * camera.inverse() * *x;
                Some(*x)
            })
            .collect();
        let tracks = flow.tracks.iter().map(|t| t.iter().map(|p| camera * p).collect()).collect();
        let path = std::iter::once(start_x).chain(targets.iter().copied()).collect();
        self.engine.recorder.step_planned(Some(Overlay { tracks, path }));
        Ok(targets)
    }
}

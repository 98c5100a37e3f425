//! The execute step: each TCP target is one rest-to-rest Ruckig segment of the configured
//! controller (joint-space through the IK, or the engine's OSC), then the arm holds for
//! `control.settle_s`. A target the IK cannot reach cuts the step short; `control.ik.max_failures`
//! of them end the episode as `ik_failure`.

use nalgebra::Isometry3;

use super::ending::Ending;
use super::Episode;
use crate::control::controller::Reach;
use crate::control::kinematics::{pose_error, IkResult};
use crate::judge::failure::FailureLabel;
use crate::sim::Inspect;

impl Episode<'_> {
    pub(super) fn execute(&mut self, targets: &[Isometry3<f64>]) -> Result<(), Ending> {
        let cfg = &self.spec.cfg.control;
        let mut commanded = None;
        for &x in targets {
            if let Reach::Unreachable(sol) = self.ctl.move_to(&mut self.engine, &x)? {
                self.ik_failures += 1;
                if self.ik_failures >= cfg.ik.max_failures {
                    return Err(Ending::fail(FailureLabel::IkFailure, self.ik_message(&sol)));
                }
                break;
            }
            commanded = Some(x);
        }
        self.ctl.hold(&mut self.engine, cfg.settle_s)?;
        // Tracking error: the last target this step commanded against the engine's own TCP,
        // once the step has settled.
        if let Some(want) = commanded {
            let (dp, dr) = pose_error(&want, &self.engine.tcp_pose()?);
            self.tally.record.track_err_mm.push(dp * 1e3);
            self.tally.record.track_err_deg.push(dr);
        }
        Ok(())
    }

    fn ik_message(&self, sol: &IkResult) -> String {
        format!(
            "{} IK failures (last {:.1} mm, {:.1}° off; joint margin {:.3} rad; q {:?})",
            self.ik_failures,
            sol.pos_err_m * 1e3,
            sol.rot_err_deg,
            self.kin.margin(&sol.q),
            sol.q.map(|v| (v * 100.0).round() / 100.0)
        )
    }
}

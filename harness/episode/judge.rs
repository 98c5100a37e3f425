//! The judge step, after each policy step's motion: the hold check, the task kind's release and
//! settle, the verdict, and the failure checks. This is where an episode ends (success, a drop,
//! a joint pushed past its limit, the sim-time budget); the budget of policy steps and the wall
//! time end it in `mod.rs`, the grasp phase and the model's errors in their own steps.

use super::ending::{Ending, StepChecks, StepError};
use super::release::{is_held, let_go, release_due, settle_chunk, settle_speed, RELEASE_CHUNK_S, RELEASE_WAIT_S};
use super::task_kind::{Release, Settle};
use super::Episode;
use crate::judge::criteria::{evaluate, update_settled, Verdict};
use crate::judge::state::{object_state, ReleaseState};
use crate::scene::TrialScene;
use crate::sim::measure::PartStart;
use crate::sim::{Engine, Inspect, Step};
use crate::spec::task::Criterion;

/// The task's measure and verdict from the engine's current state.
pub fn judge_state(
    engine: &dyn Engine,
    trial: &TrialScene,
    start: &PartStart,
    release: ReleaseState,
    criterion: &Criterion,
) -> Result<Verdict, StepError> {
    let state = object_state(engine, trial, start, release)?;
    Ok(evaluate(criterion, &state)?)
}

impl Episode<'_> {
    fn verdict(&self) -> Result<Verdict, StepError> {
        judge_state(&self.engine, &self.trial, &self.start, self.release, &self.spec.task.success)
    }

    /// Judges the step that just ran: `Err` with the ending when the episode is over.
    pub(super) fn judge(&mut self) -> Result<(), Ending> {
        // Whether the hand still holds what it carries, judged before the release: an object
        // that slipped out earlier was dropped, wherever it landed.
        let holding = self.kind.hold.applies(self.release.released);
        let dropped = holding && !is_held(&self.engine, &self.trial, self.grip_m)?;
        let may_release = !self.release.released && !dropped && self.kind.release != Release::Never;
        if may_release && release_due(&self.engine, &self.trial, self.kind.release, &self.spec.task.success)? {
            let_go(&mut self.engine, &self.trial, self.kind.release)?;
            self.release.released = true;
        }
        if self.release.released && self.kind.settle == Settle::AfterRelease {
            self.settle()?;
        }
        let verdict = self.verdict()?;
        let task = self.spec.task;
        let r = &mut self.tally.record;
        r.measure = Some(verdict.measure);
        r.sim_time_s = self.engine.time() - self.t0;
        if verdict.success {
            return Err(Ending::Success);
        }
        let arm = self.engine.arm_state()?;
        let kin = self.kin;
        let checks = StepChecks {
            past_joint_limit: (0..7).any(|i| arm.q[i] < kin.lower[i] - 0.02 || arm.q[i] > kin.upper[i] + 0.02),
            dropped,
            over_sim_time: self.tally.record.sim_time_s > task.budget.sim_time_s,
        };
        match checks.ending(task.budget.sim_time_s) {
            Some(ending) => Err(ending),
            None => Ok(()),
        }
    }

    /// After a release: the arm holds while the part comes to rest, judged chunk by chunk, for up
    /// to `RELEASE_WAIT_S` or until it succeeds.
    fn settle(&mut self) -> Result<(), StepError> {
        let Some(settle_speed_mps) = settle_speed(&self.spec.task.success) else { return Ok(()) };
        let mut waited = 0.0;
        while waited < RELEASE_WAIT_S {
            let speed = settle_chunk(&mut self.engine, self.ctl.as_mut(), &self.trial)?;
            waited += RELEASE_CHUNK_S;
            self.release.settled_s = update_settled(self.release.settled_s, speed, settle_speed_mps, RELEASE_CHUNK_S);
            if self.verdict()?.success {
                break;
            }
        }
        Ok(())
    }
}

//! How an episode ends, before it becomes a record: success, or a failure label with its
//! message. Every step returns `Result<_, Ending>`: `Ok` goes on, `Err` ends the episode, and
//! every error from inside the engine, the grasp phase, the judge or the reference becomes the
//! ending its label says (`StepError::ending`).

use crate::control::controller::ControlError;
use crate::flow::FlowError;
use crate::grasp::GraspError;
use crate::judge::criteria::JudgeError;
use crate::judge::failure::FailureLabel;
use crate::sim::SimError;

use crate::observe::scan::ScanError;

/// How an episode ended: a success has no label, a failure always has one and its message, so
/// no ending can be both or neither.
#[derive(Debug)]
pub enum Ending {
    Success,
    Failure { label: FailureLabel, message: String },
}

impl Ending {
    pub fn fail(label: FailureLabel, message: impl Into<String>) -> Self {
        Ending::Failure { label, message: message.into() }
    }
}

/// What stops an episode from inside the engine, the grasp phase, the judge or the reference,
/// before it becomes a label.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Grasp(#[from] GraspError),
    #[error(transparent)]
    Observation(#[from] ScanError),
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The criterion did not fit the measured state: tasks.yaml's validation rules that out, so
    /// this is a harness bug.
    #[error("judge: {0}")]
    Judge(#[from] JudgeError),
    /// The oracle's flow for the step's query points, the reference for ADE/FDE, failed.
    #[error("the reference oracle: {0}")]
    Reference(FlowError),
}

fn sim_label(e: &SimError) -> FailureLabel {
    match e {
        SimError::Unstable { .. } => FailureLabel::UnstableSim,
        _ => FailureLabel::SimCrash,
    }
}

impl StepError {
    pub fn ending(self) -> Ending {
        match self {
            StepError::Sim(e) | StepError::Grasp(GraspError::Sim(e)) | StepError::Control(ControlError::Sim(e)) => {
                Ending::fail(sim_label(&e), e.to_string())
            }
            StepError::Grasp(e) => Ending::fail(FailureLabel::IkFailure, format!("grasp phase: {e}")),
            StepError::Observation(ScanError::Sim(e)) => Ending::fail(sim_label(&e), format!("observation: {e}")),
            // The scan's own checks fail only on the harness's options or on buffers its backends
            // shaped wrong: the engine did nothing wrong.
            StepError::Observation(e @ ScanError::Observe(_)) => Ending::fail(FailureLabel::HarnessError, format!("observation: {e}")),
            // None of these happens in a committed run: each is the harness's own bug, not the engine's.
            StepError::Control(e) => Ending::fail(FailureLabel::HarnessError, format!("control: {e}")),
            e @ (StepError::Judge(_) | StepError::Reference(_)) => Ending::fail(FailureLabel::HarnessError, e.to_string()),
        }
    }
}

/// `?` on any step error ends the episode with its label.
macro_rules! ends_the_episode {
    ($($error:ty),*) => {$(
        impl From<$error> for Ending {
            fn from(e: $error) -> Self {
                StepError::from(e).ending()
            }
        }
    )*};
}
ends_the_episode!(SimError, GraspError, ScanError, ControlError, JudgeError);

impl From<StepError> for Ending {
    fn from(e: StepError) -> Self {
        e.ending()
    }
}

/// The failure checks after a policy step that did not succeed.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepChecks {
    /// An arm joint was pushed past its limit (with 0.02 rad of slack).
    pub past_joint_limit: bool,
    /// The object the hand carried left it.
    pub dropped: bool,
    /// The closed loop used up the task's sim-time budget.
    pub over_sim_time: bool,
}

impl StepChecks {
    /// The label the episode ends with: the first that applies, in the closed list's order.
    pub fn label(&self) -> Option<FailureLabel> {
        let applies = [
            (self.past_joint_limit, FailureLabel::JointLimit),
            (self.dropped, FailureLabel::ObjectDropped),
            (self.over_sim_time, FailureLabel::Timeout),
        ];
        FailureLabel::first(&applies.iter().filter(|(on, _)| *on).map(|&(_, l)| l).collect::<Vec<_>>())
    }

    /// The ending for the first check that applies, `budget_s` being the task's sim-time budget.
    pub fn ending(&self, budget_s: f64) -> Option<Ending> {
        let label = self.label()?;
        let message = match label {
            FailureLabel::JointLimit => "an arm joint was pushed past its limit".into(),
            FailureLabel::ObjectDropped => "the object left the gripper".into(),
            _ => format!("over the {budget_s} s sim-time budget"),
        };
        Some(Ending::fail(label, message))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::kinematics::KinematicsError;
    use crate::flow::ModelFailure;
    use crate::observe::ObserveError;

    // Regression: object_dropped used to be checked before joint_limit, against the closed
    // list's order (issue #12).
    #[test]
    fn step_checks_follow_the_closed_lists_order() {
        let all = StepChecks { past_joint_limit: true, dropped: true, over_sim_time: true };
        assert_eq!(all.label(), Some(FailureLabel::JointLimit));
        let c = StepChecks { dropped: true, over_sim_time: true, ..Default::default() };
        assert_eq!(c.label(), Some(FailureLabel::ObjectDropped));
        let c = StepChecks { over_sim_time: true, ..Default::default() };
        assert_eq!(c.label(), Some(FailureLabel::Timeout));
        assert_eq!(StepChecks::default().label(), None);
        assert!(StepChecks::default().ending(60.0).is_none());
    }

    #[test]
    fn judge_reference_and_controller_errors_are_the_harnesss_own() {
        let label_of = |e: StepError, starts: &str| match e.ending() {
            Ending::Failure { label, message } => {
                assert!(message.starts_with(starts), "{message}");
                Some(label)
            }
            Ending::Success => None,
        };
        let judge = StepError::Judge(JudgeError::MissingField { criterion: "placed", field: "height_m" });
        assert_eq!(label_of(judge, "judge: "), Some(FailureLabel::HarnessError));
        let reference = StepError::Reference(ModelFailure::NoPrivileged.into());
        assert_eq!(label_of(reference, "the reference oracle: "), Some(FailureLabel::HarnessError));
        let control = StepError::Control(KinematicsError::NoFrame("tcp".into()).into());
        assert_eq!(label_of(control, ""), Some(FailureLabel::HarnessError));
        let engine = StepError::Control(SimError::Python("gone".into()).into());
        assert_eq!(label_of(engine, ""), Some(FailureLabel::SimCrash));
        let unstable = StepError::Sim(SimError::Unstable { time_s: 1.0 });
        assert_eq!(label_of(unstable, ""), Some(FailureLabel::UnstableSim));
    }

    #[test]
    fn a_scans_own_errors_are_the_harnesss_and_the_engines_stay_the_engines() {
        let label_of = |e: ScanError| match StepError::from(e).ending() {
            Ending::Failure { label, message } => {
                assert!(message.starts_with("observation: "), "{message}");
                Some(label)
            }
            Ending::Success => None,
        };
        let buffer = ObserveError::BufferSize { buffer: "depth", expected: 48, actual: 47 };
        assert_eq!(label_of(buffer.into()), Some(FailureLabel::HarnessError));
        let option = ObserveError::InvalidOption { field: "stride", reason: "must be at least 1".into() };
        assert_eq!(label_of(option.into()), Some(FailureLabel::HarnessError));
        assert_eq!(label_of(SimError::Python("render failed".into()).into()), Some(FailureLabel::SimCrash));
        assert_eq!(label_of(SimError::Unstable { time_s: 2.0 }.into()), Some(FailureLabel::UnstableSim));
    }
}

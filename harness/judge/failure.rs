//! The closed set of failure labels (docs/conventions.md), in precedence order: the first that applies wins.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[serde(rename_all = "snake_case")]
pub enum FailureLabel {
    SimCrash,
    /// A bug of the harness's own, not the engine's: the judge, the reference oracle or the
    /// controller failed where their inputs rule that out. Reports count it as any failure.
    HarnessError,
    TimeoutWall,
    ModelError,
    UnstableSim,
    /// The harness's grasp phase moved the task measure past its limit (`judge::grasp_phase`):
    /// the harness's fault, not the model's, so reports count it apart.
    GraspDisturbed,
    IkFailure,
    JointLimit,
    ObjectDropped,
    NoQueryPoints,
    Timeout,
}

impl FailureLabel {
    pub const ALL: [FailureLabel; 11] = [
        FailureLabel::SimCrash,
        FailureLabel::HarnessError,
        FailureLabel::TimeoutWall,
        FailureLabel::ModelError,
        FailureLabel::UnstableSim,
        FailureLabel::GraspDisturbed,
        FailureLabel::IkFailure,
        FailureLabel::JointLimit,
        FailureLabel::ObjectDropped,
        FailureLabel::NoQueryPoints,
        FailureLabel::Timeout,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            FailureLabel::SimCrash => "sim_crash",
            FailureLabel::HarnessError => "harness_error",
            FailureLabel::TimeoutWall => "timeout_wall",
            FailureLabel::ModelError => "model_error",
            FailureLabel::UnstableSim => "unstable_sim",
            FailureLabel::GraspDisturbed => "grasp_disturbed",
            FailureLabel::IkFailure => "ik_failure",
            FailureLabel::JointLimit => "joint_limit",
            FailureLabel::ObjectDropped => "object_dropped",
            FailureLabel::NoQueryPoints => "no_query_points",
            FailureLabel::Timeout => "timeout",
        }
    }

    /// The label named `name` (its `as_str`).
    pub fn named(name: &str) -> Result<FailureLabel, UnknownLabel> {
        FailureLabel::ALL.into_iter().find(|l| l.as_str() == name).ok_or_else(|| UnknownLabel(name.to_string()))
    }

    /// The label that wins among several that apply at once: the first in precedence order.
    pub fn first(labels: &[FailureLabel]) -> Option<FailureLabel> {
        labels.iter().copied().min()
    }
}

/// A name that is no failure label.
#[derive(Debug, thiserror::Error)]
#[error("unknown failure label `{name}`; the labels are {}", FailureLabel::ALL.map(|l| l.as_str()).join(", "), name = .0)]
pub struct UnknownLabel(pub String);

impl std::str::FromStr for FailureLabel {
    type Err = UnknownLabel;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        FailureLabel::named(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_follows_the_design_table() {
        use FailureLabel::*;
        assert_eq!(FailureLabel::first(&[Timeout, ModelError, IkFailure]), Some(ModelError));
        assert_eq!(FailureLabel::first(&[NoQueryPoints, ObjectDropped]), Some(ObjectDropped));
        assert_eq!(FailureLabel::first(&[ObjectDropped, JointLimit]), Some(JointLimit));
        assert_eq!(FailureLabel::first(&[IkFailure, GraspDisturbed]), Some(GraspDisturbed));
        assert_eq!(FailureLabel::first(&[TimeoutWall, HarnessError, SimCrash]), Some(SimCrash));
        assert_eq!(FailureLabel::first(&[ModelError, TimeoutWall, HarnessError]), Some(HarnessError));
        assert_eq!(FailureLabel::first(&[]), None);
        let names: Vec<_> = FailureLabel::ALL.iter().map(|l| l.as_str()).collect();
        assert_eq!(
            names,
            [
                "sim_crash",
                "harness_error",
                "timeout_wall",
                "model_error",
                "unstable_sim",
                "grasp_disturbed",
                "ik_failure",
                "joint_limit",
                "object_dropped",
                "no_query_points",
                "timeout"
            ]
        );
        // `ALL` is in the enum's order, which `first` ranks by.
        assert!(FailureLabel::ALL.windows(2).all(|w| w[0] < w[1]));
        for l in FailureLabel::ALL {
            assert_eq!(serde_json::to_string(&l).unwrap(), format!("\"{}\"", l.as_str()));
        }
    }
}

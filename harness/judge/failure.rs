//! The closed set of failure labels (DESIGN.md §1b), in precedence order: the first that applies wins.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[serde(rename_all = "snake_case")]
pub enum FailureLabel {
    SimCrash,
    TimeoutWall,
    ModelError,
    UnstableSim,
    IkFailure,
    JointLimit,
    ObjectDropped,
    NoQueryPoints,
    Timeout,
}

impl FailureLabel {
    pub const ALL: [FailureLabel; 9] = [
        FailureLabel::SimCrash,
        FailureLabel::TimeoutWall,
        FailureLabel::ModelError,
        FailureLabel::UnstableSim,
        FailureLabel::IkFailure,
        FailureLabel::JointLimit,
        FailureLabel::ObjectDropped,
        FailureLabel::NoQueryPoints,
        FailureLabel::Timeout,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            FailureLabel::SimCrash => "sim_crash",
            FailureLabel::TimeoutWall => "timeout_wall",
            FailureLabel::ModelError => "model_error",
            FailureLabel::UnstableSim => "unstable_sim",
            FailureLabel::IkFailure => "ik_failure",
            FailureLabel::JointLimit => "joint_limit",
            FailureLabel::ObjectDropped => "object_dropped",
            FailureLabel::NoQueryPoints => "no_query_points",
            FailureLabel::Timeout => "timeout",
        }
    }

    /// The label that wins among several that apply at once: the first in precedence order.
    pub fn first(labels: &[FailureLabel]) -> Option<FailureLabel> {
        labels.iter().copied().min()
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
        assert_eq!(FailureLabel::first(&[]), None);
        let names: Vec<_> = FailureLabel::ALL.iter().map(|l| l.as_str()).collect();
        assert_eq!(names[0], "sim_crash");
        assert_eq!(names[8], "timeout");
        assert_eq!(serde_json::to_string(&UnstableSim).unwrap(), "\"unstable_sim\"");
    }
}

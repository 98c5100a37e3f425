//! What each kind of task asks of the loop besides observe → predict → plan → execute → judge:
//! one row per `Action`, so that a new kind of task is a new row here (and, for a new release,
//! its rule in `release.rs`), never a branch through the loop. The thresholds themselves are the
//! task's data (its `success` criterion in tasks.yaml); this table says only which rules apply.

use crate::spec::task::Action;

/// When the loop checks that the hand still holds what it carries (`release::is_held`); an object
/// that left the hand ends the episode as `object_dropped`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoldCheck {
    /// The hand carries nothing the task needs held (doors, drawers, pushes, the welded cloth).
    Never,
    /// After every policy step (pickup: the object must stay in the hand).
    Always,
    /// Until the harness lets go (putdown: after the release the object is meant to be free).
    UntilReleased,
}

/// When and how the harness lets go: the flow carries no gripper command, so the release is part
/// of the protocol (`release::release_due`, `release::let_go`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Release {
    /// Nothing is ever let go.
    Never,
    /// putdown: open the hand once the object's bottom is within `RELEASE_HEIGHT_M` of the table.
    OpenHandNearTable,
    /// The fold: switch the assisted grasp off once the grasped edge lies over the far edge
    /// (the `folded` criterion's `within_m` and `release_height_m`).
    DetachOverFarEdge,
}

/// How a released part is judged: every policy step after the release, the arm holds while the
/// part comes to rest, in chunks, each judged (`release::settle_chunk`), for up to
/// `RELEASE_WAIT_S`, with the criterion's `settle_speed_mps` as the speed of rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Settle {
    /// The part is judged as it is after each policy step.
    No,
    /// The part is judged as it settles after the release.
    AfterRelease,
}

/// The loop's rules for one kind of task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskKind {
    pub hold: HoldCheck,
    pub release: Release,
    pub settle: Settle,
}

const ACT_ONLY: TaskKind = TaskKind { hold: HoldCheck::Never, release: Release::Never, settle: Settle::No };

/// The table. tasks.yaml's validation ties each action to its criterion (putdown is judged by
/// `placed`, the fold by `folded`), so the rows' rules always find the thresholds they need.
pub fn task_kind(action: Action) -> TaskKind {
    match action {
        Action::Open | Action::Close | Action::Push => ACT_ONLY,
        Action::Pickup => TaskKind { hold: HoldCheck::Always, ..ACT_ONLY },
        Action::Putdown => TaskKind { hold: HoldCheck::UntilReleased, release: Release::OpenHandNearTable, settle: Settle::AfterRelease },
        Action::Fold => TaskKind { hold: HoldCheck::Never, release: Release::DetachOverFarEdge, settle: Settle::AfterRelease },
    }
}

impl HoldCheck {
    /// Whether the hold is checked now, `released` saying whether the harness has let go.
    pub fn applies(self, released: bool) -> bool {
        match self {
            HoldCheck::Never => false,
            HoldCheck::Always => true,
            HoldCheck::UntilReleased => !released,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_putdown_and_the_fold_let_go_and_settle() {
        let all = [Action::Open, Action::Close, Action::Pickup, Action::Putdown, Action::Push, Action::Fold];
        for a in all {
            let k = task_kind(a);
            let lets_go = matches!(a, Action::Putdown | Action::Fold);
            assert_eq!(k.release != Release::Never, lets_go, "{a:?}");
            assert_eq!(k.settle == Settle::AfterRelease, lets_go, "{a:?}");
        }
    }

    #[test]
    fn the_hold_is_checked_for_pickup_always_and_for_putdown_until_the_release() {
        assert!(task_kind(Action::Pickup).hold.applies(true));
        assert!(task_kind(Action::Putdown).hold.applies(false));
        assert!(!task_kind(Action::Putdown).hold.applies(true));
        assert!(!task_kind(Action::Fold).hold.applies(false));
        assert!(!task_kind(Action::Open).hold.applies(false));
    }
}

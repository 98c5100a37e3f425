//! Tests that catch a harness that cheats: doing nothing must fail every task, and flow run
//! backwards must fail every open and close task.

use flowbench::judge::failure::FailureLabel;

use crate::util::{all_task_ids, episode, is_open_or_close};

#[test]
fn the_null_model_fails_every_task() {
    for id in all_task_ids() {
        let r = episode(&id, 0, "null");
        assert!(!r.success, "{id}: `null` succeeded (measure {:?}) — the task can be won by waiting", r.measure);
        // Doing nothing may only end by the budget or by losing sight of the object, never by a
        // model or engine fault.
        assert!(
            matches!(r.failure, Some(FailureLabel::Timeout | FailureLabel::NoQueryPoints)),
            "{id}: null ended with {:?}: {:?}",
            r.failure,
            r.message
        );
    }
}

#[test]
fn reversed_flow_fails_every_open_and_close_task() {
    for id in all_task_ids().into_iter().filter(|id| is_open_or_close(id)) {
        let r = episode(&id, 0, "reversed");
        assert!(!r.success, "{id}: reversed flow succeeded (measure {:?})", r.measure);
    }
}

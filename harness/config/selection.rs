//! Whether one recorded config ran a part of another's episodes: the same config but for which
//! tasks and how many trials (`run.tasks`, `run.trials`), each task it defines defined the same.
//! A trial's seed depends only on the base seed, the task and the trial number, so such a run's
//! episodes are the other's (task, trial) episodes, the same scenes (`reproduce --rerun`, and
//! `leaderboard --rank`, which first takes out of both what only names the model).

use serde_json::Value;

use super::diff::config_diff;
use super::TASK_DEFINITIONS_KEY;

/// The keys a part may set apart from the whole: which of its episodes ran.
pub const SELECTION_KEYS: [&str; 2] = ["run.trials", "run.tasks"];

/// How the config `part` differs from `whole` in anything but [`SELECTION_KEYS`], as
/// `dotted.key: whole's → part's` ([`config_diff`]), the task definitions first. Every task,
/// object and scene `part` defines must be `whole`'s entry of that id; `part` may define fewer.
/// Empty: `part` ran a part of `whole`'s episodes.
pub fn selection_diff(whole: &Value, part: &Value) -> Vec<String> {
    let (mut whole, mut part) = (whole.clone(), part.clone());
    let (ours, ran) = (take_definitions(&mut whole), take_definitions(&mut part));
    let mut diff = definitions_diff(&ours, &ran);
    // `run.tasks[1]: …` too: lists of one length are compared item by item.
    let selection = |d: &String| SELECTION_KEYS.iter().any(|k| d.strip_prefix(k).is_some_and(|rest| rest.starts_with([':', '['])));
    diff.extend(config_diff(&whole, &part).into_iter().filter(|d| !selection(d)));
    diff
}

/// The task definitions a config records, taken out of it (`Null` when it has none).
fn take_definitions(config: &mut Value) -> Value {
    config.as_object_mut().and_then(|c| c.remove(TASK_DEFINITIONS_KEY)).unwrap_or(Value::Null)
}

/// How `part`'s task definitions differ from `whole`'s: every task, object and scene `part`
/// defines must be `whole`'s entry of that id.
fn definitions_diff(whole: &Value, part: &Value) -> Vec<String> {
    let (Some(ours), Some(ran)) = (whole.as_object(), part.as_object()) else {
        let has = |v: &Value| if v.is_null() { "none" } else { "some" };
        return if whole == part { Vec::new() } else { vec![format!("{TASK_DEFINITIONS_KEY}: {} recorded → {}", has(whole), has(part))] };
    };
    let mut out = Vec::new();
    for (section, entries) in ran {
        let Some(list) = entries.as_array() else {
            out.extend(
                config_diff(&ours.get(section).cloned().unwrap_or(Value::Null), entries)
                    .into_iter()
                    .map(|d| format!("{TASK_DEFINITIONS_KEY}.{section}{d}")),
            );
            continue;
        };
        let theirs = ours.get(section).and_then(Value::as_array).cloned().unwrap_or_default();
        for e in list {
            let id = e.get("id").and_then(Value::as_str).unwrap_or("?");
            match theirs.iter().find(|c| c.get("id") == e.get("id")) {
                None => out.push(format!("{TASK_DEFINITIONS_KEY}.{section}.{id}: not in the committed run")),
                Some(c) => out.extend(config_diff(c, e).into_iter().map(|d| format!("{TASK_DEFINITIONS_KEY}.{section}.{id}.{d}"))),
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn defs(tasks: &[(&str, f64)]) -> Value {
        let tasks: Vec<Value> = tasks.iter().map(|(id, m)| serde_json::json!({"id": id, "success": {"min_m": m}})).collect();
        serde_json::json!({"version": 1, "tasks": tasks, "objects": [], "scenes": []})
    }

    fn config(trials: u32, tasks: Option<&[&str]>, seed: u64, defs: Value) -> Value {
        serde_json::json!({"run": {"trials": trials, "tasks": tasks, "seed": seed}, TASK_DEFINITIONS_KEY: defs})
    }

    #[test]
    fn a_part_may_run_fewer_tasks_and_trials_and_nothing_else_may_differ() {
        let whole = config(10, None, 0, defs(&[("safe-open", 0.1), ("drawer-close", 0.2)]));
        let part = config(3, Some(&["drawer-close"]), 0, defs(&[("drawer-close", 0.2)]));
        assert_eq!(selection_diff(&whole, &part), Vec::<String>::new());
        // Two parts of as many tasks, in another order or others: still parts.
        let two = config(3, Some(&["safe-open", "drawer-close"]), 0, defs(&[("drawer-close", 0.2)]));
        let other_two = config(2, Some(&["drawer-close", "safe-open"]), 0, defs(&[("drawer-close", 0.2)]));
        assert_eq!(selection_diff(&two, &other_two), Vec::<String>::new());
        let other_seed = config(3, Some(&["drawer-close"]), 1, defs(&[("drawer-close", 0.2)]));
        assert_eq!(selection_diff(&whole, &other_seed), ["run.seed: 0 → 1"]);
        let edited = config(3, Some(&["drawer-close"]), 0, defs(&[("drawer-close", 0.3)]));
        assert_eq!(selection_diff(&whole, &edited), ["task_definitions.tasks.drawer-close.success.min_m: 0.2 → 0.3"]);
        let unknown = config(3, None, 0, defs(&[("laptop-close", 0.2)]));
        assert_eq!(selection_diff(&whole, &unknown), ["task_definitions.tasks.laptop-close: not in the committed run"]);
        let older = serde_json::json!({"run": {"trials": 3, "tasks": null, "seed": 0}});
        assert_eq!(selection_diff(&whole, &older), ["task_definitions: some recorded → none"]);
    }
}

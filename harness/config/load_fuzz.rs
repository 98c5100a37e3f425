//! Generated configs (docs/testing.md, "Generated bad input"): flowbench.yaml broken by edits as a
//! `--config` overlay, and random `--set key=value` strings (real keys with bad values, made-up
//! keys, any text at all), are refused in one line naming the file or the `--set`, or load to a
//! config whose `config.json` reads back to the same tree (what `--resume` compares).

use std::sync::OnceLock;

use proptest::prelude::*;
use serde_json::Value;

use super::load::load_config;
use super::TASK_DEFINITIONS_KEY;
use crate::spec::fuzz::{apply, bad_yaml_value, config, edits, one_line_naming};
use crate::spec::load::SpecError;

pub(crate) use super::test_files::base;
use super::test_files::root;

/// The dotted key of every leaf of the default config tree, list items by index.
pub(crate) fn leaf_keys() -> &'static [String] {
    static KEYS: OnceLock<Vec<String>> = OnceLock::new();
    KEYS.get_or_init(|| {
        fn walk(v: &Value, prefix: &str, out: &mut Vec<String>) {
            let join = |k: &str| if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") };
            match v {
                Value::Object(m) => m.iter().for_each(|(k, x)| walk(x, &join(k), out)),
                Value::Array(a) if !a.is_empty() => a.iter().enumerate().for_each(|(i, x)| walk(x, &join(&i.to_string()), out)),
                _ => out.push(prefix.to_string()),
            }
        }
        let (_, tree) = load_config(&base(), None, &[]).expect("flowbench.yaml loads");
        let mut out = Vec::new();
        walk(&tree, "", &mut out);
        out
    })
}

/// What a run records of the tasks it runs: here, safe-open's definitions.
fn definitions() -> &'static Value {
    static DEFS: OnceLock<Value> = OnceLock::new();
    DEFS.get_or_init(|| {
        let tasks = crate::spec::load_tasks(&root().join("tasks.yaml")).expect("tasks.yaml loads");
        serde_json::to_value(tasks.definitions(&["safe-open".to_string()])).expect("definitions serialise")
    })
}

/// A `--set` argument: a real key (or a parent of one) with a bad value, a made-up key, or any text.
pub(crate) fn set_arg() -> impl Strategy<Value = String> {
    let real = (any::<prop::sample::Index>(), any::<bool>(), bad_yaml_value()).prop_map(|(i, parent, v)| {
        let key = i.get(leaf_keys());
        let key = if parent { key.rsplit_once('.').map_or(key.as_str(), |(p, _)| p) } else { key.as_str() };
        format!("{key}={v}")
    });
    prop_oneof![
        6 => real,
        2 => ("[a-z_.0-9\\[\\] ]{0,24}", bad_yaml_value()).prop_map(|(k, v)| format!("{k}={v}")),
        2 => "\\PC{0,32}",
        1 => any::<String>(),
    ]
}

/// A load's outcome as every load must give it: a refusal in one line naming one of `names`, or
/// a tree that, written as `config.json` and loaded again, is the same tree.
pub(crate) fn loads_or_refuses(result: Result<(super::Config, Value), SpecError>, names: &[&str], tag: &str) -> Result<(), TestCaseError> {
    match result {
        Err(e) => one_line_naming(&e.to_string(), names),
        Ok((_, mut tree)) => {
            // As a run records it: with the definitions of its tasks, so its tasks file is not
            // looked for beside config.json.
            tree[TASK_DEFINITIONS_KEY] = definitions().clone();
            let saved = std::env::temp_dir().join(format!("flowbench-fuzz-{tag}-{}.json", std::process::id()));
            std::fs::write(&saved, serde_json::to_string(&tree).expect("a tree serialises")).unwrap();
            let again = load_config(&saved, None, &[]);
            std::fs::remove_file(&saved).unwrap();
            match again {
                Ok((_, back)) => prop_assert_eq!(back, tree, "config.json does not read back to its tree"),
                Err(e) => prop_assert!(false, "loaded, but its config.json is refused: {e}"),
            }
            Ok(())
        }
    }
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn an_edited_config_overlay_is_refused_in_one_line_naming_it(edits in edits()) {
        let text = std::fs::read_to_string(base()).unwrap();
        let overlay = std::env::temp_dir().join(format!("flowbench-fuzz-overlay-{}.yaml", std::process::id()));
        std::fs::write(&overlay, apply(&text, &edits)).unwrap();
        let result = load_config(&base(), Some(&overlay), &[]);
        std::fs::remove_file(&overlay).unwrap();
        let names = [overlay.display().to_string(), base().display().to_string()];
        loads_or_refuses(result, &[&names[0], &names[1]], "overlay")?;
    }

    #[test]
    fn a_bad_set_is_refused_in_one_line_naming_it(sets in prop::collection::vec(set_arg(), 1..4)) {
        let result = load_config(&base(), None, &sets);
        // A refusal names the --set it blames, by its key as typed, or flowbench.yaml.
        let mut names: Vec<String> = sets.iter().map(|s| s.split_once('=').map_or(s.as_str(), |(k, _)| k).trim().to_string()).collect();
        names.retain(|k| !k.is_empty());
        names.push("--set".into());
        names.push(base().display().to_string());
        loads_or_refuses(result, &names.iter().map(String::as_str).collect::<Vec<_>>(), "sets")?;
    }
}

#[test]
fn every_leaf_key_of_the_default_tree_is_found() {
    assert!(leaf_keys().len() > 50, "{:?}", leaf_keys());
    assert!(leaf_keys().iter().any(|k| k == "control.kp.2"), "{:?}", leaf_keys());
}

//! Generated tasks files (docs/testing.md, "Generated bad input"): the project's tasks.yaml and
//! the smallest valid fixture, broken by edits, are refused in one line that ends with the file,
//! or load to definitions that survive `config.json` (JSON) and back; any subset of the real
//! tasks, written as YAML, loads back to itself.

use std::path::{Path, PathBuf};

use proptest::prelude::*;

use super::fuzz::{anywhere, apply, apply_bytes, byte_edit, config, edits, one_line_naming};
use super::load::{load_tasks, parse_tasks};
use super::task::TaskFile;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn text(name: &str) -> String {
    std::fs::read_to_string(root().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// What every load, good or bad, must give: a refusal in one line ending with the file, or a
/// file whose definitions a run can record and read back unchanged (so no NaN or infinity).
fn loads_or_refuses(result: Result<super::Tasks, super::SpecError>, path: &Path) -> Result<(), TestCaseError> {
    match result {
        Err(e) => {
            let msg = e.to_string();
            one_line_naming(&msg, &[&path.display().to_string()])?;
            prop_assert!(msg.ends_with(&path.display().to_string()), "does not end with the file: {msg}");
        }
        Ok(tasks) => {
            // As a run records them: the descriptions document a task and are not recorded.
            let ids: Vec<String> = tasks.ids().into_iter().map(String::from).collect();
            let recorded = tasks.definitions(&ids);
            let json = serde_json::to_string(&recorded).expect("a task file serialises");
            let back: Result<TaskFile, _> = serde_json::from_str(&json);
            prop_assert!(back.as_ref().is_ok_and(|b| *b == recorded), "loaded, but does not survive JSON: {back:?}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn an_edited_tasks_file_is_refused_in_one_line_or_survives_json(
        real in prop::bool::weighted(0.25),
        edits in edits(),
    ) {
        let name = if real { "tasks.yaml" } else { "tests/cases/valid-minimal.yaml" };
        let path = Path::new("fuzz/tasks.yaml");
        loads_or_refuses(parse_tasks(&apply(&text(name), &edits), path), path)?;
    }
}

proptest! {
    #![proptest_config(config(100))]

    #[test]
    fn a_tasks_file_of_bad_bytes_is_refused_in_one_line(edits in prop::collection::vec(byte_edit(), 1..4)) {
        let bytes = apply_bytes(text("tests/cases/valid-minimal.yaml").as_bytes(), &edits, anywhere);
        let path = std::env::temp_dir().join(format!("flowbench-fuzz-tasks-{}.yaml", std::process::id()));
        std::fs::write(&path, &bytes).unwrap();
        let result = load_tasks(&path);
        std::fs::remove_file(&path).unwrap();
        loads_or_refuses(result, &path)?;
    }

    #[test]
    fn any_subset_of_the_real_tasks_written_as_yaml_loads_back_to_itself(pick in prop::collection::vec(any::<bool>(), 18)) {
        let tasks = load_tasks(&root().join("tasks.yaml")).unwrap();
        let ids: Vec<String> = tasks.ids().iter().zip(&pick).filter(|(_, &p)| p).map(|(id, _)| id.to_string()).collect();
        prop_assume!(!ids.is_empty());
        let subset = tasks.definitions(&ids);
        let yaml = serde_saphyr::to_string(&subset).unwrap();
        let back = parse_tasks(&yaml, Path::new("subset.yaml")).unwrap_or_else(|e| panic!("{e}\n{yaml}"));
        prop_assert_eq!(back.file, subset);
    }
}

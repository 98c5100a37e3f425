//! Loading tasks.yaml into validated `Tasks`, and the `SpecError` all spec files (and the config
//! files) report.

use std::path::{Path, PathBuf};

use super::task::{ObjectSpec, SceneSpec, TaskFile, TaskSpec};
use super::validate::validate_task_file;
use super::yaml::describe_yaml_error;

/// An error in a spec file. The message names the field (a dotted path such as
/// `tasks.safe-open.pose.x_m`) and ends with the file's path.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    // `error`, not `source`: the message says it already, so an error chain must not repeat it.
    #[error("cannot read the file: {error}, {}", path.display())]
    Read { path: PathBuf, error: std::io::Error },
    /// Not valid YAML, or not the schema: `message` is the YAML parser's own (with its line and
    /// column), prefixed with the dotted field it points at when that can be found.
    #[error("{message}, in {}", path.display())]
    Parse { path: PathBuf, message: String },
    /// Parsed, but a value breaks a rule.
    #[error("{field}: {reason}, in {}", path.display())]
    Invalid { path: PathBuf, field: String, reason: String },
    /// A value a command's own flag gave (`--trials 0`) breaks a rule: named as the user typed
    /// it, not as the config key it stands for. `path` is the config it was loaded over.
    #[error("{flag}: {reason} ({field})")]
    Flag { path: PathBuf, flag: String, field: String, reason: String },
}

impl SpecError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            SpecError::Read { path, .. }
            | SpecError::Parse { path, .. }
            | SpecError::Invalid { path, .. }
            | SpecError::Flag { path, .. } => path,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// tasks.yaml

/// A loaded, validated tasks file.
#[derive(Debug, Clone, PartialEq)]
pub struct Tasks {
    pub file: TaskFile,
    pub path: PathBuf,
}

impl Tasks {
    pub fn task(&self, id: &str) -> Option<&TaskSpec> {
        self.file.tasks.iter().find(|t| t.id == id)
    }

    pub fn object(&self, id: &str) -> Option<&ObjectSpec> {
        self.file.objects.iter().find(|o| o.id == id)
    }

    pub fn scene(&self, id: &str) -> Option<&SceneSpec> {
        self.file.scenes.iter().find(|s| s.id == id)
    }

    /// The task ids, in file order.
    pub fn ids(&self) -> Vec<&str> {
        self.file.tasks.iter().map(|t| t.id.as_str()).collect()
    }

    /// The resolved definitions of the tasks `ids`: their entries with the objects and scenes
    /// they use, each in file order, as a tasks file of its own (what `config.json` records as
    /// `task_definitions`). Ids the file lacks are left out, and so are the descriptions: they
    /// document a task, they do not define it.
    pub fn definitions(&self, ids: &[String]) -> TaskFile {
        let tasks: Vec<TaskSpec> = self
            .file
            .tasks
            .iter()
            .filter(|t| ids.iter().any(|id| t.id == *id))
            .map(|t| TaskSpec { description: None, ..t.clone() })
            .collect();
        TaskFile {
            version: self.file.version,
            scenes: self.file.scenes.iter().filter(|s| tasks.iter().any(|t| t.scene == s.id)).cloned().collect(),
            objects: self.file.objects.iter().filter(|o| tasks.iter().any(|t| t.object == o.id)).cloned().collect(),
            tasks,
        }
    }
}

/// Reads, parses and validates a tasks file.
pub fn load_tasks(path: &Path) -> Result<Tasks, SpecError> {
    let text = read(path)?;
    parse_tasks(&text, path)
}

/// Parses and validates tasks-file text; `path` names it in errors.
pub fn parse_tasks(text: &str, path: &Path) -> Result<Tasks, SpecError> {
    let file: TaskFile = serde_saphyr::from_str(text)
        .map_err(|e| SpecError::Parse { path: path.to_path_buf(), message: describe_yaml_error::<TaskFile>(&e, text) })?;
    validate_task_file(&file, path)?;
    Ok(Tasks { file, path: path.to_path_buf() })
}

/// The text of a spec or config file; the error names it.
pub fn read(path: &Path) -> Result<String, SpecError> {
    std::fs::read_to_string(path).map_err(|error| SpecError::Read { path: path.to_path_buf(), error })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    fn cases() -> Vec<PathBuf> {
        let dir = root().join("tests/cases");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
            .collect();
        files.sort();
        files
    }

    fn name(p: &Path) -> String {
        p.file_name().unwrap().to_string_lossy().into_owned()
    }

    #[test]
    fn valid_cases_load() {
        let valid: Vec<PathBuf> = cases().into_iter().filter(|p| name(p).starts_with("valid-")).collect();
        assert!(!valid.is_empty(), "no valid-*.yaml fixtures");
        for p in valid {
            if let Err(e) = load_tasks(&p) {
                panic!("{} should load: {e}", name(&p));
            }
        }
        let minimal = load_tasks(&root().join("tests/cases/valid-minimal.yaml")).unwrap();
        assert_eq!(minimal.ids(), vec!["safe-open"]);
        assert_eq!(minimal.file.scenes.len(), 1);
        assert_eq!(minimal.file.objects.len(), 1);
    }

    #[test]
    fn task_definitions_hold_the_tasks_run_with_their_objects_and_scenes() {
        let tasks = load_tasks(&root().join("tasks.yaml")).unwrap();
        let ids = vec!["laptop-close".to_string(), "mug-pickup".to_string(), "no-such-task".to_string()];
        let d = tasks.definitions(&ids);
        let names = |v: Vec<&str>| v.into_iter().map(String::from).collect::<Vec<_>>();
        assert_eq!(names(d.tasks.iter().map(|t| t.id.as_str()).collect()), ["mug-pickup", "laptop-close"], "file order");
        assert_eq!(names(d.objects.iter().map(|o| o.id.as_str()).collect()), ["mug", "laptop"]);
        assert_eq!(names(d.scenes.iter().map(|s| s.id.as_str()).collect()), ["tabletop-mug", "office"]);
        // Through JSON (config.json) and back, bit for bit, and valid on its own.
        let all: Vec<String> = tasks.ids().into_iter().map(String::from).collect();
        let full = tasks.definitions(&all);
        let mut undocumented = tasks.file.clone();
        undocumented.tasks.iter_mut().for_each(|t| t.description = None);
        assert_eq!(full, undocumented);
        let back: TaskFile = serde_json::from_str(&serde_json::to_string(&full).unwrap()).unwrap();
        assert_eq!(back, undocumented);
        validate_task_file(&d, Path::new("config.json")).unwrap_or_else(|e| panic!("{e}"));
        // A description never reaches JSON, so no hash of a run depends on its wording.
        let task = &tasks.file.tasks[0];
        assert!(task.description.is_some(), "{} has a description in tasks.yaml", task.id);
        assert_eq!(serde_json::to_value(task).unwrap().get("description"), None);
    }

    #[test]
    fn invalid_cases_name_the_field_and_the_file() {
        let invalid: Vec<PathBuf> = cases().into_iter().filter(|p| name(p).starts_with("invalid-")).collect();
        assert!(invalid.len() >= 8, "only {} invalid fixtures", invalid.len());
        for p in invalid {
            let text = std::fs::read_to_string(&p).unwrap();
            let expect = text
                .lines()
                .next()
                .and_then(|l| l.strip_prefix("# expect:"))
                .map(str::trim)
                .unwrap_or_else(|| panic!("{}: first line must be `# expect: ...`", name(&p)));
            assert!(!expect.is_empty(), "{}: empty expect", name(&p));
            let err = match load_tasks(&p) {
                Ok(_) => panic!("{} should fail with `{expect}`", name(&p)),
                Err(e) => e.to_string(),
            };
            assert!(err.contains(expect), "{}: error does not contain `{expect}`:\n{err}", name(&p));
            assert!(err.ends_with(&p.display().to_string()), "{}: error does not end with the file's path:\n{err}", name(&p));
        }
    }

    #[test]
    fn real_tasks_file_loads() {
        let tasks = load_tasks(&root().join("tasks.yaml")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(tasks.file.tasks.len(), 18);
        assert_eq!(tasks.file.scenes.len(), 6);
        assert_eq!(tasks.file.objects.len(), 8);
        assert_eq!(tasks.ids()[0], "mug-pickup");
        let t = tasks.task("safe-open").unwrap();
        assert!(tasks.object(&t.object).is_some());
        assert!(tasks.scene(&t.scene).is_some());
        assert!(tasks.task("no-such-task").is_none());
    }

    #[test]
    fn read_error_names_the_file() {
        let p = root().join("tests/cases/does-not-exist.yaml");
        let e = load_tasks(&p).unwrap_err();
        assert!(matches!(e, SpecError::Read { .. }));
        assert!(e.to_string().ends_with(&p.display().to_string()), "{e}");
    }

    #[test]
    fn parse_errors_keep_the_parsers_message_and_location() {
        let text = std::fs::read_to_string(root().join("tests/cases/valid-minimal.yaml"))
            .unwrap()
            .replace("    rgb: [0.30", "    colour: red\n    rgb: [0.30");
        let e = parse_tasks(&text, Path::new("x.yaml")).unwrap_err().to_string();
        assert!(e.contains("objects[0].colour: unknown field `colour`"), "{e}");
        assert!(e.contains("at line "), "{e}");
        // Inside the builder (an internally tagged enum) the unknown key is still found.
        let text = std::fs::read_to_string(root().join("tests/cases/valid-minimal.yaml"))
            .unwrap()
            .replace("      wall_m: 0.015", "      wall_m: 0.015\n      colour: 1");
        let e = parse_tasks(&text, Path::new("x.yaml")).unwrap_err().to_string();
        assert!(e.contains("objects[0].builder.colour: unknown field"), "{e}");
    }

    #[test]
    fn missing_fields_are_placed_in_the_map_that_lacks_them() {
        let minimal = std::fs::read_to_string(root().join("tests/cases/valid-minimal.yaml")).unwrap();
        for (from, to, expect) in [
            // The builder (a tagged enum, the object's last key) lacks a field.
            ("      door_mass_kg: 1.0\n", "", "objects[0].builder.door_mass_kg: missing field"),
            // The object lacks a field; its last key is the builder.
            ("    rgb: [0.30, 0.32, 0.35]\n", "", "objects[0].rgb: missing field"),
            // A flow map lacks a field.
            ("{steps: 15, sim_time_s: 60}", "{steps: 15}", "tasks[0].budget.sim_time_s: missing field"),
            ("{kind: rotate, step_deg: 8}", "{kind: rotate}", "tasks[0].motion.step_deg: missing field"),
            ("version: 1\n", "", "version: missing field"),
            // A wrong type inside the builder is at least placed at the builder.
            ("wall_m: 0.015", "wall_m: thin", "objects[0].builder: invalid"),
        ] {
            assert!(minimal.contains(from), "{from}");
            let text = minimal.replacen(from, to, 1);
            let e = parse_tasks(&text, Path::new("x.yaml")).unwrap_err().to_string();
            assert!(e.contains(expect), "{from:?} -> {to:?}: {e}");
        }
    }
}

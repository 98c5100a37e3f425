//! Loading the config tree: flowbench.yaml, `--config` and `--set` merged, typed and validated;
//! errors name the dotted field and the file (or the `--set`) it comes from.

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::overrides::apply_set;
use super::recorded::{without_flow_execution_keys, without_unused_knobs};
use super::rules::validate_config;
use super::run::EXECUTION_KEYS;
use super::tree::{locate_in_tree, merge, read_yaml_value, split_field, touches};
use super::{Config, TASK_DEFINITIONS_KEY};
use crate::sim::python::project_root;
use crate::spec::field::FieldError;
use crate::spec::load::{SpecError, Tasks};
use crate::spec::load_tasks;
use crate::spec::validate::validate_task_file;
use crate::spec::words::one_line;

/// Loads the global config: `base` (flowbench.yaml), with the `overlay` file deep-merged over it
/// (maps merge key by key, anything else replaces), then each `key.path=value` of `sets` (the
/// value is YAML: `1`, `false`, `[1, 2]`, `noisy:sigma=2`; the key must already exist).
///
/// Returns the typed, validated config and the resolved tree (the typed config serialized back,
/// so equal configs give equal trees, without the keys of how it is carried out:
/// [`EXECUTION_KEYS`], [`crate::flow::config::FlowConfig::EXECUTION_KEYS`]) for `config.json` and [`super::config_hash`].
pub fn load_config(base: &Path, overlay: Option<&Path>, sets: &[String]) -> Result<(Config, Value), SpecError> {
    load_config_flagged(base, overlay, sets, &[])
}

/// [`load_config`], where some of the `sets` stand for a command's own flags: `flags` pairs such
/// a set (`run.trials=0`) with the flag as typed (`--trials 0`), and an error in its value names
/// the flag ([`SpecError::Flag`]), not a `--set` in flowbench.yaml the user never wrote.
pub fn load_config_flagged(
    base: &Path,
    overlay: Option<&Path>,
    sets: &[String],
    flags: &[(String, String)],
) -> Result<(Config, Value), SpecError> {
    let mut sources = Sources::read(base, overlay)?;
    sources.flags = flags.to_vec();
    // The files first; their typed tree has every key (defaults filled in), so a --set may
    // name any knob, and a typo cannot pass silently.
    let mut config = sources.typed(&sources.merged, &[])?;
    if !sets.is_empty() {
        let mut tree = sources.to_tree(&config)?;
        for arg in sets {
            apply_set(&mut tree, arg).map_err(|e| sources.invalid_at(base.to_path_buf(), e, String::new()))?;
        }
        config = sources.typed(&tree, sets)?;
    }
    validate_config(&config).map_err(|e| sources.invalid(e, sets))?;
    if let Some(folder) = sources.folder_of(TASKS_FILE, sets) {
        config.run.tasks_file = project_relative(&folder.join(&config.run.tasks_file));
    }
    if let Some(python) = config.flow.sealed_python.take() {
        // Absolute, so a worker started elsewhere runs the same file; not canonical: a venv's
        // python is a link, and the venv is found from the path it is started by.
        let folder = sources.folder_of(SEALED_PYTHON, sets).unwrap_or_default();
        config.flow.sealed_python = Some(std::path::absolute(folder.join(&python)).unwrap_or(python));
    }
    let mut resolved = sources.to_tree(&config)?;
    if let Some(run) = resolved.get_mut("run").and_then(Value::as_object_mut) {
        for key in EXECUTION_KEYS {
            run.remove(key);
        }
    }
    without_flow_execution_keys(&mut resolved);
    without_unused_knobs(&mut resolved);
    Ok((config, resolved))
}

/// The tasks a config runs: its recorded `task_definitions` when it has them (a worker runs
/// what the driver recorded, whatever the tasks file on its machine says), else `run.tasks_file`.
pub fn tasks_of(cfg: &Config) -> Result<Tasks, SpecError> {
    match &cfg.task_definitions {
        Some(file) => {
            let path = cfg.run.tasks_path();
            validate_task_file(file, &path)?;
            Ok(Tasks { file: file.clone(), path })
        }
        None => load_tasks(&cfg.run.tasks_path()),
    }
}

/// The config's path fields.
const TASKS_FILE: &str = "run.tasks_file";
const SEALED_PYTHON: &str = "flow.sealed_python";

/// `path` as a config records it (docs/install.md, "Which paths are whose"): relative to the project root when it
/// lies inside it, so the default `tasks.yaml` records as itself wherever the command runs (and
/// committed config hashes stay), else absolute. A relative `path` is taken from the current folder.
fn project_relative(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    // Symbolic links and `..` resolved when the file is there; else the error names `absolute`.
    let real = std::fs::canonicalize(&absolute).unwrap_or(absolute);
    let root = project_root();
    let root = std::fs::canonicalize(&root).unwrap_or(root);
    match real.strip_prefix(&root) {
        Ok(inside) => inside.to_path_buf(),
        Err(_) => real,
    }
}

/// The config files of one load: the base, the overlay as read, and the two merged.
struct Sources<'a> {
    base: &'a Path,
    overlay: Option<(&'a Path, Value)>,
    merged: Value,
    /// (set, flag as typed) for the sets that stand for a command's flags.
    flags: Vec<(String, String)>,
}

impl<'a> Sources<'a> {
    fn read(base: &'a Path, overlay: Option<&'a Path>) -> Result<Self, SpecError> {
        let mut merged = read_yaml_value(base)?;
        if !merged.is_object() {
            let message = "the config must be a mapping of sections (run, camera, ...)".into();
            return Err(SpecError::Parse { path: base.to_path_buf(), message });
        }
        let overlay = match overlay {
            Some(path) => {
                let tree = read_yaml_value(path)?;
                match &tree {
                    Value::Null => {}
                    Value::Object(_) => merge(&mut merged, tree.clone()),
                    _ => {
                        return Err(SpecError::Parse {
                            path: path.to_path_buf(),
                            message: "a config overlay must be a mapping of sections".into(),
                        })
                    }
                }
                Some((path, tree))
            }
            None => None,
        };
        Ok(Self { base, overlay, merged, flags: Vec::new() })
    }

    /// The typed config of `tree`; a schema error names its field and where that came from.
    fn typed(&self, tree: &Value, sets: &[String]) -> Result<Config, SpecError> {
        serde_json::from_value(tree.clone()).map_err(|e| match locate_in_tree(tree) {
            Some((Some(field), reason)) => self.invalid(FieldError::new(field, reason), sets),
            Some((None, message)) => SpecError::Parse { path: self.last_file(), message },
            None => SpecError::Parse { path: self.last_file(), message: e.to_string() },
        })
    }

    fn to_tree(&self, config: &Config) -> Result<Value, SpecError> {
        serde_json::to_value(config)
            .map_err(|e| SpecError::Parse { path: self.base.to_path_buf(), message: format!("cannot serialize the resolved config: {e}") })
    }

    /// The folder a relative path at `field` is relative to: the current folder's for a `--set`,
    /// else the folder of the file that sets it. `None` for a run's recorded config (it has
    /// `task_definitions`), which records its paths as [`project_relative`] made them.
    fn folder_of(&self, field: &str, sets: &[String]) -> Option<PathBuf> {
        if self.last_set_of(field, sets).is_some() {
            return Some(PathBuf::new());
        }
        let file = match &self.overlay {
            Some((path, tree)) if touches(tree, &split_field(field)) => path,
            _ if self.merged.get(TASK_DEFINITIONS_KEY).is_some() => return None,
            _ => self.base,
        };
        Some(file.parent().map(Path::to_path_buf).unwrap_or_default())
    }

    /// The file named for an error no field can be found for: the overlay when there is one.
    fn last_file(&self) -> PathBuf {
        self.overlay.as_ref().map_or(self.base, |(path, _)| path).to_path_buf()
    }

    /// `error` as the file (or the `--set`) its field comes from.
    fn invalid(&self, error: FieldError, sets: &[String]) -> SpecError {
        if let Some(flag) = self.flag_of(&error.field, sets) {
            return SpecError::Flag { path: self.base.to_path_buf(), flag, field: error.field, reason: error.reason };
        }
        let (path, note) = self.origin(&error.field, sets);
        self.invalid_at(path, error, note)
    }

    /// The flag as typed, when the set that gives `field` its value ([`Self::last_set_of`]) stands for one.
    fn flag_of(&self, field: &str, sets: &[String]) -> Option<String> {
        let arg = self.last_set_of(field, sets)?;
        self.flags.iter().find(|(set, _)| set == arg).map(|(_, flag)| flag.clone())
    }

    /// The last `--set` of `field` or of a parent or child key.
    fn last_set_of<'s>(&self, field: &str, sets: &'s [String]) -> Option<&'s String> {
        let segs = split_field(field);
        sets.iter().rev().find(|arg| {
            let key = arg.split_once('=').map_or(arg.as_str(), |(k, _)| k);
            let kseg = split_field(key);
            let n = kseg.len().min(segs.len());
            kseg[..n] == segs[..n]
        })
    }

    fn invalid_at(&self, path: PathBuf, error: FieldError, note: String) -> SpecError {
        SpecError::Invalid { path, field: error.field, reason: format!("{}{note}", error.reason) }
    }

    /// Which file (or `--set`, noted) sets `field`: the last `--set` of it or of a parent or
    /// child key, else the overlay if it touches it, else the base.
    fn origin(&self, field: &str, sets: &[String]) -> (PathBuf, String) {
        if let Some(arg) = self.last_set_of(field, sets) {
            return (self.base.to_path_buf(), format!(" (from --set {})", one_line(arg)));
        }
        let segs = split_field(field);
        match &self.overlay {
            Some((path, tree)) if touches(tree, &segs) => (path.to_path_buf(), String::new()),
            _ => (self.base.to_path_buf(), String::new()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{config_diff, config_hash, sha256_hex, without_task_definitions, TASK_DEFINITIONS_KEY};
    use crate::control::config::ControllerKind;

    use crate::config::test_files::{base, root, sets, temp_file};

    #[test]
    fn config_defaults_load() {
        let (c, v) = load_config(&base(), None, &[]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.run.backend, crate::sim::Backend::Mujoco);
        assert_eq!(c.run.model, crate::spec::model::ModelSpec::Oracle);
        assert_eq!(c.camera.width, 640);
        assert_eq!(v["policy"]["beta"], serde_json::json!(0.1));
        let h = config_hash(&v);
        assert_eq!(h.len(), 16);
        assert!(h.bytes().all(|b| b.is_ascii_hexdigit()));
        let (_, v2) = load_config(&base(), None, &[]).unwrap();
        assert_eq!(config_hash(&v2), h);
        // Configs saved before videos existed get flowbench.yaml's video block.
        assert_eq!(c.video, crate::video::config::VideoConfig::default());
        assert_eq!(c.run.videos, crate::config::run::VideoSelect::None);
        // Plugins are sealed in a child process unless a run asks otherwise, and the switch is
        // part of the recorded config, so of its hash.
        assert_eq!(c.flow.isolation, crate::flow::config::Isolation::Process);
        assert_eq!(v["flow"]["isolation"], serde_json::json!("process"));
        let (c, w) = load_config(&base(), None, &sets(&["flow.isolation=in_process"])).unwrap();
        assert_eq!(
            (c.flow.isolation, &w["flow"]["isolation"]),
            (crate::flow::config::Isolation::InProcess, &serde_json::json!("in_process"))
        );
        assert_ne!(config_hash(&w), h);
    }

    #[test]
    fn config_set_changes_values() {
        let (c0, v0) = load_config(&base(), None, &[]).unwrap();
        let (c, v) = load_config(
            &base(),
            None,
            &sets(&["policy.beta=1", "policy.short_rule=false", "run.model=noisy:sigma=2", "control.kp=[1,2,3,4,5,6,7]", "control.kd.6=3"]),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.policy.beta, 1.0);
        assert!(!c.policy.short_rule);
        assert_eq!(c.run.model.label(), "noisy:sigma=2");
        assert_eq!(c.control.kp, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        assert_eq!(c.control.kd[6], 3.0);
        assert_eq!(c.camera, c0.camera);
        assert_eq!(c0.control.controller, ControllerKind::Osc, "the OSC is the default");
        let (c, _) = load_config(&base(), None, &sets(&["control.controller=joint"])).unwrap();
        assert_eq!(c.control.controller, ControllerKind::Joint);
        let (c, _) = load_config(&base(), None, &sets(&["control.controller=osc-robosuite"])).unwrap();
        assert_eq!(c.control.controller, ControllerKind::OscRobosuite);
        assert_ne!(config_hash(&v), config_hash(&v0));
        // A string knob takes the text as written.
        let (c, _) = load_config(&base(), None, &sets(&["run.model=null"])).unwrap();
        assert_eq!(c.run.model, crate::spec::model::ModelSpec::Null);
        // A later --set wins; a knob the file leaves to its default can be set too.
        let (c, _) = load_config(&base(), None, &sets(&["policy.beta=2", "policy.beta=3"])).unwrap();
        assert_eq!(c.policy.beta, 3.0);
        let o = temp_file("partial", "observe: {query: {radius_m: 0.2}}\n");
        let (c, _) = load_config(&base(), Some(&o), &sets(&["observe.query.cap=64"])).unwrap();
        std::fs::remove_file(&o).unwrap();
        assert_eq!((c.observe.query.radius_m, c.observe.query.cap), (0.2, 64));
        // 1 and 1.0 resolve to the same config, so to the same hash.
        let (_, a) = load_config(&base(), None, &sets(&["policy.beta=1"])).unwrap();
        let (_, b) = load_config(&base(), None, &sets(&["policy.beta=1.0"])).unwrap();
        assert_eq!(config_hash(&a), config_hash(&b));
    }

    #[test]
    fn the_executor_is_a_key_but_not_part_of_the_recorded_config() {
        use crate::config::run::ExecutorKind;
        let (c0, v0) = load_config(&base(), None, &[]).unwrap();
        assert_eq!(c0.run.executor, ExecutorKind::Local);
        let (c, v) = load_config(&base(), None, &sets(&["run.executor=ray", "run.ray_address=10.0.0.5:6379"])).unwrap();
        assert_eq!((c.run.executor, c.run.ray_address.as_deref()), (ExecutorKind::Ray, Some("10.0.0.5:6379")));
        assert_eq!(v, v0, "a Ray run records the same config as a local one");
        assert!(v0["run"].get("executor").is_none());
        // The recorded config loads back (a resume), to the local default.
        let saved = temp_file("saved", &serde_json::to_string(&v).unwrap());
        let (c, _) = load_config(&saved, None, &sets(&["run.executor=ray"])).unwrap();
        std::fs::remove_file(&saved).unwrap();
        assert_eq!(c.run.executor, ExecutorKind::Ray);
        let e = load_config(&base(), None, &sets(&["run.executor=slurm"])).unwrap_err().to_string();
        assert!(e.contains("run.executor"), "{e}");
    }

    #[test]
    fn the_sealed_python_is_a_key_made_absolute_but_not_part_of_the_recorded_config() {
        let (c0, v0) = load_config(&base(), None, &[]).unwrap();
        assert_eq!(c0.flow.sealed_python, None);
        // A --set's path is the command line's, relative to the current folder.
        let (c, v) = load_config(&base(), None, &sets(&["flow.sealed_python=env/bin/python"])).unwrap();
        assert_eq!(c.flow.sealed_python, Some(std::env::current_dir().unwrap().join("env/bin/python")));
        assert_eq!(v, v0, "a run in another Python records the same config");
        assert!(v0["flow"].get("sealed_python").is_none());
        // A file's, relative to its folder; the link a venv's python is stays a link.
        let overlay = temp_file("sealed-python", "flow:\n  sealed_python: ../venv/bin/python\n");
        let (c, v) = load_config(&base(), Some(&overlay), &[]).unwrap();
        let folder = overlay.parent().unwrap().to_path_buf();
        std::fs::remove_file(&overlay).unwrap();
        assert_eq!(c.flow.sealed_python, Some(std::path::absolute(folder.join("../venv/bin/python")).unwrap()));
        assert_eq!(config_hash(&v), config_hash(&v0));
        // It names the sealed plugin's Python: nonsense beside an in-process plugin, or empty.
        let e = load_config(&base(), None, &sets(&["flow.sealed_python=/x/python", "flow.isolation=in_process"])).unwrap_err().to_string();
        assert!(e.contains("flow.sealed_python") && e.contains("in_process"), "{e}");
        let e = load_config(&base(), None, &sets(&["flow.sealed_python=''"])).unwrap_err().to_string();
        assert!(e.contains("flow.sealed_python") && e.contains("must name a Python"), "{e}");
    }

    #[test]
    fn config_set_rejects_unknown_keys() {
        for (arg, field) in [
            ("policy.betta=1", "policy.betta"),
            ("polcy.beta=1", "polcy.beta"),
            ("run.model.sigma=2", "run.model.sigma"),
            ("control.kp.7=1", "control.kp.7"),
        ] {
            let e = load_config(&base(), None, &sets(&[arg])).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(&e, SpecError::Invalid { field: f, .. } if f == field), "{msg}");
            assert!(msg.contains(field) && msg.ends_with("flowbench.yaml"), "{msg}");
        }
        let msg = load_config(&base(), None, &sets(&["policy.beta"])).unwrap_err().to_string();
        assert!(msg.contains("key.path=value"), "{msg}");
    }

    /// A newline in a --set (`--set $'policy.be\nta=1'`) was echoed as typed, which broke the
    /// refusal into two lines; it is written as `\n` (found writing config/load_fuzz.rs).
    #[test]
    fn a_set_with_a_newline_is_refused_on_one_line() {
        for arg in ["policy.be\nta=1", "policy.beta=[1,\n", "policy\n.beta"] {
            let msg = load_config(&base(), None, &sets(&[arg])).unwrap_err().to_string();
            assert!(!msg.contains('\n') && msg.contains("\\n"), "{msg}");
        }
    }

    #[test]
    fn config_bad_values_name_the_field() {
        for (arg, field) in [
            ("policy.beta=abc", "policy.beta"),
            ("control.kp=[1,2,3]", "control.kp"),
            ("camera.width=-3", "camera.width"),
            ("camera.fovy_deg=200", "camera.fovy_deg"),
            // Seen in the generated --sets' first run (load_fuzz.rs): an image no renderer can allocate.
            ("camera.height=0x7fffffffffffffff", "camera.height"),
            ("run.backend=gazebo", "run.backend"),
            ("policy.beta=0", "policy.beta"),
            ("observe.query.cap=0", "observe.query.cap"),
            ("control.kd.2=-1", "control.kd[2]"),
            ("control.limit_scale=1.5", "control.limit_scale"),
            ("policy.short_rule_min_m=1", "policy.short_rule_min_m"),
            ("control.controller=pid", "control.controller"),
            ("observe.depth_noise_m=-0.01", "observe.depth_noise_m"),
            ("observe.depth_noise_m=.nan", "observe.depth_noise_m"),
            ("observe.robot_mask.erode_px=-1", "observe.robot_mask.erode_px"),
            ("observe.robot_mask.dilate_px=2.5", "observe.robot_mask.dilate_px"),
            ("observe.robot_mask.missed_blobs=20000", "observe.robot_mask.missed_blobs"),
            ("observe.query.mode=knn", "observe.query.mode"),
            ("flow.isolation=sandbox", "flow.isolation"),
            // --tasks is read through TaskId: a malformed id is refused with the config.
            ("run.tasks=[safe-open, Safe_Open]", "run.tasks[1]"),
            // A task named twice would show [1/2] and record one episode.
            ("run.tasks=[safe-open, drawer-close, safe-open]", "run.tasks"),
        ] {
            let e = load_config(&base(), None, &sets(&[arg])).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(&e, SpecError::Invalid { field: f, .. } if f == field), "{arg}: {msg}");
            assert!(msg.contains(&format!("--set {arg}")), "{msg}");
        }
        // robosuite's OSC exists only on MuJoCo; the native one on every backend.
        let e = load_config(&base(), None, &sets(&["control.controller=osc-robosuite", "run.backend=sapien"])).unwrap_err();
        assert!(matches!(&e, SpecError::Invalid { field, .. } if field == "control.controller"), "{e}");
        assert!(load_config(&base(), None, &sets(&["control.controller=osc", "run.backend=sapien"])).is_ok());
        let e = load_config(&base(), None, &sets(&["control.osc.kp_rotation=-1"])).unwrap_err();
        assert!(matches!(&e, SpecError::Invalid { field, .. } if field == "control.osc.kp_rotation"), "{e}");
    }

    #[test]
    fn a_bad_value_of_a_flag_names_the_flag_not_a_set() {
        let flags = [("run.trials=0".to_string(), "--trials 0".to_string())];
        let e = load_config_flagged(&base(), None, &sets(&["run.trials=0"]), &flags).unwrap_err();
        assert!(matches!(&e, SpecError::Flag { field, .. } if field == "run.trials"), "{e}");
        let msg = e.to_string();
        assert!(msg.starts_with("--trials 0: ") && !msg.contains("--set") && !msg.contains("flowbench.yaml"), "{msg}");
        // A later --set of the same key is the user's own, and is named as such.
        let both = sets(&["run.trials=0", "run.trials=-1"]);
        let msg = load_config_flagged(&base(), None, &both, &flags).unwrap_err().to_string();
        assert!(msg.contains("--set run.trials=-1"), "{msg}");
    }

    #[test]
    fn config_overlay_merges() {
        let o = temp_file("overlay", "policy: {beta: 0.5}\ncamera:\n  width: 320\n");
        let (c, _) = load_config(&base(), Some(&o), &[]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.policy.beta, 0.5);
        assert_eq!(c.policy.plan_step, 3, "siblings are kept");
        assert_eq!(c.camera.width, 320);
        assert_eq!(c.camera.height, 360, "siblings are kept");
        // --set applies over the overlay.
        let (c, _) = load_config(&base(), Some(&o), &sets(&["policy.beta=2"])).unwrap();
        assert_eq!(c.policy.beta, 2.0);
        std::fs::remove_file(&o).unwrap();

        // An overlay's typo is caught and blamed on the overlay.
        let o = temp_file("typo", "policy: {betta: 0.5}\n");
        let e = load_config(&base(), Some(&o), &[]).unwrap_err();
        let msg = e.to_string();
        std::fs::remove_file(&o).unwrap();
        assert!(msg.contains("policy.betta"), "{msg}");
        assert_eq!(e.path(), o.as_path(), "{msg}");

        let o = temp_file("bad", "camera: {fovy_deg: 0}\n");
        let e = load_config(&base(), Some(&o), &[]).unwrap_err();
        std::fs::remove_file(&o).unwrap();
        assert!(e.to_string().contains("camera.fovy_deg"), "{e}");
        assert_eq!(e.path(), o.as_path(), "{e}");
    }

    #[test]
    fn config_diff_names_the_dotted_keys() {
        let (_, a) = load_config(&base(), None, &[]).unwrap();
        let (_, b) = load_config(&base(), None, &sets(&["run.trials=5", "control.kp.2=1", "run.tasks=[safe-open]"])).unwrap();
        assert_eq!(
            config_diff(&a, &b),
            ["control.kp[2]: 600.0 → 1.0", "run.tasks: null → [\"safe-open\"]", "run.trials: 10 → 5"].map(String::from).to_vec()
        );
        assert!(config_diff(&a, &a).is_empty());
    }

    #[test]
    fn a_recorded_config_loads_back_with_its_task_definitions() {
        let (mut c, mut v) = load_config(&base(), None, &[]).unwrap();
        assert!(v.get(TASK_DEFINITIONS_KEY).is_none(), "flowbench.yaml records no task definitions");
        let tasks = crate::spec::load_tasks(&root().join("tasks.yaml")).unwrap();
        let d = tasks.definitions(&["safe-open".to_string()]);
        c.task_definitions = Some(d.clone());
        v[TASK_DEFINITIONS_KEY] = serde_json::to_value(&d).unwrap();
        assert_eq!(serde_json::to_value(&c).unwrap()[TASK_DEFINITIONS_KEY], v[TASK_DEFINITIONS_KEY], "the typed config and the tree agree");
        let saved = temp_file("with-tasks", &serde_json::to_string(&v).unwrap());
        let (back, tree) = load_config(&saved, None, &[]).unwrap();
        std::fs::remove_file(&saved).unwrap();
        assert_eq!(back.task_definitions, Some(d));
        assert_eq!(tree, v, "config.json loads back to itself, so --resume finds no difference");
        assert_eq!(without_task_definitions(&tree), load_config(&base(), None, &[]).unwrap().1);
        assert_eq!(sha256_hex(&v).len(), 64);
        assert_eq!(config_hash(&v), sha256_hex(&v)[..16]);
    }

    #[test]
    fn a_tasks_file_is_relative_to_the_config_file_that_names_it() {
        // The project's flowbench.yaml: the project's tasks.yaml, recorded as ever.
        let (c, v) = load_config(&base(), None, &[]).unwrap();
        assert_eq!((c.run.tasks_file.as_path(), &v["run"]["tasks_file"]), (Path::new("tasks.yaml"), &serde_json::json!("tasks.yaml")));
        assert_eq!(c.run.tasks_path(), root().join("tasks.yaml"));
        // An overlay in a folder of its own: a file beside it, recorded absolute.
        let dir = std::env::temp_dir().join(format!("flowbench-load-{}-folder", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("overlay.yaml"), "run: {tasks_file: mine.yaml}\n").unwrap();
        std::fs::write(dir.join("mine.yaml"), "").unwrap();
        let (c, v) = load_config(&base(), Some(&dir.join("overlay.yaml")), &[]).unwrap();
        let beside = std::fs::canonicalize(dir.join("mine.yaml")).unwrap();
        assert_eq!((c.run.tasks_path(), v["run"]["tasks_file"].as_str()), (beside.clone(), beside.to_str()));
        // A --set's path is relative to the current folder (the project root under cargo test).
        let (c, _) =
            load_config(&base(), Some(&dir.join("overlay.yaml")), &sets(&["run.tasks_file=tests/cases/valid-minimal.yaml"])).unwrap();
        assert_eq!(c.run.tasks_file, Path::new("tests/cases/valid-minimal.yaml"), "inside the project: relative to its root");
        // A recorded config keeps what it recorded: read back, the same tree and the same file.
        let (mut recorded, mut tree) = load_config(&base(), Some(&dir.join("overlay.yaml")), &[]).unwrap();
        let tasks = load_tasks(&root().join("tasks.yaml")).unwrap();
        tree[TASK_DEFINITIONS_KEY] = serde_json::to_value(tasks.definitions(&["safe-open".to_string()])).unwrap();
        recorded.task_definitions = Some(tasks.definitions(&["safe-open".to_string()]));
        let saved = dir.join("runs/config.json");
        std::fs::create_dir_all(saved.parent().unwrap()).unwrap();
        std::fs::write(&saved, serde_json::to_string(&tree).unwrap()).unwrap();
        let (back, back_tree) = load_config(&saved, None, &[]).unwrap();
        assert_eq!((back.run.tasks_path(), back_tree), (recorded.run.tasks_path(), tree));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_config_runs_its_recorded_task_definitions_else_its_tasks_file() {
        let tasks = load_tasks(&root().join("tasks.yaml")).unwrap();
        let d = tasks.definitions(&["laptop-close".to_string(), "mug-pickup".to_string()]);
        let mut cfg = load_config(&base(), None, &[]).unwrap().0;
        cfg.task_definitions = Some(d.clone());
        let recorded = tasks_of(&cfg).unwrap();
        assert_eq!(recorded.file, d);
        assert_eq!(recorded.path, cfg.run.tasks_path());
        cfg.task_definitions = None;
        assert_eq!(tasks_of(&cfg).unwrap().file, load_tasks(&cfg.run.tasks_path()).unwrap().file);
    }
}

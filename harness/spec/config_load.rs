//! Loading the config tree: flowbench.yaml, `--config` and `--set` merged, typed, validated and hashed.

use std::path::{Path, PathBuf};

use serde_json::Value;
use sha2::{Digest, Sha256};

use super::config::{Config, EXECUTION_KEYS};
use super::config_rules::validate_config;
use super::load::{describe_yaml_error, field_at, read, SpecError};

/// The known run backends.
pub const BACKENDS: [&str; 2] = ["mujoco", "sapien"];

/// Loads the global config: `base` (flowbench.yaml), with the `overlay` file deep-merged over it
/// (maps merge key by key, anything else replaces), then each `key.path=value` of `sets` (the
/// value is YAML: `1`, `false`, `[1, 2]`, `noisy:sigma=2`; the key must already exist).
///
/// Returns the typed, validated config and the resolved tree (the typed config serialized back,
/// so equal configs give equal trees, without the `run` keys of how it is carried out:
/// [`EXECUTION_KEYS`]) for `config.json` and [`config_hash`].
pub fn load_config(base: &Path, overlay: Option<&Path>, sets: &[String]) -> Result<(Config, Value), SpecError> {
    let mut tree = read_yaml_value(base)?;
    if !tree.is_object() {
        return Err(SpecError::Parse {
            path: base.to_path_buf(),
            message: "the config must be a mapping of sections (run, camera, ...)".into(),
        });
    }
    let overlay_tree = match overlay {
        Some(path) => {
            let o = read_yaml_value(path)?;
            match o {
                Value::Null => {}
                Value::Object(_) => merge(&mut tree, o.clone()),
                _ => {
                    return Err(SpecError::Parse {
                        path: path.to_path_buf(),
                        message: "a config overlay must be a mapping of sections".into(),
                    })
                }
            }
            Some((path, o))
        }
        None => None,
    };
    // Which file (or --set) an error in `field` comes from.
    let origin = |field: &str, sets: &[String]| -> (PathBuf, String) {
        let segs = split_field(field);
        for arg in sets.iter().rev() {
            let key = arg.split_once('=').map_or(arg.as_str(), |(k, _)| k);
            let kseg = split_field(key);
            let n = kseg.len().min(segs.len());
            if kseg[..n] == segs[..n] {
                return (base.to_path_buf(), format!(" (from --set {arg})"));
            }
        }
        if let Some((path, o)) = &overlay_tree {
            if touches(o, &segs) {
                return (path.to_path_buf(), String::new());
            }
        }
        (base.to_path_buf(), String::new())
    };
    let typed = |tree: &Value, sets: &[String]| -> Result<Config, SpecError> {
        serde_json::from_value(tree.clone()).map_err(|e| {
            let (field, reason) = locate_in_tree(tree).unwrap_or_else(|| (None, e.to_string()));
            match field {
                Some(field) => {
                    let (path, note) = origin(&field, sets);
                    SpecError::Invalid { path, field, reason: format!("{reason}{note}") }
                }
                None => SpecError::Parse { path: overlay.unwrap_or(base).to_path_buf(), message: reason },
            }
        })
    };
    let to_tree = |config: &Config| {
        serde_json::to_value(config)
            .map_err(|e| SpecError::Parse { path: base.to_path_buf(), message: format!("cannot serialize the resolved config: {e}") })
    };

    // The files first; their typed tree has every key (defaults filled in), so a --set may
    // name any knob, and a typo cannot pass silently.
    let mut config = typed(&tree, &[])?;
    if !sets.is_empty() {
        let mut tree = to_tree(&config)?;
        for arg in sets {
            apply_set(&mut tree, arg, base)?;
        }
        config = typed(&tree, sets)?;
    }
    if let Err((field, reason)) = validate_config(&config) {
        let (path, note) = origin(&field, sets);
        return Err(SpecError::Invalid { path, field, reason: format!("{reason}{note}") });
    }
    let mut resolved = to_tree(&config)?;
    if let Some(run) = resolved.get_mut("run").and_then(Value::as_object_mut) {
        for key in EXECUTION_KEYS {
            run.remove(key);
        }
    }
    Ok((config, resolved))
}

/// The keys whose values differ between two resolved trees, as `dotted.key: old → new`, sorted.
/// Lists of the same length are compared item by item (`control.kp[2]`).
pub fn config_diff(old: &Value, new: &Value) -> Vec<String> {
    fn walk(path: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                    walk(&p, x.get(k).unwrap_or(&Value::Null), y.get(k).unwrap_or(&Value::Null), out);
                }
            }
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
                for (i, (u, v)) in x.iter().zip(y).enumerate() {
                    walk(&format!("{path}[{i}]"), u, v, out);
                }
            }
            _ if a != b => out.push(format!("{path}: {a} → {b}")),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", old, new, &mut out);
    out
}

/// The config's hash: sha256 of its canonical JSON (keys sorted at every level, no whitespace),
/// in hex, first 16 characters. A recorded config's `task_definitions` are part of it.
pub fn config_hash(resolved: &Value) -> String {
    sha256_hex(resolved)[..16].to_string()
}

/// sha256 of `v`'s canonical JSON (keys sorted at every level, no whitespace), all 64 hex digits.
pub fn sha256_hex(v: &Value) -> String {
    let mut text = String::new();
    canonical_json(v, &mut text);
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The top-level key of `config.json` that holds the run's resolved task definitions
/// (`Config::task_definitions`).
pub const TASK_DEFINITIONS_KEY: &str = "task_definitions";

/// `resolved` without its `task_definitions`: the config as the config files and flags make it.
pub fn without_task_definitions(resolved: &Value) -> Value {
    let mut v = resolved.clone();
    if let Some(top) = v.as_object_mut() {
        top.remove(TASK_DEFINITIONS_KEY);
    }
    v
}

fn canonical_json(v: &Value, out: &mut String) {
    match v {
        Value::Object(map) => {
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort_unstable();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String(k.clone()).to_string());
                out.push(':');
                canonical_json(&map[k.as_str()], out);
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                canonical_json(item, out);
            }
            out.push(']');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

fn read_yaml_value(path: &Path) -> Result<Value, SpecError> {
    let text = read(path)?;
    serde_saphyr::from_str(&text)
        .map_err(|e| SpecError::Parse { path: path.to_path_buf(), message: describe_yaml_error::<Value>(&e, &text) })
}

/// Deep merge: maps merge key by key, anything else replaces.
fn merge(base: &mut Value, over: Value) {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// Applies one `key.path=value` to the tree; the key must exist (no silent typos).
fn apply_set(tree: &mut Value, arg: &str, base: &Path) -> Result<(), SpecError> {
    let invalid = |field: &str, reason: String| SpecError::Invalid { path: base.to_path_buf(), field: field.to_string(), reason };
    let Some((key, raw)) = arg.split_once('=') else {
        return Err(invalid(arg, format!("--set {arg}: expected key.path=value")));
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(invalid(key, format!("--set {arg}: the key must be a dotted path such as policy.beta")));
    }
    let mut slot = &mut *tree;
    let mut walked: Vec<&str> = Vec::new();
    for seg in key.split('.') {
        let here = if walked.is_empty() { "the top level".to_string() } else { format!("`{}`", walked.join(".")) };
        slot = match slot {
            Value::Object(map) => {
                let mut known: Vec<&String> = map.keys().collect();
                known.sort_unstable();
                let known = known.iter().map(|k| k.as_str()).collect::<Vec<_>>().join(", ");
                match map.get_mut(seg) {
                    Some(v) => v,
                    None => {
                        return Err(invalid(
                            key,
                            format!(
                                "--set {arg}: no key `{seg}` in {here} of the config tree \
                                 (known: {known})"
                            ),
                        ))
                    }
                }
            }
            Value::Array(items) => {
                let len = items.len();
                match seg.parse::<usize>().ok().and_then(|i| items.get_mut(i)) {
                    Some(v) => v,
                    None => {
                        return Err(invalid(
                            key,
                            format!(
                                "--set {arg}: {here} is a list of {len}; `{seg}` is not an \
                                 index into it"
                            ),
                        ))
                    }
                }
            }
            _ => return Err(invalid(key, format!("--set {arg}: {here} is a value, it has no key `{seg}`"))),
        };
        walked.push(seg);
    }
    let value: Value =
        serde_saphyr::from_str(raw).map_err(|e| invalid(key, format!("--set {arg}: the value is not YAML: {}", e.without_snippet())))?;
    // A string knob takes the text as written: `run.model=null` is the null model.
    *slot = match (&*slot, value) {
        (Value::String(_), Value::Null | Value::Bool(_) | Value::Number(_)) => Value::String(raw.trim().to_string()),
        (_, v) => v,
    };
    Ok(())
}

/// `control.kp[3]` → [control, kp, 3].
fn split_field(field: &str) -> Vec<String> {
    field.replace('[', ".").replace(']', "").split('.').filter(|s| !s.is_empty()).map(str::to_string).collect()
}

/// Whether `tree` sets the value at `segs` (or replaces one of its ancestors).
fn touches(tree: &Value, segs: &[String]) -> bool {
    let mut v = tree;
    for seg in segs {
        v = match v {
            Value::Object(map) => match map.get(seg) {
                Some(x) => x,
                None => return false,
            },
            Value::Array(items) => match seg.parse::<usize>().ok().and_then(|i| items.get(i)) {
                Some(x) => x,
                None => return true,
            },
            _ => return true,
        };
    }
    true
}

/// Finds the dotted field a typed parse of `tree` fails at, by re-reading it as YAML (whose
/// errors carry a location). Returns (field, the parser's message without the location).
fn locate_in_tree(tree: &Value) -> Option<(Option<String>, String)> {
    let yaml = serde_saphyr::to_string(tree).ok()?;
    let err = serde_saphyr::from_str::<Config>(&yaml).err()?;
    let loc = err.location()?;
    let msg = err.without_snippet().to_string();
    let msg = match msg.rfind(" at line ") {
        Some(at) => msg[..at].to_string(),
        None => msg,
    };
    let field = field_at::<Config>(&yaml, loc.line(), loc.column(), &msg);
    Some((field, msg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::config::ControllerKind;

    fn root() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    fn base() -> PathBuf {
        root().join("flowbench.yaml")
    }

    fn sets(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    fn temp_file(tag: &str, text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("flowbench-load-{}-{tag}.yaml", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn config_defaults_load() {
        let (c, v) = load_config(&base(), None, &[]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.run.backend, "mujoco");
        assert_eq!(c.run.model, crate::spec::model::ModelSpec::Oracle);
        assert_eq!(c.camera.width, 640);
        assert_eq!(v["policy"]["beta"], serde_json::json!(0.1));
        let h = config_hash(&v);
        assert_eq!(h.len(), 16);
        assert!(h.bytes().all(|b| b.is_ascii_hexdigit()));
        let (_, v2) = load_config(&base(), None, &[]).unwrap();
        assert_eq!(config_hash(&v2), h);
        // Configs saved before videos existed get flowbench.yaml's video block.
        assert_eq!(c.video, crate::spec::config::VideoConfig::default());
        assert_eq!(c.run.videos, crate::spec::config::VideoSelect::None);
        // Plugins are sealed in a child process unless a run asks otherwise, and the switch is
        // part of the recorded config, so of its hash.
        assert_eq!(c.flow.isolation, crate::spec::config::Isolation::Process);
        assert_eq!(v["flow"]["isolation"], serde_json::json!("process"));
        let (c, w) = load_config(&base(), None, &sets(&["flow.isolation=in_process"])).unwrap();
        assert_eq!(
            (c.flow.isolation, &w["flow"]["isolation"]),
            (crate::spec::config::Isolation::InProcess, &serde_json::json!("in_process"))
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
        assert_eq!(c0.control.controller, ControllerKind::Joint, "joint is the default");
        let (c, _) = load_config(&base(), None, &sets(&["control.controller=osc"])).unwrap();
        assert_eq!(c.control.controller, ControllerKind::Osc);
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
        use crate::spec::config::ExecutorKind;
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

    #[test]
    fn config_bad_values_name_the_field() {
        for (arg, field) in [
            ("policy.beta=abc", "policy.beta"),
            ("control.kp=[1,2,3]", "control.kp"),
            ("camera.width=-3", "camera.width"),
            ("camera.fovy_deg=200", "camera.fovy_deg"),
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
        ] {
            let e = load_config(&base(), None, &sets(&[arg])).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(&e, SpecError::Invalid { field: f, .. } if f == field), "{arg}: {msg}");
            assert!(msg.contains(&format!("--set {arg}")), "{msg}");
        }
        // robosuite's OSC exists only on MuJoCo.
        let e = load_config(&base(), None, &sets(&["control.controller=osc", "run.backend=sapien"])).unwrap_err();
        assert!(matches!(&e, SpecError::Invalid { field, .. } if field == "control.controller"), "{e}");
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
    fn config_hash_is_canonical() {
        let a = serde_json::json!({"b": 1, "a": {"y": [1, 2], "x": "s"}});
        let b = serde_json::json!({"a": {"x": "s", "y": [1, 2]}, "b": 1});
        assert_eq!(config_hash(&a), config_hash(&b));
        assert_ne!(config_hash(&a), config_hash(&serde_json::json!({"b": 2})));
    }
}

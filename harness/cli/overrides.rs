//! The one place where a subcommand's flags become config keys: `--backend mujoco` is
//! `--set run.backend=mujoco`, `--tasks a,b` is `--set run.tasks=["a","b"]` (docs/cli.md).

use std::fmt::Display;

/// The flag each config key a command's flag sets stands for (`--trials` is `run.trials`).
const FLAGS: [(&str, &str); 8] = [
    ("run.backend", "--backend"),
    ("run.model", "--model"),
    ("run.trials", "--trials"),
    ("run.seed", "--seed"),
    ("run.tasks", "--tasks"),
    ("run.videos", "--videos"),
    ("control.controller", "--controller"),
    ("flow.sealed_python", "--sealed-python"),
];

/// The `--set`-style overrides a command's flags stand for, in the order they are given, each
/// with the flag as the user typed it, so that a bad value is reported as that flag.
#[derive(Debug, Default)]
pub struct Overrides {
    sets: Vec<String>,
    /// (set, flag as typed), e.g. ("run.trials=0", "--trials 0").
    flags: Vec<(String, String)>,
}

impl Overrides {
    pub fn new() -> Self {
        Self::default()
    }

    /// `key=value` when the flag was given.
    pub fn set(mut self, key: &str, value: Option<impl Display>) -> Self {
        if let Some(v) = value {
            self.push(key, format!("{key}={v}"), v.to_string());
        }
        self
    }

    fn push(&mut self, key: &str, set: String, typed: String) {
        let flag = FLAGS.iter().find(|(k, _)| *k == key).map_or("--set", |(_, f)| f);
        self.flags.push((set.clone(), format!("{flag} {typed}")));
        self.sets.push(set);
    }

    /// `key` set to a path, quoted (JSON is YAML), so that no character of it reads as YAML.
    pub fn path(mut self, key: &str, value: Option<&std::path::Path>) -> Self {
        if let Some(p) = value {
            let text = p.to_string_lossy();
            self.push(key, format!("{key}={}", serde_json::to_string(&text).expect("strings serialise")), text.into_owned());
        }
        self
    }

    /// `run.tasks` as a YAML list (JSON is YAML): ids may hold nothing that needs quoting, but
    /// a list is what the key takes.
    pub fn tasks(mut self, ids: Option<&[String]>) -> Self {
        if let Some(ids) = ids {
            self.push("run.tasks", format!("run.tasks={}", serde_json::to_string(ids).expect("strings serialise")), ids.join(","));
        }
        self
    }

    /// The overrides, followed by the explicit `--set`s, which therefore win over the flags.
    pub fn then(self, explicit: &[String]) -> Vec<String> {
        self.then_flagged(explicit).0
    }

    /// [`Self::then`], with the (set, flag as typed) pairs `load_config_flagged` takes.
    pub fn then_flagged(mut self, explicit: &[String]) -> (Vec<String>, Vec<(String, String)>) {
        self.sets.extend(explicit.iter().cloned());
        (self.sets, self.flags)
    }
}

//! The template pre-pass: before a MuJoCo run's (or export's) workers start, the driver makes
//! sure every scene they will build has its template in the cache (`template_cache.rs`),
//! compiling the missing ones in one short-lived child (`flowbench prepare-templates`,
//! `prepass_child.rs`) that ends before the workers start. A compile's memory (MuJoCo's asset
//! cache, the compiler's copies of the robot's meshes, the heap they fragment) is then never a
//! worker's, and each structure is compiled once for the run, not once per worker.
//!
//! The driver imports no Python: the index (`template_index.rs`) tells it which scenes already
//! have their templates, and a run whose scenes all do starts no child. A pre-pass that fails is
//! a warning: the workers compile what they miss, as without it.

use std::collections::HashSet;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::template_index::{scene_key, stack_stamp, TemplateIndex};
use super::templates::{cache_dir_from, CACHE_VAR};
use crate::child::{describe_exit, die_with_spawner, relay_stderr, wait_with_peak_rss};
use crate::scene::SceneDesc;
use crate::sim::mjcf::scene_fragment;

/// The hidden subcommand the child runs.
pub const PREPASS_COMMAND: &str = "prepare-templates";
/// `FLOWBENCH_KEPT_MODELS=0`: every trial compiles afresh, without templates.
const KEPT_VAR: &str = "FLOWBENCH_KEPT_MODELS";

/// One scene the child makes sure of: its fragment, and whether the edit covers it.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrepassScene {
    pub fragment: String,
    pub editable: bool,
}

/// The child's answer: each scene's template entry (None: it has none), and how many it compiled.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrepassAnswer {
    pub entries: Vec<Option<String>>,
    pub compiled: usize,
}

/// What a pre-pass did, for the run's summary line and `flowbench perf`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TemplatePrepass {
    /// The run's distinct scenes, and those the index could not vouch for (sent to the child;
    /// none: no child started).
    pub scenes: usize,
    pub missing: usize,
    pub compiled: usize,
    pub wall_s: f64,
    /// The child's peak resident memory, kB (0: no child).
    pub peak_rss_kb: u64,
    /// Why the child failed, if it did (the workers then compile what they miss).
    pub failure: Option<String>,
}

impl TemplatePrepass {
    /// The summary line's account of it.
    pub fn line(&self) -> String {
        let templates = crate::spec::words::count(self.scenes as u64, "scene");
        if let Some(why) = &self.failure {
            return format!(
                "scene templates: the pre-pass failed after {:.1} s ({why}); the workers compiled what they missed",
                self.wall_s
            );
        }
        if self.missing == 0 {
            return format!("scene templates: {templates}, all cached; pre-pass skipped (checked in {:.0} ms)", 1e3 * self.wall_s);
        }
        format!(
            "scene templates: pre-pass compiled {} of {templates} in {:.1} s before the workers started (peak RSS {:.0} MB)",
            self.compiled,
            self.wall_s,
            self.peak_rss_kb as f64 / 1024.0
        )
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PrepassError {
    #[error("cannot start {}: {error}", exe.display())]
    Spawn { exe: PathBuf, error: std::io::Error },
    #[error("the pre-pass {exit} without an answer: {stderr}")]
    NoAnswer { exit: String, stderr: String },
    #[error("the pre-pass gave no answer within {0} s and was killed")]
    Timeout(u64),
    #[error("the pre-pass answered {answered} scenes of {asked}")]
    Short { answered: usize, asked: usize },
    #[error("reading the scenes: {0}")]
    Read(std::io::Error),
    #[error("the scenes: {0}")]
    Garbled(serde_json::Error),
    #[error("writing the answer: {0}")]
    Write(std::io::Error),
    #[error("python: {0}")]
    Python(String),
    #[error("the worker's environment has no scene-template cache")]
    NoCache,
}

/// The template folder the workers would use, with `env` (the variables they get besides the
/// driver's); None when they would use no templates.
fn workers_cache(env: &[(String, PathBuf)]) -> Option<PathBuf> {
    let var = |name: &str| env.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone().into_os_string()).or_else(|| std::env::var_os(name));
    if var(KEPT_VAR).is_some_and(|v| v == "0") {
        return None;
    }
    cache_dir_from(var(CACHE_VAR), var("XDG_CACHE_HOME"), var("HOME"))
}

/// Makes sure each of `scenes` has its template before the workers start (see the module's
/// account); None when the workers would use no templates (`FLOWBENCH_SCENE_CACHE=off`,
/// `FLOWBENCH_KEPT_MODELS=0`). `exe` is the flowbench binary, `env` the workers' variables,
/// `show` where the child's stderr and a failure's warning go.
pub fn prepare_templates<'a>(
    exe: &Path,
    env: &[(String, PathBuf)],
    scenes: impl IntoIterator<Item = &'a SceneDesc>,
    show: impl Fn(&str) + Send + Clone + 'static,
) -> Option<TemplatePrepass> {
    let dir = workers_cache(env)?;
    let started = Instant::now();
    let mut index = TemplateIndex::load(&dir, &stack_stamp());
    let (mut keys, mut missing) = (Vec::new(), Vec::new());
    let mut seen = HashSet::new();
    for scene in scenes {
        let (fragment, editable) = (scene_fragment(scene), scene.cloth.is_none());
        let key = scene_key(&fragment, editable);
        if seen.insert(key.clone()) {
            if !index.ready(&dir, &key) {
                missing.push((key.clone(), PrepassScene { fragment, editable }));
            }
            keys.push(key);
        }
    }
    let mut done = TemplatePrepass { scenes: keys.len(), missing: missing.len(), ..Default::default() };
    if !missing.is_empty() {
        let asked: Vec<&PrepassScene> = missing.iter().map(|(_, s)| s).collect();
        match run_child(exe, env, &asked, show.clone()) {
            Ok((answer, peak_rss_kb)) => {
                (done.compiled, done.peak_rss_kb) = (answer.compiled, peak_rss_kb);
                missing.into_iter().zip(answer.entries).for_each(|((key, _), entry)| index.record(key, entry));
                if let Err(e) = index.save(&dir, &keys) {
                    show(&format!("warning: the scene-template index is not written ({e}); the next run checks its scenes again"));
                }
            }
            Err(e) => {
                show(&format!("warning: the scene-template pre-pass failed ({e}); the workers compile the scenes they miss"));
                done.failure = Some(e.to_string());
            }
        }
    }
    done.wall_s = started.elapsed().as_secs_f64();
    Some(done)
}

/// How long the child may take: Python's start and the first compile, then each scene's.
fn child_timeout(scenes: usize) -> Duration {
    Duration::from_secs(120 + 10 * scenes as u64)
}

/// Runs the child on `scenes`: its answer and its peak resident memory, kB.
fn run_child(
    exe: &Path,
    env: &[(String, PathBuf)],
    scenes: &[&PrepassScene],
    show: impl Fn(&str) + Send + 'static,
) -> Result<(PrepassAnswer, u64), PrepassError> {
    let mut child = die_with_spawner(Command::new(exe).arg(PREPASS_COMMAND))
        .envs(env.iter().map(|(k, v)| (k, v)))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|error| PrepassError::Spawn { exe: exe.to_path_buf(), error })?;
    let tail = relay_stderr(child.stderr.take().expect("piped"), move |l| show(&format!("[templates] {l}")));
    let mut stdin = child.stdin.take().expect("piped");
    // A child that died at once cannot take the scenes; its exit says why, below.
    let _ = stdin.write_all((serde_json::to_string(scenes).expect("scenes serialise") + "\n").as_bytes());
    drop(stdin);
    let stdout = child.stdout.take().expect("piped");
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let answer = BufReader::new(stdout).lines().map_while(Result::ok).find_map(|l| serde_json::from_str::<PrepassAnswer>(&l).ok());
        let _ = tx.send(answer);
    });
    let timeout = child_timeout(scenes.len());
    let answer = rx.recv_timeout(timeout);
    if answer.is_err() {
        let _ = child.kill();
    }
    let (status, peak_rss_kb) = wait_with_peak_rss(&mut child);
    match answer {
        Ok(Some(a)) if a.entries.len() == scenes.len() => Ok((a, peak_rss_kb)),
        Ok(Some(a)) => Err(PrepassError::Short { answered: a.entries.len(), asked: scenes.len() }),
        Ok(None) | Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            Err(PrepassError::NoAnswer { exit: describe_exit(status), stderr: tail.text() })
        }
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Err(PrepassError::Timeout(timeout.as_secs())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_workers_cache_follows_their_environment() {
        let env = |pairs: &[(&str, &str)]| pairs.iter().map(|(k, v)| (k.to_string(), PathBuf::from(v))).collect::<Vec<_>>();
        assert_eq!(workers_cache(&env(&[(CACHE_VAR, "/tmp/c")])), Some(PathBuf::from("/tmp/c")));
        assert_eq!(workers_cache(&env(&[(CACHE_VAR, "off")])), None);
        assert_eq!(workers_cache(&env(&[(CACHE_VAR, "/tmp/c"), (KEPT_VAR, "0")])), None, "no kept models, no templates");
        assert_eq!(workers_cache(&env(&[(CACHE_VAR, "/tmp/c"), (KEPT_VAR, "1")])), Some(PathBuf::from("/tmp/c")));
    }

    #[test]
    fn the_line_says_what_the_pre_pass_did() {
        let ran = TemplatePrepass { scenes: 4, missing: 4, compiled: 3, wall_s: 5.25, peak_rss_kb: 400 * 1024, failure: None };
        assert_eq!(ran.line(), "scene templates: pre-pass compiled 3 of 4 scenes in 5.2 s before the workers started (peak RSS 400 MB)");
        let skipped = TemplatePrepass { scenes: 4, wall_s: 0.004, ..Default::default() };
        assert_eq!(skipped.line(), "scene templates: 4 scenes, all cached; pre-pass skipped (checked in 4 ms)");
        let failed = TemplatePrepass { failure: Some("boom".into()), ..ran };
        assert!(failed.line().contains("the pre-pass failed after 5.2 s (boom)"), "{}", failed.line());
    }
}

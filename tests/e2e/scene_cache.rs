//! The compiled scene templates cached on disk (harness/sim/mujoco/templates.rs,
//! envs/mujoco_models.py): every trial's model made from a cold cache, from the warm cache it
//! left and from planted bad entries equals its fresh compile in every array; and a run's
//! episodes are the same with a cold, a warm and no cache.

use flowbench::results::record::EpisodeRecord;
use flowbench::sim::mujoco::{template_cache_at, CACHE_VAR};
use flowbench::sim::python;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::scene_compose::trial_fragments;
use crate::util::{root, run_episodes, scratch, without_timings};

/// Each trial through a new worker's kept models with `cache`, its model compared with its fresh
/// compile; the kept models' counts (compiled, loaded from the cache).
fn every_trial_equals_its_fresh_compile(py: Python<'_>, trials: &[(String, String, bool)], cache: &Bound<'_, PyAny>) -> (usize, usize) {
    let models = py.import("envs.mujoco_models").unwrap();
    let kept = models.getattr("KeptModels").unwrap().call0().unwrap();
    for (trial, fragment, editable) in trials {
        let (m, handle): (Bound<'_, PyAny>, Bound<'_, PyAny>) =
            kept.call_method1("take", (fragment, *editable, cache)).unwrap().extract().unwrap();
        let fresh = models.getattr("fresh").unwrap().call1((fragment,)).unwrap();
        let differ: Vec<String> = models.getattr("differences").unwrap().call1((&m, &fresh)).unwrap().extract().unwrap();
        assert!(differ.is_empty(), "{trial}: the model differs from a fresh compile in {differ:?}");
        kept.call_method1("give_back", (&m, &handle)).unwrap();
    }
    let count = |attr: &str| -> usize { kept.getattr(attr).unwrap().extract().unwrap() };
    (count("compiled"), count("loaded"))
}

/// The cache key of a trial's template: its structure's, or for a scene the edit does not cover
/// its whole fragment's.
fn template_key(py: Python<'_>, fragment: &str, editable: bool) -> String {
    let models = py.import("envs.mujoco_models").unwrap();
    if !editable {
        return models.getattr("whole_key").unwrap().call1((fragment,)).unwrap().extract().unwrap();
    }
    let objects_xml = py.import("envs.mujoco_scene").unwrap().getattr("objects_alone").unwrap().call1((fragment,)).unwrap();
    let objects = py.import("mujoco").unwrap().getattr("MjModel").unwrap().call_method1("from_xml_string", (objects_xml,)).unwrap();
    let structure = models.getattr("structure_key").unwrap().call1((&objects,)).unwrap();
    models.getattr("template_key").unwrap().call1((&objects, structure)).unwrap().extract().unwrap()
}

fn entry_file(cache: &Bound<'_, PyAny>, key: &str) -> std::path::PathBuf {
    let path: Option<String> = cache.call_method1("find", (key,)).unwrap().extract().unwrap();
    path.unwrap_or_else(|| panic!("the cache has no entry for {key}")).into()
}

/// Two trials of one task whose structures differ (another number of distractors).
fn two_structures(py: Python<'_>, trials: &[(String, String, bool)]) -> (String, String) {
    let rigid: Vec<&(String, String, bool)> = trials.iter().filter(|t| t.2).collect();
    let task = |name: &str| name.split(' ').next().unwrap().to_string();
    for (i, a) in rigid.iter().enumerate() {
        for b in &rigid[i + 1..] {
            let (ka, kb) = (template_key(py, &a.1, true), template_key(py, &b.1, true));
            if task(&a.0) == task(&b.0) && ka != kb {
                return (ka, kb);
            }
        }
    }
    panic!("no task has two trials of different structures");
}

#[test]
fn templates_from_a_cold_a_warm_and_a_spoilt_cache_equal_fresh_compiles() {
    python::init().unwrap();
    let trials = trial_fragments(2);
    let dir = scratch("scene-cache-models");
    Python::attach(|py| {
        let cache = template_cache_at(py, &dir).unwrap();
        let (compiled, loaded) = every_trial_equals_its_fresh_compile(py, &trials, &cache);
        assert!(compiled > 0 && loaded == 0, "a cold cache: {compiled} compiled, {loaded} loaded");
        let (compiled, loaded) = every_trial_equals_its_fresh_compile(py, &trials, &cache);
        assert_eq!(compiled, 0, "a warm cache has every scene's template");
        assert!(loaded > 0);

        // Planted: a structure's entry holding (with a sound check) another structure's model,
        // a third structure's model file with a byte changed, and a cloth trial's cut short.
        let (mine, other) = two_structures(py, &trials);
        let foreign = std::fs::read(entry_file(&cache, &other)).unwrap();
        let array = py.import("numpy").unwrap().call_method1("frombuffer", (PyBytes::new(py, &foreign), "uint8")).unwrap();
        cache.call_method1("store", (&mine, array)).unwrap();
        let third = trials.iter().filter(|t| t.2).map(|t| template_key(py, &t.1, true)).find(|k| *k != mine && *k != other).unwrap();
        let corrupt = entry_file(&cache, &third);
        let mut bytes = std::fs::read(&corrupt).unwrap();
        let middle = bytes.len() / 2;
        bytes[middle] ^= 0x40;
        std::fs::write(&corrupt, &bytes).unwrap();
        let cloth = trials.iter().find(|t| !t.2).expect("the cloth's trials");
        let cut = entry_file(&cache, &template_key(py, &cloth.1, false));
        let len = std::fs::metadata(&cut).unwrap().len();
        std::fs::OpenOptions::new().write(true).open(&cut).unwrap().set_len(len / 3).unwrap();

        let (compiled, _) = every_trial_equals_its_fresh_compile(py, &trials, &cache);
        assert_eq!(compiled, 3, "each planted entry, and only those, is compiled again");
        assert!(std::fs::read(entry_file(&cache, &mine)).unwrap() != foreign, "the mismatched entry was rewritten");
        assert_eq!(std::fs::metadata(entry_file(&cache, &template_key(py, &cloth.1, false))).unwrap().len(), len);
    });
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_runs_episodes_are_the_same_with_a_cold_a_warm_and_no_template_cache() {
    let dir = scratch("scene-cache-runs");
    let cache = dir.join("cache");
    let run = |name: &str, setting: &std::path::Path| run_two_tasks(&dir.join(name), setting, 1).1;
    let cold = run("cold", &cache);
    let entries = std::fs::read_dir(&cache).unwrap().filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "mjb")).count();
    assert!(entries > 0, "the cold run wrote its scenes' templates");
    assert_eq!(run("warm", &cache), cold, "the warm cache changed an episode");
    assert_eq!(run("none", std::path::Path::new("off")), cold, "no cache changed an episode");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The oracle on two tasks' two trials into `out`, with the template cache `setting`: its stderr
/// and its episodes without their timings. No template may have been refused.
fn run_two_tasks(out: &std::path::Path, setting: &std::path::Path, jobs: u32) -> (String, Vec<EpisodeRecord>) {
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_flowbench"))
        .args(["run", "--model", "oracle", "--backend", "mujoco", "--tasks", "mug-pickup,drawer-close", "--trials", "2", "--jobs"])
        .arg(jobs.to_string())
        .arg("--out")
        .arg(out)
        .env(CACHE_VAR, setting)
        .current_dir(root())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&status.stderr).to_string();
    assert!(status.status.success(), "{stderr}");
    assert!(!stderr.contains("warning: scene template"), "{stderr}");
    (stderr, run_episodes(out).iter().map(without_timings).collect())
}

/// The number after `label` in `text` ("compiled 3" → 3).
fn count_after(text: &str, label: &str) -> Option<u64> {
    let rest = &text[text.find(label)? + label.len()..];
    rest.trim_start().split(|c: char| !c.is_ascii_digit()).next()?.parse().ok()
}

/// The template files (`.mjb`) in `cache`.
fn templates_in(cache: &std::path::Path) -> Vec<std::path::PathBuf> {
    let files = std::fs::read_dir(cache).unwrap().map(|e| e.unwrap().path());
    files.filter(|p| p.extension().is_some_and(|x| x == "mjb")).collect()
}

#[test]
fn a_cold_cache_is_filled_before_the_workers_start_and_a_warm_one_starts_no_pre_pass() {
    let dir = scratch("scene-cache-prepass");
    let cache = dir.join("cache");
    let run = |name: &str, setting: &std::path::Path| {
        let (stderr, episodes) = run_two_tasks(&dir.join(name), setting, 2);
        assert!(!stderr.contains("pre-pass failed"), "{stderr}");
        (stderr.lines().find(|l| l.starts_with("scene templates:")).map(str::to_string), episodes)
    };
    let (cold_line, cold) = run("cold", &cache);
    let cold_line = cold_line.expect("a MuJoCo run reports its scene templates");
    let compiled = count_after(&cold_line, "pre-pass compiled").unwrap_or_else(|| panic!("{cold_line}"));
    assert!(compiled > 0, "{cold_line}");
    assert_eq!(templates_in(&cache).len() as u64, compiled, "each template the pre-pass compiled is cached: {cold_line}");
    assert_eq!(count_after(&cold_line, "the workers compiled"), Some(0), "{cold_line}");
    assert_eq!(count_after(&cold_line, "loaded"), Some(4), "each trial's scene from its template: {cold_line}");

    let (off_line, off) = run("off", std::path::Path::new("off"));
    assert_eq!(off, cold, "the pre-pass changed an episode");
    let off_line = off_line.expect("the workers' counts");
    assert!(
        off_line.starts_with("scene templates: no pre-pass;") && count_after(&off_line, "the workers compiled") > Some(0),
        "{off_line}"
    );

    let (warm_line, warm) = run("warm", &cache);
    assert_eq!(warm, cold, "the warm cache changed an episode");
    let warm_line = warm_line.unwrap();
    assert!(warm_line.contains("all cached; pre-pass skipped"), "no child on a warm cache: {warm_line}");
    assert_eq!(count_after(&warm_line, "the workers compiled"), Some(0), "{warm_line}");

    // A template gone (evicted, its check with it): the index's hint fails, and the pre-pass
    // makes that one again.
    let evicted = &templates_in(&cache)[0];
    std::fs::remove_file(evicted.with_extension("json")).unwrap();
    std::fs::remove_file(evicted).unwrap();
    let (again, _) = run("again", &cache);
    let again = again.unwrap();
    assert_eq!(count_after(&again, "pre-pass compiled"), Some(1), "{again}");
    assert_eq!(count_after(&again, "the workers compiled"), Some(0), "{again}");
    let _ = std::fs::remove_dir_all(&dir);
}

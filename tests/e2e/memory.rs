//! A worker's memory over many episodes: a SAPIEN scene is freed the moment its engine is
//! dropped (not at Python's next cycle collection), and a worker over `run.max_worker_rss_mb` is
//! replaced between episodes without losing or repeating one. `flowbench soak` measures the
//! growth itself over hundreds of episodes (results/soak/).

use flowbench::scene::build_trial;
use flowbench::sim::sapien::SapienEngine;
use flowbench::sim::Render;
use pyo3::prelude::*;

use crate::util::{config, flowbench, run_episodes, scratch, tasks, without_timings};

/// The `World` objects the cycle collector still tracks: with the collector off, a scene kept
/// alive by a reference cycle is one of them until a collection that never comes.
fn worlds_alive(py: Python<'_>) -> PyResult<usize> {
    let objects = py.import("gc")?.call_method0("get_objects")?;
    let mut n = 0;
    for o in objects.try_iter()? {
        if o?.get_type().name()? == "World" {
            n += 1;
        }
    }
    Ok(n)
}

#[test]
fn a_sapien_scene_is_freed_as_soon_as_its_engine_is_dropped() {
    flowbench::sim::python::init().unwrap();
    let cfg = config();
    let t = tasks().task("safe-open").unwrap();
    let trial = build_trial(t, tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap(), &cfg.camera, 0);
    Python::attach(|py| py.import("gc")?.call_method0("disable").map(|_| ())).unwrap();
    let before = Python::attach(worlds_alive).unwrap();
    let mut engine = SapienEngine::new(&trial.desc).unwrap();
    engine.render(false).unwrap();
    assert_eq!(Python::attach(worlds_alive).unwrap(), before + 1, "the engine's World is tracked while it lives");
    drop(engine);
    let after = Python::attach(worlds_alive).unwrap();
    Python::attach(|py| py.import("gc")?.call_method0("enable").map(|_| ())).unwrap();
    assert_eq!(after, before, "the dropped engine's World waits for the cycle collector, with its whole scene");
}

#[test]
fn a_worker_over_the_memory_ceiling_is_replaced_between_episodes() {
    let dir = scratch("memory-ceiling");
    let (plain, capped) = (dir.join("plain"), dir.join("capped"));
    let common = ["run", "--model", "oracle", "--tasks", "drawer-close,mug-pickup", "--trials", "2", "--jobs", "1"];
    let (code, text) = flowbench(&[&common[..], &["--out", plain.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{text}");
    assert!(!text.contains("replaced"), "{text}");
    // 1 MB: every worker is over it after its first episode.
    let capped_args = ["--set", "run.max_worker_rss_mb=1", "--out", capped.to_str().unwrap()];
    let (code, text) = flowbench(&[&common[..], &capped_args[..]].concat());
    assert_eq!(code, 0, "{text}");
    // Four episodes, each on a fresh worker: three replacements, none after the last.
    assert!(text.contains("3 replaced over run.max_worker_rss_mb"), "{text}");
    assert_eq!(text.matches("replacing the worker").count(), 3, "{text}");
    let (a, b) = (run_episodes(&plain), run_episodes(&capped));
    assert_eq!(b.len(), 4, "each episode once: {b:?}");
    let key = |r: &flowbench::results::record::EpisodeRecord| (r.task.clone(), r.trial);
    let keys: std::collections::BTreeSet<_> = b.iter().map(key).collect();
    assert_eq!(keys.len(), 4, "{keys:?}");
    for r in &b {
        let same = a.iter().find(|p| key(p) == key(r)).expect("the same episodes");
        assert_eq!(without_timings(same), without_timings(r), "a fresh worker gives the same episode");
    }
    // The ceiling is how a run is carried out, not what it evaluates: the same config, the same hash.
    let hash = |d: &std::path::Path| std::fs::read_to_string(d.join("config.json")).unwrap();
    assert_eq!(hash(&plain), hash(&capped));
    let _ = std::fs::remove_dir_all(&dir);
}

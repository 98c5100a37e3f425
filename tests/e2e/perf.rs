//! `flowbench perf` on a small plan: the run, the export, a fresh worker's first scene, the
//! engine floor and the fold's step beside its own floor it measures, each target it has a figure
//! for judged met or missed in `perf.csv`, and a line for each in `perf.md`.

use crate::util::{flowbench, scratch};

/// `perf.csv`'s rows as (metric, value, target, met).
fn rows(csv: &str) -> Vec<(String, f64, String, String)> {
    csv.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 6, "a perf.csv row has 6 fields: {l}");
            (f[0].to_string(), f[2].parse().unwrap_or(f64::NAN), f[4].to_string(), f[5].to_string())
        })
        .collect()
}

#[test]
fn perf_measures_a_small_plan_and_judges_each_target() {
    let out = scratch("perf").join("perf");
    let (code, text) = flowbench(&[
        "perf",
        "--tasks",
        "drawer-close,mug-putdown,clothes-fold",
        "--trials",
        "1",
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{text}");
    let rows = rows(&std::fs::read_to_string(out.join("perf.csv")).unwrap());
    let value = |m: &str| rows.iter().find(|r| r.0 == m).unwrap_or_else(|| panic!("perf.csv has no {m}")).1;
    assert_eq!(value("episodes"), 3.0);
    assert_eq!(value("successes"), 3.0, "the oracle solves the three tasks");
    // 16 clips of each task (four scenes of four), made by the export's workers.
    assert_eq!(value("export_clips"), 48.0);
    assert!(value("export_clips_per_s") > 0.0);
    // The floor steps and renders the same scenes on the bare engine (every step of the
    // episodes replayed from its chunk's state, or perf stops), and steps their last states for
    // the first floor beside it; its summary is the rigid tasks', the fold has rows of its own.
    assert_eq!(value("floor_episodes"), 2.0);
    for m in [
        "physics_us_per_step.floor",
        "physics_us_per_step.floor.last_state",
        "physics_us_per_step.in_engine",
        "render_ms_per_frame.floor",
        "episode_over_floor",
        "episode_over_floor.last_state",
        "cloth_physics_ms_per_step.floor",
        "cloth_physics_ms_per_step.floor.last_state",
        "cloth_episode_s",
    ] {
        assert!(value(m) > 0.0 && value(m).is_finite(), "{m} = {}", value(m));
    }
    // The step loop's time inside MuJoCo's calls is part of it.
    assert!(value("physics_us_per_step.in_engine") < value("physics_us_per_step.episode"));
    // A fresh worker's first scene, with a template cache of perf's own, empty and then filled.
    for m in ["first_scene_s.cold", "first_scene_s.warm"] {
        assert!(value(m) > 0.0 && value(m).is_finite(), "{m} = {}", value(m));
    }
    assert!(out.join("first-scene/warm0/episodes.jsonl").is_file(), "the first-scene runs are kept");
    assert!(value("cloth_physics_ms_per_step.in_engine") < value("cloth_physics_ms_per_step.episode"));
    // The cloth's solve is counted in the episode and on the bare engine, within the solver's
    // cap of 100 iterations a step.
    for m in ["cloth_solver_iterations_per_step.episode", "cloth_solver_iterations_per_step.floor"] {
        assert!(value(m) > 1.0 && value(m) <= 100.0, "{m} = {}", value(m));
    }
    assert!(value("cloth_physics_steps") > 1000.0, "a fold is seconds of simulated time");

    let md = std::fs::read_to_string(out.join("perf.md")).unwrap();
    let judged: Vec<_> = rows.iter().filter(|r| !r.2.is_empty()).collect();
    let names: Vec<&str> = judged.iter().map(|r| r.0.as_str()).collect();
    for m in [
        "peak_rss_per_worker_mb",
        "overhead_over_engine",
        "export_clips_per_s",
        "episode_over_floor",
        "first_scene_s.warm",
        "cloth_episode_s",
    ] {
        assert!(names.contains(&m), "{m} is not judged against its target: {names:?}");
    }
    for (metric, _, _, met) in judged {
        let line = md
            .lines()
            .find(|l| l.contains(&format!("`{metric}`")) && l.starts_with("- "))
            .unwrap_or_else(|| panic!("perf.md has no line for {metric}"));
        match met.as_str() {
            "true" => assert!(line.starts_with("- met "), "{line}"),
            "false" => assert!(line.starts_with("- **missed** ") && line.contains("; "), "a miss gives its reason: {line}"),
            other => panic!("{metric}: met is {other:?}"),
        }
    }
}

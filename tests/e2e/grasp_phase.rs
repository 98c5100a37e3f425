//! The grasp phase may neither do nor undo the task. On every task and both engines it moves the
//! measure far less than the 1 cm / 2° limit, with a margin that no machine's rounding can cross;
//! one that does move it ends the episode as `grasp_disturbed` before any policy step, and the
//! reports count it apart. The run also records the task definitions it ran, so both hashes see
//! the edited tasks file.
//!
//! Regression (issue #12): the held toy car slid 1.04–1.36 cm down between SAPIEN's fingers while
//! they closed (gravity acted before the grip did), and handle grasps turned doors and lids by up
//! to 1.8° as the fingers hit the bar.

use flowbench::config::{sha256_hex, TASK_DEFINITIONS_KEY};
use flowbench::flow::{Flow, FlowError, FlowInput, FlowPredictor, ModelInfo};
use flowbench::judge::failure::FailureLabel;

use crate::util::{config_on, episode_in, flowbench, root, run_episodes, scratch, task_ids_on};

/// Far below the run-time limit (1 cm, 2°), so that a machine's rounding cannot cross it.
const MAX_M: f64 = 0.003;
const MAX_DEG: f64 = 0.6;
/// The trials tried per task and engine (the committed baselines hold 10 each).
const TRIALS: u32 = 3;

/// Ends the episode at its first prediction: the grasp phase runs in full, the loop does not.
struct StopAfterGrasp;

impl FlowPredictor for StopAfterGrasp {
    fn info(&self) -> ModelInfo {
        ModelInfo { needs_rgb: false, ..ModelInfo::named("stop-after-grasp") }
    }

    fn predict(&mut self, _input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        Err(FlowError::model("stopped after the grasp phase"))
    }
}

/// The largest grasp-phase delta per task over `trials` trials, in the task's measure unit.
pub fn max_deltas(backend: &str, tasks: &[String], trials: u32) -> Vec<(String, f64, String)> {
    let cfg = config_on(backend);
    tasks
        .iter()
        .map(|id| {
            let mut worst: f64 = 0.0;
            let mut unit = String::new();
            for trial in 0..trials {
                let r = episode_in(&cfg, id, trial, &mut StopAfterGrasp);
                assert!(r.failure.is_some(), "{id} #{trial}: succeeded without a prediction");
                worst = worst.max(r.grasp_phase_delta);
                unit = r.measure_unit.clone();
            }
            (id.clone(), worst, unit)
        })
        .collect()
}

fn holds_far_below_the_limit(backend: &str) {
    let trials = std::env::var("FLOWBENCH_GRASP_TRIALS").ok().and_then(|v| v.parse().ok()).unwrap_or(TRIALS);
    let tasks = match std::env::var("FLOWBENCH_GRASP_TASKS") {
        Ok(list) => list.split(',').map(String::from).collect(),
        Err(_) => task_ids_on(backend),
    };
    let mut over = Vec::new();
    for (id, delta, unit) in max_deltas(backend, &tasks, trials) {
        let limit = if unit == "deg" { MAX_DEG } else { MAX_M };
        println!("{backend} {id}: max grasp-phase delta {delta:.5} {unit} over {trials} trials");
        if delta >= limit {
            over.push(format!("{id}: {delta:.5} {unit}"));
        }
    }
    assert!(over.is_empty(), "{backend}: grasp phases moved the measure by {over:?} (limit {MAX_M} m / {MAX_DEG}°)");
}

on_each_backend!(the_grasp_phase_moves_no_measure_near_the_limit, super::holds_far_below_the_limit);

/// tasks.yaml with the laptop's lid swinging freely (no damping, no friction) and 120 times
/// heavier (30 kg), more than the arm can hold by its handle: it sags shut by 12° during the
/// settle. (At 3 kg it fell shut while the fingers closed, until the grasp phase held the joint
/// still then; at 10 kg the arm holds it within 0.8°.)
fn free_overweight_lid() -> String {
    let text = std::fs::read_to_string(root().join("tasks.yaml")).unwrap();
    let at = text.find("  - id: laptop\n").expect("tasks.yaml has the laptop");
    let (before, laptop) = text.split_at(at);
    let edits =
        [("lid_mass_kg: 0.25", "lid_mass_kg: 30.0"), ("damping: 0.2\n", "damping: 0.0\n"), ("frictionloss: 0.8\n", "frictionloss: 0.0\n")];
    let mut edited = laptop.to_string();
    for (from, to) in edits {
        assert!(edited.contains(from), "the laptop's entry in tasks.yaml changed ({from:?}): update this edit");
        edited = edited.replacen(from, to, 1);
    }
    format!("{before}{edited}")
}

#[test]
fn a_grasp_phase_that_moves_the_measure_ends_the_episode_as_grasp_disturbed() {
    let dir = scratch("grasp-disturbed");
    let tasks = dir.join("tasks.yaml");
    std::fs::write(&tasks, free_overweight_lid()).unwrap();
    let out = dir.join("run");
    let file = format!("run.tasks_file={}", tasks.display());
    let args = ["run", "--model", "null", "--tasks", "laptop-close", "--trials", "1", "--jobs", "1", "--set", &file];
    let (code, text) = flowbench(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{text}");

    let r = &run_episodes(&out)[0];
    assert_eq!(r.failure, Some(FailureLabel::GraspDisturbed), "{r:?}");
    assert!(!r.success && r.steps == 0 && r.predictions == 0, "no policy step may run: {r:?}");
    assert!(r.grasp_phase_delta >= 2.0, "{r:?}");
    let message = r.message.as_deref().unwrap();
    assert!(message.contains(&format!("{:.4} deg", r.grasp_phase_delta)) && message.contains("the limit is 2 deg"), "{message}");

    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!((summary["grasp_disturbed"].as_u64(), summary["model_errors"].as_u64()), (Some(1), Some(0)), "{summary}");
    assert_eq!((summary["overall"]["trials"].as_u64(), summary["overall"]["successes"].as_u64()), (Some(1), Some(0)));
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("grasp_disturbed×1") && table.contains("grasp_disturbed in 1 episode(s)"), "{table}");
    let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
    assert!(
        csv.lines().next().unwrap().ends_with(",model_errors,grasp_disturbed") && csv.lines().last().unwrap().ends_with(",0,1"),
        "{csv}"
    );

    // config.json holds the edited definition of the task run (and no other), and the
    // provenance its hash.
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    let defs = &config[TASK_DEFINITIONS_KEY];
    assert_eq!(defs["tasks"].as_array().unwrap().len(), 1, "{defs}");
    assert_eq!(defs["tasks"][0]["id"], "laptop-close");
    assert_eq!(defs["objects"][0]["builder"]["lid_mass_kg"], 30.0);
    let p = &summary["provenance"];
    assert_eq!(p["tasks_sha256"].as_str().unwrap(), sha256_hex(defs));
    assert_eq!(p["config_hash"].as_str().unwrap(), flowbench::config::config_hash(&config));
    assert_eq!((p["privileged"].as_bool(), p["model_in_process"].as_bool()), (Some(false), Some(false)), "{p}");
    assert!(p["git_dirty"].is_boolean(), "{p}");
}

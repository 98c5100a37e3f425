//! The grasp phase neither does nor undoes the task, with a margin that no machine's rounding can
//! cross: on every task and both engines, the measure moves far less than the 1 cm / 2° limit.
//!
//! Regression (issue #12): the held toy car slid 1.04–1.36 cm down between SAPIEN's fingers while
//! they closed (gravity acted before the grip did), and handle grasps turned doors and lids by up
//! to 1.8° as the fingers hit the bar.

use flowbench::flow::{Flow, FlowError, FlowInput, FlowPredictor};

use crate::util::{config_on, episode_in, task_ids_on};

/// Far below the run-time limit (1 cm, 2°), so that a machine's rounding cannot cross it.
const MAX_M: f64 = 0.003;
const MAX_DEG: f64 = 0.6;
/// The trials tried per task and engine (the committed baselines hold 10 each).
const TRIALS: u32 = 3;

/// Ends the episode at its first prediction: the grasp phase runs in full, the loop does not.
struct StopAfterGrasp;

impl FlowPredictor for StopAfterGrasp {
    fn name(&self) -> String {
        "stop-after-grasp".into()
    }

    fn needs_rgb(&self) -> bool {
        false
    }

    fn predict(&mut self, _input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        Err(FlowError::Model("stopped after the grasp phase".into()))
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

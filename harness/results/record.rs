//! One line of `episodes.jsonl`: what an episode did and how it ended. The schema is documented in
//! docs/results.md; field names containing `wall` or `latency`, or ending in `_ms`, are the
//! only ones allowed to differ between reruns (docs/conventions.md).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::judge::failure::FailureLabel;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EpisodeRecord {
    pub task: String,
    pub trial: u32,
    pub seed: u64,
    pub backend: String,
    pub model: String,
    pub success: bool,
    /// The task's continuous measure at the end of the episode (see `measure_unit`).
    pub measure: Option<f64>,
    /// `deg`, `m`: what `measure` is.
    pub measure_unit: String,
    /// `None` on success; a label from the closed set otherwise (`n/a` episodes are not written).
    pub failure: Option<FailureLabel>,
    /// Free text for the failure (a model's exception, the IK residual, …).
    pub message: Option<String>,
    /// Policy steps taken.
    pub steps: u32,
    /// Simulated time of the closed loop (grasp phase excluded).
    pub sim_time_s: f64,
    /// The task measure's change during the grasp phase (must stay < 2° or 1 cm).
    pub grasp_phase_delta: f64,
    /// The cloth's weld-assisted grasp was on (docs/conventions.md, `assisted_grasp`).
    pub assisted_grasp: bool,
    /// Closed-loop flow accuracy against the oracle's flow for the same query points, cm: the
    /// mean over the episode's predictions of each prediction's ADE (all points, steps 1..=T)
    /// and FDE (step T). `None` when the model made no valid prediction.
    #[serde(default)]
    pub ade_cm: Option<f64>,
    #[serde(default)]
    pub fde_cm: Option<f64>,
    /// With M > 1 samples: the same mean of the best sample's ADE (minADE).
    #[serde(default)]
    pub min_ade_cm: Option<f64>,
    /// Valid predictions the policy acted on.
    #[serde(default)]
    pub predictions: u32,
    /// Wall time of each model call, ms.
    #[serde(default)]
    pub model_latency_ms: Vec<f64>,
    /// Tracking error per policy step that moved the arm: the last TCP target it commanded
    /// against the engine's own TCP site after the settle phase, in mm and degrees (absent in
    /// files written before the field existed).
    #[serde(default)]
    pub track_err_mm: Vec<f64>,
    #[serde(default)]
    pub track_err_deg: Vec<f64>,
    pub wall_time_s: f64,
    /// Wall time per stage of the episode, ms (`episode::stages::STAGES`; they add up to
    /// `wall_time_s`). Timings, so outside the determinism rule like `wall_time_s`.
    #[serde(default)]
    pub stage_wall_ms: BTreeMap<String, f64>,
    /// The episode's rollout video, relative to the run directory (`videos/<task>-t<trial>.gif`),
    /// when `run.videos` chose it; absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub video: Option<String>,
}

impl EpisodeRecord {
    /// The episode's outcome in one word: `success`, else its failure label.
    pub fn outcome_word(&self) -> &'static str {
        if self.success {
            "success"
        } else {
            self.failure.map(|f| f.as_str()).unwrap_or_default()
        }
    }
}

/// One line of `flows.jsonl` (with `run.record_flows`): a policy step's query points and the flow
/// the policy acted on, camera frame, metres.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StepFlow {
    pub task: String,
    pub trial: u32,
    pub step: u32,
    pub instruction: String,
    pub query: Vec<[f64; 3]>,
    pub flow: Vec<Vec<[f64; 3]>>,
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// An episode of `task` for the tests of the layers that read records: a success unless
    /// `failure` says otherwise, its numbers derived from `trial`.
    pub(crate) fn rec(task: &str, trial: u32, failure: Option<FailureLabel>) -> EpisodeRecord {
        EpisodeRecord {
            task: task.to_string(),
            trial,
            seed: trial as u64,
            backend: "mujoco".to_string(),
            model: "oracle".to_string(),
            success: failure.is_none(),
            measure: Some(trial as f64),
            measure_unit: "deg".to_string(),
            failure,
            message: None,
            steps: 2 + trial,
            sim_time_s: 1.0,
            grasp_phase_delta: 0.0,
            assisted_grasp: task == "clothes-fold",
            ade_cm: Some(0.1 * trial as f64),
            fde_cm: Some(0.2 * trial as f64),
            min_ade_cm: None,
            predictions: 2 + trial,
            model_latency_ms: vec![1.0, 2.0 + trial as f64],
            track_err_mm: vec![f64::from(trial), 1.0],
            track_err_deg: vec![0.1],
            wall_time_s: 0.5,
            stage_wall_ms: Default::default(),
            video: None,
        }
    }
}

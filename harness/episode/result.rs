//! What an episode produces: its record (the `episodes.jsonl` line) and, with `run.record_flows`,
//! every step's query and flow; and the tally the loop keeps of its predictions and timings until
//! the record is written at the end.

use std::time::Instant;

use super::ending::Ending;
use super::engine_counts;
use super::recorder::RecordedEngine;
use super::stages::Stages;
use super::EpisodeSpec;
use crate::child::own_cpu_s;
use crate::control::kinematics::Kinematics;
use crate::judge::criteria::criterion_measure_unit;
use crate::judge::failure::FailureLabel;
use crate::results::record::{EpisodeRecord, StepFlow};
use crate::sim::{Engine, SimError};

/// An episode's results: its record, and with `run.record_flows` every step's query and flow.
pub struct EpisodeResult {
    pub record: EpisodeRecord,
    pub flows: Vec<StepFlow>,
}

impl EpisodeSpec<'_> {
    /// The record of the episode before it runs: who it is, and nothing done yet. An episode whose
    /// worker died or hung (`sim_crash`, `timeout_wall` from the supervisor) keeps this record.
    pub fn blank_record(&self, model: String) -> EpisodeRecord {
        let spec = self;
        EpisodeRecord {
            task: spec.task.id.to_string(),
            trial: spec.trial,
            seed: spec.seed,
            backend: spec.cfg.run.backend.to_string(),
            model,
            success: false,
            measure: None,
            measure_unit: criterion_measure_unit(&spec.task.success).to_string(),
            failure: None,
            message: None,
            steps: 0,
            sim_time_s: 0.0,
            grasp_phase_delta: 0.0,
            assisted_grasp: spec.task.assisted_grasp,
            ade_cm: None,
            fde_cm: None,
            min_ade_cm: None,
            predictions: 0,
            model_latency_ms: Vec::new(),
            track_err_mm: Vec::new(),
            track_err_deg: Vec::new(),
            wall_time_s: 0.0,
            stage_wall_ms: Default::default(),
            video: None,
        }
    }
}

/// What the episode accumulates while it runs: the record's step-by-step fields, the model's
/// predictions, and where the time goes.
pub struct Tally {
    pub record: EpisodeRecord,
    pub ade: Vec<f64>,
    pub fde: Vec<f64>,
    pub min_ade: Vec<f64>,
    pub latency_ms: Vec<f64>,
    pub flows: Vec<StepFlow>,
    pub stages: Stages,
    pub wall: Instant,
    /// The IK's and Ruckig's busy seconds before the episode (they count the worker's whole life).
    ik_before: f64,
    ruckig_before: f64,
    /// The worker's CPU seconds before the episode (`engine_counts.rs`).
    cpu_before: f64,
}

fn mean(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

impl Tally {
    pub fn start(spec: &EpisodeSpec<'_>, model: String, kin: &Kinematics) -> Self {
        Self {
            wall: Instant::now(),
            record: spec.blank_record(model),
            ade: Vec::new(),
            fde: Vec::new(),
            min_ade: Vec::new(),
            latency_ms: Vec::new(),
            flows: Vec::new(),
            stages: Stages::default(),
            ik_before: kin.ik_seconds(),
            ruckig_before: crate::control::trajectory::planning_seconds(),
            cpu_before: own_cpu_s(),
        }
    }

    /// The result of an episode whose scene could not be built.
    pub fn no_scene(mut self, e: SimError) -> EpisodeResult {
        self.record.failure = Some(FailureLabel::SimCrash);
        self.record.message = Some(format!("building the scene: {e}"));
        self.record.wall_time_s = self.wall.elapsed().as_secs_f64();
        self.record.stage_wall_ms = self.stages.into_ms(self.wall.elapsed());
        EpisodeResult { record: self.record, flows: Vec::new() }
    }

    /// The result of an episode that ran and ended with `ending`, closing its engine.
    pub fn finish(mut self, engine: RecordedEngine<'_>, ending: Ending, kin: &Kinematics) -> EpisodeResult {
        // The recorder's frames are rendering too (the engine counts only observations).
        self.stages.add("render", engine.recorder.render_s());
        let busy = engine.busy();
        self.stages.add("render", busy.render_s);
        self.stages.add("physics", busy.physics_s);
        self.stages.add("ik", kin.ik_seconds() - self.ik_before);
        // Ruckig plans inside the controllers (joint and OSC segments alike).
        self.stages.add("ruckig", crate::control::trajectory::planning_seconds() - self.ruckig_before);
        // Closing the renderer and freeing the model belong to the scene's cost.
        self.stages.time("scene", || drop(engine));
        let r = &mut self.record;
        (r.success, r.failure, r.message) = match ending {
            Ending::Success => (true, None, None),
            Ending::Failure { label, message } => (false, Some(label), Some(message)),
        };
        r.ade_cm = mean(&self.ade);
        r.fde_cm = mean(&self.fde);
        r.min_ade_cm = mean(&self.min_ade);
        r.predictions = self.ade.len() as u32;
        r.model_latency_ms = self.latency_ms;
        r.wall_time_s = self.wall.elapsed().as_secs_f64();
        r.stage_wall_ms = self.stages.into_ms(self.wall.elapsed());
        engine_counts::append(r, &busy, own_cpu_s() - self.cpu_before);
        EpisodeResult { record: self.record, flows: self.flows }
    }
}

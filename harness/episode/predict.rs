//! The predict step: the model's flow for the step's query points (validated, and one sample
//! chosen when it returns several), scored against the oracle's flow for the same points, the
//! reference for ADE/FDE whatever the model.

use std::time::Instant;

use nalgebra::Point3;

use super::ending::{Ending, StepError};
use super::observe::Observation;
use super::Episode;
use crate::flow::accuracy::ade_fde_cm;
use crate::flow::select::choose;
use crate::flow::{predict_checked, Flow, FlowInput, FlowPredictor, Oracle, Privileged, StepCamera};
use crate::judge::failure::FailureLabel;
use crate::observe::config::ObserveConfig;
use crate::results::record::StepFlow;
use crate::scene::motion::ideal_increments;
use crate::sim::measure::part_state;
use crate::spec::seed::SeedRng;

impl Episode<'_> {
    /// The ideal motion's privileged state for the step: what the reference oracle (and only a
    /// built-in reference model) sees.
    fn privileged(&self, obs: &Observation) -> Result<Privileged, StepError> {
        let task = self.spec.task;
        let state = part_state(&self.engine, &self.trial, &self.start)?;
        Ok(Privileged {
            increments_world: ideal_increments(&task.motion, task.action, &state, self.spec.cfg.flow.horizon),
            camera_pose: self.camera,
            on_part: obs.query.iter().map(|&i| self.moving_labels.contains(&obs.cloud.labels[i])).collect(),
        })
    }

    /// The flow the step executes. A model that fails or returns an invalid flow ends the episode
    /// as `model_error`.
    pub(super) fn predict(&mut self, obs: &Observation, step: u32, step_rng: &SeedRng) -> Result<Flow, Ending> {
        let (cfg, task) = (self.spec.cfg, self.spec.task);
        let query: Vec<Point3<f64>> = obs.query.iter().map(|&i| obs.cloud.points[i]).collect();
        let referencing = Instant::now();
        let privileged = self.privileged(obs)?;
        // The image only for a model that asked for it (a copy, its no-point pixels zeroed).
        let depth = if self.model.info().wants.rgbd { model_depth(&obs.frame.depth, &cfg.observe) } else { Vec::new() };
        let camera = StepCamera { intrinsics: obs.intrinsics, pose: self.camera, depth: Some(&depth), rgb: obs.frame.rgb.as_deref() };
        let mut input = FlowInput {
            scene: &obs.cloud,
            query: &query,
            instruction: &task.instruction,
            horizon: cfg.flow.horizon,
            seed: step_rng.fork("model").next_u64(),
            privileged: Some(&privileged),
            camera: Some(&camera),
        };
        let reference = Oracle::new().predict(&input).map_err(StepError::Reference)?.remove(0);
        self.tally.stages.add("reference", referencing.elapsed().as_secs_f64());
        if !self.model.info().needs_privileged {
            input.privileged = None;
        }
        let called = Instant::now();
        let predicted = predict_checked(self.model, &input);
        self.tally.latency_ms.push(called.elapsed().as_secs_f64() * 1e3);
        self.tally.stages.add("model", called.elapsed().as_secs_f64());
        let samples = predicted.map_err(|e| Ending::fail(FailureLabel::ModelError, e.to_string()))?;
        let flow = choose(&samples, cfg.flow.sample_select);
        self.score(&flow, &samples, &reference);
        if cfg.run.record_flows {
            self.tally.flows.push(StepFlow {
                task: task.id.to_string(),
                trial: self.spec.trial,
                step,
                instruction: task.instruction.clone(),
                query: query.iter().map(|p| [p.x, p.y, p.z]).collect(),
                flow: flow.tracks.iter().map(|t| t.iter().map(|p| [p.x, p.y, p.z]).collect()).collect(),
            });
        }
        Ok(flow)
    }

    /// ADE and FDE of the chosen flow, and with several samples the best sample's ADE.
    fn score(&mut self, flow: &Flow, samples: &[Flow], reference: &Flow) {
        let acc = ade_fde_cm(flow, reference);
        self.tally.ade.push(acc.ade_cm);
        self.tally.fde.push(acc.fde_cm);
        if samples.len() > 1 {
            self.tally.min_ade.push(samples.iter().map(|s| ade_fde_cm(s, reference).ade_cm).fold(f64::INFINITY, f64::min));
        }
    }
}

/// The depth image as a model gets it: metres, 0 where the cloud takes no point (not finite, or
/// outside `observe.min_depth_m`..`max_depth_m`), so "no depth" has one spelling.
fn model_depth(depth: &[f32], cfg: &ObserveConfig) -> Vec<f32> {
    let range = cfg.min_depth_m..=cfg.max_depth_m;
    depth.iter().map(|&z| if z.is_finite() && range.contains(&f64::from(z)) { z } else { 0.0 }).collect()
}

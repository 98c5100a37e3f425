//! The native OSC's cost beside the joint controller's (`flowbench perf`, docs/perf.md): the
//! floor tasks' trial 0 run under each controller in this process, with their physics µs per step
//! and episode wall time. The OSC reads the task state (the TCP, its Jacobian, the arm's mass
//! matrix) and solves its inverses at every physics step; the bound is its episodes within about
//! 20 % of the joint controller's.

use super::bare_engine::BareEngineError;
use super::row::Row;
use crate::config::Config;
use crate::control::config::ControllerKind;
use crate::control::kinematics::Kinematics;
use crate::episode::recorder::{NoRecorder, Recorder};
use crate::episode::{run_episode_recorded, EpisodeSpec};
use crate::flow::build_model;
use crate::sim::{BareEngine, EngineTime};
use crate::spec::Tasks;

/// The OSC's episodes over the joint controller's, at most.
pub const OSC_OVER_JOINT_TARGET: f64 = 1.2;
/// The controllers compared: the joint controller, then the native OSC.
const CONTROLLERS: [ControllerKind; 2] = [ControllerKind::Joint, ControllerKind::Osc];

/// What one controller's episodes cost.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerCost {
    pub controller: ControllerKind,
    pub episodes: usize,
    pub physics_s: f64,
    pub physics_steps: u64,
    pub episode_s: f64,
    pub successes: usize,
}

impl ControllerCost {
    pub fn physics_us_per_step(&self) -> f64 {
        1e6 * self.physics_s / self.physics_steps.max(1) as f64
    }
}

/// Reads what the engine spent by the episode's end.
#[derive(Default)]
struct BusyRecorder(Option<EngineTime>);

impl Recorder for BusyRecorder {
    fn episode_ended(&mut self, engine: &mut dyn BareEngine) {
        self.0 = Some(engine.busy());
    }
}

/// Trial 0 of each of `ids` under each controller, with the configured model (perf's oracle).
/// The controllers take turns task by task, so a machine whose load drifts slows both alike.
pub fn measure_controller_cost(cfg: &Config, tasks: &Tasks, ids: &[String]) -> Result<Vec<ControllerCost>, BareEngineError> {
    let kin = Kinematics::from_mjcf(crate::sim::robot_mjcf().map_err(BareEngineError::Robot)?)?;
    let mut model = build_model(&cfg.run.model, &cfg.model_settings())?;
    let cfgs: Vec<Config> = CONTROLLERS
        .iter()
        .map(|&controller| {
            let mut c = cfg.clone();
            c.control.controller = controller;
            c
        })
        .collect();
    let mut out: Vec<ControllerCost> = CONTROLLERS
        .iter()
        .map(|&controller| ControllerCost { controller, episodes: 0, physics_s: 0.0, physics_steps: 0, episode_s: 0.0, successes: 0 })
        .collect();
    // One unmeasured episode of each first: a controller's first use (robosuite's numba, SAPIEN's
    // Pinocchio model) is not what an episode costs a warm worker.
    for c in &cfgs {
        if let Some(spec) = ids.first().and_then(|id| EpisodeSpec::of(c, tasks, id, 0)) {
            run_episode_recorded(&spec, &kin, model.as_mut(), &mut NoRecorder);
        }
    }
    for id in ids {
        for (c, cost) in cfgs.iter().zip(out.iter_mut()) {
            let spec = EpisodeSpec::of(c, tasks, id, 0).ok_or_else(|| BareEngineError::UnknownTask(id.clone()))?;
            let mut busy = BusyRecorder::default();
            let record = run_episode_recorded(&spec, &kin, model.as_mut(), &mut busy).record;
            let Some(t) = busy.0 else {
                return Err(BareEngineError::NoScene { task: id.clone(), message: record.message.unwrap_or_default() });
            };
            cost.episodes += 1;
            cost.successes += usize::from(record.success);
            cost.physics_s += t.physics_s;
            cost.physics_steps += t.physics_steps;
            cost.episode_s += record.wall_time_s;
        }
    }
    Ok(out)
}

/// perf.csv's rows: each controller's physics µs per step and mean episode seconds, and the OSC's
/// over the joint controller's, the episodes' ratio against its target.
pub fn controller_cost_rows(costs: &[ControllerCost]) -> Vec<Row> {
    let mut rows = Vec::new();
    for c in costs {
        let name = c.controller.as_str();
        rows.push(Row::new(format!("controller_physics_us_per_step.{name}"), None, c.physics_us_per_step(), "us"));
        rows.push(Row::new(format!("controller_episode_s.{name}"), None, c.episode_s / c.episodes.max(1) as f64, "s"));
    }
    let of = |k: ControllerKind| costs.iter().find(|c| c.controller == k);
    if let (Some(joint), Some(osc)) = (of(ControllerKind::Joint), of(ControllerKind::Osc)) {
        rows.push(Row::new("osc_over_joint_physics_per_step", None, osc.physics_us_per_step() / joint.physics_us_per_step(), "ratio"));
        rows.push(
            Row::new("osc_over_joint_episode_s", None, osc.episode_s / joint.episode_s.max(1e-12), "ratio")
                .target("<=", OSC_OVER_JOINT_TARGET),
        );
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cost(controller: ControllerKind, physics_s: f64, episode_s: f64) -> ControllerCost {
        ControllerCost { controller, episodes: 2, physics_s, physics_steps: 10_000, episode_s, successes: 2 }
    }

    #[test]
    fn the_osc_is_judged_against_the_joint_controller() {
        let rows = controller_cost_rows(&[cost(ControllerKind::Joint, 1.0, 4.0), cost(ControllerKind::Osc, 1.2, 4.4)]);
        let row = |m: &str| rows.iter().find(|r| r.metric == m).unwrap_or_else(|| panic!("no {m}"));
        assert_eq!(row("controller_physics_us_per_step.joint").value, 100.0);
        assert_eq!(row("controller_episode_s.osc").value, 2.2);
        assert!((row("osc_over_joint_physics_per_step").value - 1.2).abs() < 1e-12);
        let ratio = row("osc_over_joint_episode_s");
        assert!((ratio.value - 1.1).abs() < 1e-12 && ratio.met() == Some(true), "{ratio:?}");
        assert!(controller_cost_rows(&[cost(ControllerKind::Joint, 1.0, 4.0)]).iter().all(|r| r.target.is_none()));
    }
}

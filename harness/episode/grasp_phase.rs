//! The grasp phase, before the closed loop: the trial's initial object state, a privileged arm
//! configuration at the grasp pose (checked against the whole ideal motion), the arm placed there
//! and the fingers closed, then the check that this neither did nor undid the task.

use nalgebra::Point3;

use super::ending::Ending;
use super::judge::judge_state;
use super::EpisodeSpec;
use crate::config::Config;
use crate::control::configured::controller_for;
use crate::control::controller::Controller;
use crate::control::kinematics::Kinematics;
use crate::grasp::{execute_grasp, grasp_pose, ideal_tcp_path, search_configuration, steps_to_follow, GraspError, GraspPlan};
use crate::judge::failure::FailureLabel;
use crate::judge::grasp_phase::grasp_disturbance;
use crate::judge::state::ReleaseState;
use crate::results::record::EpisodeRecord;
use crate::scene::TrialScene;
use crate::sim::initial::{set_initial_state, HeldObject};
use crate::sim::measure::{part_state, record_start, PartStart};
use crate::sim::Stage;
use crate::spec::seed::SeedRng;
use crate::spec::task::TaskSpec;

/// Sets the trial's initial object state and chooses the grasp configuration, before any physics:
/// privileged placement of the arm, checked against the whole ideal motion. Returns the plan and,
/// for putdown, the held object's body and pose.
pub fn plan_grasp(
    engine: &mut dyn Stage,
    trial: &TrialScene,
    task: &TaskSpec,
    kin: &Kinematics,
    cfg: &Config,
    rng: &SeedRng,
) -> Result<(GraspPlan, Option<HeldObject>), GraspError> {
    let in_hand = set_initial_state(engine, trial)?;
    let start = record_start(engine, trial)?;
    let target = grasp_pose(engine, &trial.grasp)?;
    let state = part_state(engine, trial, &start)?;
    let path = ideal_tcp_path(&target, &task.motion, task.action, &state, steps_to_follow(task, cfg.policy.plan_step));
    // The camera's position, for the search's occlusion term.
    let eye = Point3::from(trial.desc.camera.pose_optical.translation.vector);
    let plan = search_configuration(kin, &path, &cfg.control, Some(&eye), &mut rng.fork("grasp-ik"))?;
    Ok((plan, in_hand))
}

/// What the closed loop starts from.
pub struct Grasped<'a> {
    /// The configured controller, holding the arm where the grasp phase placed it.
    pub ctl: Box<dyn Controller + 'a>,
    /// The part at the trial's start, the reference of every measure.
    pub start: PartStart,
    /// The fingers' opening (each, from the middle) at the end of the grasp phase: where they
    /// closed on what the hand holds.
    pub grip_m: f64,
}

/// Runs the grasp phase, writing the measure and the grasp phase's delta into `record`. Ends the
/// episode when it cannot grasp or when the grasp moved the task measure (`grasp_disturbed`).
pub fn grasp_phase<'a>(
    spec: &'a EpisodeSpec<'a>,
    kin: &'a Kinematics,
    engine: &mut dyn Stage,
    trial: &TrialScene,
    record: &mut EpisodeRecord,
) -> Result<Grasped<'a>, Ending> {
    let (cfg, task) = (spec.cfg, spec.task);
    let (plan, in_hand) = plan_grasp(engine, trial, task, kin, cfg, &SeedRng::new(spec.seed))?;
    // The reference for every measure is the trial's initial state (a putdown object already in
    // the air), before the grasp phase: what the grasp phase itself moves shows in the delta, and
    // the loop gets no credit for it.
    let start = record_start(engine, trial)?;
    let before = judge_state(engine, trial, &start, ReleaseState::default(), &task.success)?.measure;
    execute_grasp(engine, trial, &plan, in_hand.as_ref().map(|(b, p)| (b.as_str(), *p)), &cfg.control)?;
    let grip_m = engine.finger_opening()?;
    let verdict = judge_state(engine, trial, &start, ReleaseState::default(), &task.success)?;
    record.grasp_phase_delta = (verdict.measure - before).abs();
    record.measure = Some(verdict.measure);
    // The grasp phase must neither do nor undo the task; when it moved the measure, the
    // episode says nothing about the model.
    if let Some(message) = grasp_disturbance(&task.success, record.grasp_phase_delta) {
        return Err(Ending::fail(FailureLabel::GraspDisturbed, message));
    }
    let ctl = controller_for(&cfg.control, kin, plan.q, engine)?;
    Ok(Grasped { ctl, start, grip_m })
}

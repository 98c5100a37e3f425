//! The scripted grasp phase, standing in for the paper's manual arm positioning: choose an arm
//! configuration at the grasp pose (privileged state), place the arm there and close the fingers.
//! It must not do the task; the episode records how much the task measure moved during it.

use nalgebra::{Isometry3, Point3};

use super::controller::steps_for;
use super::kinematics::{Kinematics, KinematicsError};
use super::tracking::hold;
use crate::control::config::{ConfigSearch, ControlConfig};
use crate::scene::motion::{ideal_increments, PartState};
use crate::scene::{Grasp, Part, TrialScene};
use crate::sim::{Engine, SimError};
use crate::spec::seed::SeedRng;
use crate::spec::task::{Action, Criterion, Motion, TaskSpec};

/// How long the grasp phase runs, from placing the arm to the loop's start.
const GRASP_SETTLE_S: f64 = 0.6;
/// At most this many flow steps of ideal motion are checked for reachability.
const MAX_PATH_STEPS: usize = 60;

/// How many flow steps of ideal motion the arm must be able to follow: up to the success
/// threshold plus one policy step of overshoot for the unbounded motions (lifting, pushing,
/// opening towards a far limit); bounded motions (closing, sliding, lowering, folding) end by
/// themselves.
pub fn steps_to_goal(task: &TaskSpec, plan_step: usize) -> usize {
    let n = match (&task.success, &task.motion) {
        (Criterion::Lifted { min_m }, Motion::Lift { step_m }) | (Criterion::Pushed { min_m }, Motion::Push { step_m }) => {
            (min_m / step_m).ceil() as usize
        }
        (Criterion::RevoluteOpen { min_deg }, Motion::Rotate { step_deg }) => (min_deg / step_deg).ceil() as usize,
        _ => return MAX_PATH_STEPS,
    };
    (n + plan_step).min(MAX_PATH_STEPS)
}

#[derive(Debug, thiserror::Error)]
pub enum GraspError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error("no IK solution at the grasp pose from {seeds} seeds (best {pos_mm:.1} mm, {rot_deg:.1}°)")]
    Unreachable { seeds: u32, pos_mm: f64, rot_deg: f64 },
}

/// The chosen start configuration and what the search found.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspPlan {
    pub q: [f64; 7],
    /// Every waypoint of the ideal motion had an IK solution from this configuration.
    pub path_feasible: bool,
    /// Waypoints of the ideal TCP path that were checked.
    pub path_len: usize,
    /// The smallest joint-limit margin along the path (rad).
    pub margin: f64,
    /// The smallest clearance (m) along the path between the arm's skeleton and the camera's line
    /// of sight to the TCP (infinite when no camera was given).
    pub clearance: f64,
    pub seeds_tried: u32,
}

/// The TCP pose the grasp asks for, from the engine's current state of the grasped body.
pub fn grasp_pose(engine: &dyn Engine, grasp: &Grasp) -> Result<Isometry3<f64>, SimError> {
    let body = engine.body_pose(&grasp.body)?;
    Ok(if grasp.position_only {
        Isometry3::from_parts((body.translation.vector + grasp.tcp_in_body.translation.vector).into(), grasp.tcp_in_body.rotation)
    } else {
        body * grasp.tcp_in_body
    })
}

/// TCP poses along the ideal motion, starting at `start_tcp` (X_{k+1} = T_k · X_k), for at most
/// `steps` flow steps.
pub fn ideal_tcp_path(start_tcp: &Isometry3<f64>, motion: &Motion, action: Action, state: &PartState, steps: usize) -> Vec<Isometry3<f64>> {
    let mut path = vec![*start_tcp];
    let mut x = *start_tcp;
    for t in ideal_increments(motion, action, state, steps) {
        if t.translation.vector.norm() < 1e-6 && t.rotation.angle() < 1e-6 {
            break;
        }
        x = t * x;
        path.push(x);
    }
    path
}

/// The arm's skeleton for the occlusion score: shoulder, elbow, wrist and flange link origins,
/// then the TCP (robosuite's Panda frame names, the same in Pinocchio).
const SKELETON: [&str; 6] = ["robot0_link3", "robot0_link4", "robot0_link5", "robot0_link6", "robot0_link7", "gripper0_eef"];
/// The last part of the line of sight, next to the TCP, is always behind the hand; the score
/// looks at the rest of it (the hand itself is the same in every configuration).
const SIGHT_SKIP_M: f64 = 0.15;
/// Clearance beyond this is enough: about a link's radius (≈ 7 cm) plus the half-width of the
/// view cone onto the 10 cm query ball at that distance. Above it, the joint margin decides.
const CLEARANCE_ENOUGH_M: f64 = 0.15;
/// Joint margin (rad) traded against clearance (m) once both are scored: 0.5 rad ≈ 5 cm.
const MARGIN_WEIGHT: f64 = 0.1;
const MARGIN_CAP: f64 = 0.5;

fn point_segment_distance(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared().max(1e-12)).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// The camera's position and the Pinocchio ids of the `SKELETON` frames, for `sight_clearance`.
struct Sight<'a> {
    eye: &'a Point3<f64>,
    skeleton: Vec<usize>,
}

/// How far the arm's skeleton (without the hand) stays from the camera's line of sight to the
/// TCP, sampled along each link: the paper's camera stands behind the robot, and an elbow or a
/// forearm in that line hides the gripper's surroundings, which are the flow model's query points.
fn sight_clearance(kin: &Kinematics, q: &[f64; 7], sight: &Sight<'_>) -> Result<f64, KinematicsError> {
    let eye = sight.eye;
    let pts = kin.frame_positions(q, &sight.skeleton)?;
    let tcp = pts[pts.len() - 1];
    let dir = (eye - tcp).try_normalize(1e-9).unwrap_or_else(nalgebra::Vector3::z);
    let near = tcp + dir * SIGHT_SKIP_M;
    let mut best = f64::INFINITY;
    // The links up to the flange (link7); the hand below it is fixed relative to the TCP.
    for w in pts[..pts.len() - 1].windows(2) {
        for i in 0..=10 {
            let p = w[0] + (w[1] - w[0]) * (f64::from(i) / 10.0);
            best = best.min(point_segment_distance(&p, &near, eye));
        }
    }
    Ok(best)
}

/// Whether `ideal_path` should draw seeds beyond `control.grasp.seeds`: only while the best plan
/// so far is infeasible or lets the arm into the camera's line of sight to the gripper (with the
/// paper's camera behind the robot, a refrigerator door swinging towards it otherwise ends in
/// `no_query_points`). A search that found a clear view stops where it always did, so its
/// episodes do not change.
fn needs_more_seeds(best: Option<&GraspPlan>, scores_sight: bool, search: ConfigSearch) -> bool {
    match best {
        _ if search == ConfigSearch::Nearest => false,
        None => true,
        Some(b) => !b.path_feasible || (scores_sight && b.clearance < CLEARANCE_ENOUGH_M),
    }
}

/// The plan from the IK solution `q0` at `path[0]`: whether the rest of the path stays solvable
/// (each waypoint's IK seeded by the last, with `q0` as the posture), and the smallest joint
/// margin and sight clearance along it. `None` when it cannot score above `to_beat` (the best
/// feasible plan's score): margin and clearance only fall along the path, so neither does the
/// score of the part followed so far (`score_of`), and once that is no higher than `to_beat` the
/// rest of the path cannot make this plan the better one.
fn follow_path(
    kin: &Kinematics,
    path: &[Isometry3<f64>],
    q0: [f64; 7],
    cfg: &ControlConfig,
    sight: Option<&Sight<'_>>,
    to_beat: Option<f64>,
) -> Result<Option<GraspPlan>, GraspError> {
    let mut q = q0;
    let mut margin = kin.margin(&q);
    let mut clearance = match sight {
        Some(v) => sight_clearance(kin, &q, v)?,
        None => f64::INFINITY,
    };
    let mut feasible = true;
    for x in &path[1..] {
        if to_beat.is_some_and(|b| score_of(clearance, margin, sight.is_some()) <= b) {
            return Ok(None);
        }
        let s = kin.ik_with_posture(x, &q, &q0, &cfg.ik)?;
        if !s.converged {
            feasible = false;
            break;
        }
        q = s.q;
        margin = margin.min(kin.margin(&q));
        if let Some(v) = sight {
            clearance = clearance.min(sight_clearance(kin, &q, v)?);
        }
    }
    Ok(Some(GraspPlan {
        q: q0,
        path_feasible: feasible,
        path_len: path.len(),
        margin: if feasible { margin } else { f64::NEG_INFINITY },
        clearance,
        seeds_tried: 0,
    }))
}

/// How good a plan is: infeasible ones last, then `score_of` its clearance and margin.
fn score(plan: &GraspPlan, scores_sight: bool) -> f64 {
    if plan.path_feasible {
        score_of(plan.clearance, plan.margin, scores_sight)
    } else {
        f64::NEG_INFINITY
    }
}

/// With a camera, the clearance up to `CLEARANCE_ENOUGH_M` plus a small joint-margin term;
/// without one, the joint margin alone. It never rises when either falls.
fn score_of(clearance: f64, margin: f64, scores_sight: bool) -> f64 {
    if scores_sight {
        clearance.min(CLEARANCE_ENOUGH_M) + MARGIN_WEIGHT * margin.min(MARGIN_CAP)
    } else {
        margin
    }
}

/// Searches IK seeds for a configuration at `path[0]` from which the rest of the path stays
/// solvable, keeping the best one (`ideal_path`), or the first solution found from the home
/// configuration onwards (`nearest`). With a camera position `eye`, "best" scores the arm's
/// clearance from the line of sight to the TCP along the path (up to `CLEARANCE_ENOUGH_M`) plus a
/// small joint-margin term; without one, the joint margin alone. `control.grasp.seeds` seeds are
/// always tried, and more, up to `max_seeds`, while [`needs_more_seeds`].
///
/// A parallel gripper is symmetric under a half turn about its approach axis, so both grasp
/// orientations are tried: the wrist's last joint often has room for the motion in only one.
pub fn search_configuration(
    kin: &Kinematics,
    path: &[Isometry3<f64>],
    cfg: &ControlConfig,
    eye: Option<&Point3<f64>>,
    rng: &mut SeedRng,
) -> Result<GraspPlan, GraspError> {
    let half_turn = Isometry3::rotation(nalgebra::Vector3::z() * std::f64::consts::PI);
    let flipped: Vec<Isometry3<f64>> = path.iter().map(|x| x * half_turn).collect();
    let sight = match eye {
        Some(eye) => Some(Sight { eye, skeleton: kin.frame_ids(&SKELETON)? }),
        None => None,
    };
    let mut best: Option<(f64, GraspPlan)> = None;
    let mut closest = (f64::INFINITY, f64::INFINITY);
    let seeds = cfg.grasp.seeds.max(1);
    let max_seeds = cfg.grasp.max_seeds.max(seeds);
    let mut tried = 0;
    for k in 0..2 * max_seeds {
        if k >= 2 * seeds && k % 2 == 0 && !needs_more_seeds(best.as_ref().map(|(_, b)| b), eye.is_some(), cfg.grasp.config_search) {
            break;
        }
        tried = k / 2 + 1;
        let path = if k % 2 == 0 { path } else { &flipped[..] };
        let seed = if k < 2 { kin.home } else { kin.random_q(rng) };
        let sol = kin.ik(&path[0], &seed, &cfg.ik)?;
        if !sol.converged {
            if sol.pos_err_m < closest.0 {
                closest = (sol.pos_err_m, sol.rot_err_deg);
            }
            continue;
        }
        // `nearest` takes the first plan it makes, so there is nothing to beat.
        let to_beat = match &best {
            Some((s, b)) if b.path_feasible && cfg.grasp.config_search == ConfigSearch::IdealPath => Some(*s),
            _ => None,
        };
        let Some(mut plan) = follow_path(kin, path, sol.q, cfg, sight.as_ref(), to_beat)? else {
            continue;
        };
        plan.seeds_tried = k / 2 + 1;
        if cfg.grasp.config_search == ConfigSearch::Nearest && (plan.path_feasible || k % 2 == 1) {
            return Ok(plan);
        }
        let score = score(&plan, eye.is_some());
        let better = match &best {
            None => true,
            Some((bs, b)) => (plan.path_feasible && !b.path_feasible) || (plan.path_feasible == b.path_feasible && score > *bs),
        };
        if better {
            best = Some((score, plan));
        }
    }
    match best {
        Some((_, mut b)) => {
            b.seeds_tried = tried;
            Ok(b)
        }
        None => Err(GraspError::Unreachable { seeds: tried, pos_mm: closest.0 * 1000.0, rot_deg: closest.1 }),
    }
}

/// What the grasp phase holds while the fingers close, so that closing them neither does nor
/// undoes the task: as a person hands an object over, or steadies a door, until the grip is made.
enum Hold<'a> {
    /// An in-hand object's weight is carried; contacts still move it, so it centres between the
    /// pads. Without this the held car fell free until the grip caught it, 1.0–1.4 cm on SAPIEN.
    Weight(&'a str),
    /// An object on the table stays where it is (re-placed, at rest, after every step).
    Pose(&'a str, Isometry3<f64>),
    /// A part's joint stays at its coordinate, so fingers hitting the handle cannot swing it.
    Joint(&'a str, f64),
    /// The cloth: the assisted grasp attaches it where it lies.
    Nothing,
}

/// How long the fingers get to close on the held object and reach their force.
const CLOSE_S: f64 = 0.3;
/// How long everything then settles with the object let go, before the loop starts.
const SETTLE_S: f64 = GRASP_SETTLE_S - CLOSE_S;

/// Places the arm at `plan.q`, sets the fingers as the grasp asks, holds the task object while
/// they close (`Hold`), then lets it go and lets everything settle with the arm holding still.
/// `in_hand` objects are put between the fingers first (putdown starts with the object held).
pub fn execute_grasp(
    engine: &mut dyn Engine,
    trial: &TrialScene,
    plan: &GraspPlan,
    in_hand_object: Option<(&str, Isometry3<f64>)>,
    cfg: &ControlConfig,
) -> Result<(), SimError> {
    engine.set_arm(&plan.q)?;
    if let Some((body, pose)) = in_hand_object {
        engine.set_free_pose(body, &pose)?;
    }
    engine.set_fingers(Some(trial.grasp.start_opening_m), trial.grasp.fingers)?;
    if !trial.grasp.attach.is_empty() {
        engine.set_attached(&trial.grasp.attach, true)?;
    }
    let held = match (&trial.part, in_hand_object) {
        (Part::Free { .. }, Some((body, _))) => Hold::Weight(body),
        (Part::Free { body, .. }, None) => Hold::Pose(body, engine.body_pose(body)?),
        (Part::Revolute { joint, .. } | Part::Prismatic { joint, .. }, _) => Hold::Joint(joint, engine.joint_q(joint)?),
        (Part::Cloth { .. }, _) => Hold::Nothing,
    };
    if let Hold::Weight(body) = held {
        engine.set_weightless(body, true)?;
    }
    let dt = engine.physics_dt();
    for _ in 0..steps_for(engine, CLOSE_S) {
        hold(engine, &plan.q, dt, cfg)?;
        match held {
            Hold::Pose(body, pose) => engine.set_free_pose(body, &pose)?,
            Hold::Joint(joint, q) => engine.set_joint(joint, q)?,
            Hold::Weight(_) | Hold::Nothing => {}
        }
    }
    if let Hold::Weight(body) = held {
        engine.set_weightless(body, false)?;
    }
    hold(engine, &plan.q, SETTLE_S, cfg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(feasible: bool, clearance: f64) -> GraspPlan {
        GraspPlan { q: [0.0; 7], path_feasible: feasible, path_len: 3, margin: 0.3, clearance, seeds_tried: 16 }
    }

    #[test]
    fn more_seeds_only_while_the_view_is_blocked_or_nothing_is_feasible() {
        use ConfigSearch::*;
        assert!(needs_more_seeds(None, true, IdealPath));
        assert!(needs_more_seeds(Some(&plan(false, 1.0)), true, IdealPath));
        assert!(needs_more_seeds(Some(&plan(true, CLEARANCE_ENOUGH_M / 2.0)), true, IdealPath));
        assert!(!needs_more_seeds(Some(&plan(true, CLEARANCE_ENOUGH_M)), true, IdealPath));
        // Without a camera there is no line of sight to keep clear.
        assert!(!needs_more_seeds(Some(&plan(true, 0.0)), false, IdealPath));
        assert!(!needs_more_seeds(None, true, Nearest));
    }

    /// The score that `follow_path` bounds with the part of the path followed so far.
    #[test]
    fn the_score_never_rises_as_clearance_or_margin_falls() {
        let values = [0.0, 0.01, 0.05, CLEARANCE_ENOUGH_M, 0.3, MARGIN_CAP, 1.0, f64::INFINITY];
        for sight in [true, false] {
            for (&c, &m) in values.iter().zip(values.iter().rev()) {
                for (&c2, &m2) in values.iter().filter(|&&x| x <= c).zip(values.iter().filter(|&&x| x <= m)) {
                    assert!(score_of(c2, m2, sight) <= score_of(c, m, sight), "{c2} {m2} against {c} {m}");
                }
            }
        }
    }

    /// `follow_path` gives a plan up only when following all of it would not score above
    /// `to_beat`, and a plan it makes is the one the whole follow makes.
    #[test]
    fn a_path_is_given_up_only_when_it_cannot_beat_the_best() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let cfg = crate::config::load_config(&root.join("flowbench.yaml"), None, &[]).unwrap().0.control;
        let kin = Kinematics::from_mjcf(crate::sim::robot_mjcf().unwrap()).unwrap();
        let eye = Point3::new(-0.265, 0.26, 1.095);
        let sight = Sight { eye: &eye, skeleton: kin.frame_ids(&SKELETON).unwrap() };
        let start = kin.fk(&kin.home).unwrap();
        let path: Vec<_> = (0..12).map(|k| Isometry3::translation(0.0, 0.02 * k as f64, 0.01 * k as f64) * start).collect();
        let mut rng = SeedRng::new(5);
        let (mut made, mut given_up) = (0, 0);
        for _ in 0..12 {
            let sol = kin.ik(&path[0], &kin.random_q(&mut rng), &cfg.ik).unwrap();
            if !sol.converged {
                continue;
            }
            let whole = follow_path(&kin, &path, sol.q, &cfg, Some(&sight), None).unwrap().expect("nothing to beat");
            let s = score(&whole, true);
            for to_beat in [s - 1e-3, s, s + 1e-3, 0.5 * s] {
                match follow_path(&kin, &path, sol.q, &cfg, Some(&sight), Some(to_beat)).unwrap() {
                    Some(plan) => {
                        assert_eq!(plan, whole);
                        made += 1;
                    }
                    None => {
                        assert!(s <= to_beat, "gave up a plan scoring {s} against {to_beat}");
                        given_up += 1;
                    }
                }
            }
        }
        assert!(made > 0 && given_up > 0, "{made} plans made, {given_up} given up");
    }
}

//! The search for the arm's start configuration at the grasp pose, and the score that ranks the
//! configurations it finds.

use nalgebra::{Isometry3, Point3};

use super::sight::{sight_clearance, Sight, SKELETON};
use super::GraspError;
use crate::control::config::{ConfigSearch, ControlConfig};
use crate::control::kinematics::Kinematics;
use crate::spec::seed::SeedRng;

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

/// Clearance beyond this is enough: about a link's radius (≈ 7 cm) plus the half-width of the
/// view cone onto the 10 cm query ball at that distance. Above it, the joint margin decides.
const CLEARANCE_ENOUGH_M: f64 = 0.15;
/// Joint margin (rad) traded against clearance (m) once both are scored: 0.5 rad ≈ 5 cm.
const MARGIN_WEIGHT: f64 = 0.1;
const MARGIN_CAP: f64 = 0.5;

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

//! A clip's labels: the scene's points sorted into the schema's classes, the candidate query
//! points drawn from them by the export's rule, and the oracle's flow for those points.

use std::collections::HashSet;

use nalgebra::Point3;

use super::{f32s, matrix_f64, Built, CandidateRule, ClipError, Embodiment, SceneRequest};
use crate::dataset::schema::{Clip, PointClass};
use crate::flow::{FlowInput, FlowPredictor, Oracle, Privileged};
use crate::observe::Cloud;
use crate::scene::hand_proxy::HAND_PROXY_BODY;
use crate::scene::motion::ideal_increments;
use crate::scene::TrialScene;
use crate::sim::measure::{part_state, PartStart};
use crate::sim::{labels_of, Inspect};
use crate::spec::seed::SeedRng;

/// The scene's labels, the candidates and their flow by the oracle's rule (the fields of the clip
/// that `make_view` does not fill).
pub(super) fn label(
    req: &SceneRequest<'_>,
    engine: &dyn Inspect,
    built: &Built<'_>,
    start: &PartStart,
    cloud: &Cloud,
    tcp_camera: &Point3<f64>,
    root: &SeedRng,
) -> Result<Clip, ClipError> {
    let trial = built.trial;
    let scene_label: Vec<u8> = cloud.labels.iter().map(|&l| built.classes.of_label(l).code()).collect();
    let pool = match req.candidate_rule {
        CandidateRule::Object => object_points(&scene_label),
        CandidateRule::NearGripper => points_near(cloud, &scene_label, tcp_camera, req.cfg.observe.query.radius_m),
    };
    let chosen = seeded_subset(pool, req.candidates, &mut root.fork("candidates"));
    if chosen.is_empty() {
        return Err(ClipError::NoCandidates(req.candidate_rule));
    }
    let state = part_state(engine, trial, start)?;
    let increments = ideal_increments(&req.task.motion, req.task.action, &state, req.cfg.flow.horizon);
    let query: Vec<Point3<f64>> = chosen.iter().map(|&i| cloud.points[i]).collect();
    let on_part: Vec<bool> = chosen.iter().map(|&i| scene_label[i] == PointClass::ActiveMoving.code()).collect();
    let camera = trial.desc.camera.pose_optical;
    let privileged = Privileged { increments_world: increments.clone(), camera_pose: camera, on_part };
    let input = FlowInput {
        scene: cloud,
        query: &query,
        instruction: &req.task.instruction,
        horizon: req.cfg.flow.horizon,
        seed: 0,
        privileged: Some(&privileged),
        camera: None,
    };
    let flow = Oracle::new().predict(&input)?.remove(0);
    Ok(Clip {
        query_label: chosen.iter().map(|&i| scene_label[i]).collect(),
        scene_label,
        query: query.iter().map(f32s).collect(),
        flow: flow.tracks.iter().map(|t| t.iter().map(f32s).collect()).collect(),
        increments: increments.iter().map(matrix_f64).collect(),
        ..Clip::default()
    })
}

/// The engine's segmentation labels sorted into the schema's classes.
pub(super) struct Classes {
    moving: HashSet<i32>,
    object: HashSet<i32>,
    others: HashSet<i32>,
    embodiment: HashSet<i32>,
}

impl Classes {
    pub(super) fn of(engine: &dyn Inspect, trial: &TrialScene, embodiment: Embodiment) -> Self {
        let other_names: Vec<String> = trial
            .desc
            .bodies
            .iter()
            .filter(|b| b.name != "table" && b.name != HAND_PROXY_BODY && !trial.object_bodies.contains(&b.name))
            .flat_map(|b| b.names())
            .filter(|n| !trial.object_bodies.contains(n))
            .collect();
        let embodiment = match embodiment {
            Embodiment::Hand => labels_of(engine, &[HAND_PROXY_BODY.to_string()]),
            Embodiment::Robot | Embodiment::RobotMasked => engine.robot_labels().into_iter().collect(),
            Embodiment::None => HashSet::new(),
        };
        Classes {
            moving: labels_of(engine, &trial.moving_bodies),
            object: labels_of(engine, &trial.object_bodies),
            others: labels_of(engine, &other_names),
            embodiment,
        }
    }

    pub(super) fn of_label(&self, label: i32) -> PointClass {
        if self.embodiment.contains(&label) {
            PointClass::Embodiment
        } else if self.moving.contains(&label) {
            PointClass::ActiveMoving
        } else if self.object.contains(&label) {
            PointClass::ActiveStatic
        } else if self.others.contains(&label) {
            PointClass::OtherObject
        } else {
            PointClass::Background
        }
    }
}

/// The points of the active object (moving and static parts), in cloud order.
fn object_points(scene_label: &[u8]) -> Vec<usize> {
    let active = [PointClass::ActiveMoving.code(), PointClass::ActiveStatic.code()];
    (0..scene_label.len()).filter(|&i| active.contains(&scene_label[i])).collect()
}

/// The points within `radius_m` of `tcp` (camera frame), the embodiment's excluded, in cloud
/// order: the closed loop's query ball.
fn points_near(cloud: &Cloud, scene_label: &[u8], tcp: &Point3<f64>, radius_m: f64) -> Vec<usize> {
    let embodiment = PointClass::Embodiment.code();
    (0..scene_label.len()).filter(|&i| scene_label[i] != embodiment && (cloud.points[i] - tcp).norm() <= radius_m).collect()
}

/// Up to `cap` of `pool`, a seeded subset when there are more, in cloud order.
fn seeded_subset(pool: Vec<usize>, cap: usize, rng: &mut SeedRng) -> Vec<usize> {
    if pool.len() <= cap {
        return pool;
    }
    let mut chosen: Vec<usize> = rng.distinct(pool.len(), cap).into_iter().map(|k| pool[k]).collect();
    chosen.sort_unstable();
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidates_are_a_seeded_subset_of_the_active_points_only() {
        let labels: Vec<u8> = (0..100).map(|i| PointClass::ALL[i % 5].code()).collect();
        let a = seeded_subset(object_points(&labels), 10, &mut SeedRng::new(3));
        assert_eq!(a, seeded_subset(object_points(&labels), 10, &mut SeedRng::new(3)));
        assert_eq!(a.len(), 10);
        assert!(a.iter().all(|&i| labels[i] == 1 || labels[i] == 2));
        assert!(a.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(seeded_subset(object_points(&labels), 1000, &mut SeedRng::new(3)).len(), 40);
    }

    #[test]
    fn near_gripper_candidates_are_the_query_ball_of_any_class_but_the_embodiment() {
        // Points 1 cm apart along x from the TCP, every class in turn.
        let points: Vec<Point3<f64>> = (0..30).map(|i| Point3::new(0.01 * i as f64, 0.0, 1.0)).collect();
        let cloud = Cloud { colors: vec![[0.0; 3]; points.len()], labels: vec![0; points.len()], points };
        let labels: Vec<u8> = (0..30).map(|i| PointClass::ALL[i % 5].code()).collect();
        let near = points_near(&cloud, &labels, &Point3::new(0.0, 0.0, 1.0), 0.105);
        let want: Vec<usize> = (0..=10).filter(|&i| labels[i] != PointClass::Embodiment.code()).collect();
        assert_eq!(near, want);
        assert!(near.iter().any(|&i| labels[i] == PointClass::Background.code()), "the table's points are candidates too");
    }
}

//! One exported clip: a trial's scene (randomised as in evaluation, from the export's own seed),
//! the task's part posed at a seeded progress along its ideal motion, an embodiment holding the
//! grasp point, one scan through the evaluation's observe code, and the oracle's flow for the
//! candidate query points on the active object. Posing is kinematic (no physics step): this is
//! data generation, the one place where the harness may put the part where it likes.

use std::collections::HashSet;

use nalgebra::{Isometry3, Point3};

use super::schema::{Clip, PointClass};
use crate::config::Config;
use crate::control::kinematics::Kinematics;
use crate::flow::{FlowError, FlowInput, FlowPredictor, Oracle, Privileged};
use crate::grasp::{grasp_pose, search_configuration, GraspError};
use crate::observe::scan::{scan, ScanError, ScanOptions};
use crate::observe::{Cloud, Intrinsics};
use crate::scene::hand_proxy::{hand_proxy, HAND_PROXY_BODY};
use crate::scene::motion::{advance, ideal_increments, joint_goal, PartState};
use crate::scene::{build_trial, Part, TrialScene};
use crate::sim::initial::set_initial_state;
use crate::sim::measure::{part_state, record_start, PartStart};
use crate::sim::{self, labels_of, Engine, SimError};
use crate::spec::seed::SeedRng;
use crate::spec::task::{Criterion, Motion, ObjectSpec, SceneSpec, TaskSpec};

/// Clips are drawn from the start up to this fraction past the goal (`Clip::progress`).
pub const MAX_PROGRESS: f64 = 1.1;

/// The arm folded back and to the side when it is not the embodiment: its wrist and hand out of
/// the camera's view, its lower links still in part of it (cut out of the cloud with the robot).
const PARKED_Q: [f64; 7] = [-2.6, -0.3, 0.0, -2.4, 0.0, 2.0, 0.8];

/// What holds the grasp point in an exported clip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Embodiment {
    /// A hand proxy of its own shape (`scene::hand_proxy`), not the Panda.
    Hand,
    /// The Panda, placed by IK at the grasp pose; its points stay in the cloud, labelled, for a
    /// trainer's hand-mask augmentation.
    Robot,
    /// The Panda, placed by IK at the grasp pose and cut out of the cloud by the robot mask, as
    /// the closed loop observes it.
    RobotMasked,
    /// Nothing: the grasp point is left empty.
    None,
}

impl Embodiment {
    /// The Panda holds the grasp point (so the export needs its kinematics).
    pub fn is_robot(self) -> bool {
        matches!(self, Embodiment::Robot | Embodiment::RobotMasked)
    }
}

/// Which scene points are a clip's candidate query points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum CandidateRule {
    /// The active object's points, its moving and its static parts.
    #[default]
    Object,
    /// Every scene point within the closed loop's query radius (`observe.query.radius_m`) of the
    /// grasp TCP, whatever it belongs to (the embodiment excluded): the closed loop's queries, the
    /// table's and the distractors' points labelled with the oracle's zero flow.
    NearGripper,
}

#[derive(Debug, thiserror::Error)]
pub enum ClipError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Scan(#[from] ScanError),
    #[error("the robot cannot reach the grasp pose: {0}")]
    Grasp(#[from] GraspError),
    #[error("the oracle: {0}")]
    Oracle(#[from] FlowError),
    #[error("no candidate query point in view (candidates from {0:?})")]
    NoCandidates(CandidateRule),
    #[error("the robot embodiment needs the robot's kinematics")]
    NoKinematics,
}

/// The clips of one scene to make: `views` states of the same randomised trial.
pub struct SceneRequest<'a> {
    pub cfg: &'a Config,
    pub task: &'a TaskSpec,
    pub object: &'a ObjectSpec,
    pub scene: &'a SceneSpec,
    /// The scene's seed (`spec::seed::export_seed`); each view draws from a fork of it.
    pub seed: u64,
    pub views: u32,
    pub embodiment: Embodiment,
    /// At most this many candidate query points.
    pub candidates: usize,
    pub candidate_rule: CandidateRule,
}

/// Wall time per stage, summed over clips.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClipTimes {
    /// Building and compiling the scene (once per scene).
    pub scene_s: f64,
    /// Posing the part and placing the embodiment.
    pub pose_s: f64,
    /// Rendering and the cloud.
    pub scan_s: f64,
    /// Candidates and their flow.
    pub label_s: f64,
}

impl ClipTimes {
    pub fn add(&mut self, o: &ClipTimes) {
        self.scene_s += o.scene_s;
        self.pose_s += o.pose_s;
        self.scan_s += o.scan_s;
        self.label_s += o.label_s;
    }

    /// Milliseconds per clip by stage, named as `flowbench export` prints them, for `clips` clips.
    pub fn ms_per_clip(&self, clips: usize) -> [(&'static str, f64); 4] {
        let ms = |s: f64| 1e3 * s / clips.max(1) as f64;
        [("scene", ms(self.scene_s)), ("pose", ms(self.pose_s)), ("scan", ms(self.scan_s)), ("labels", ms(self.label_s))]
    }
}

fn timed<R>(acc: &mut f64, f: impl FnOnce() -> R) -> R {
    let t = std::time::Instant::now();
    let r = f();
    *acc += t.elapsed().as_secs_f64();
    r
}

/// A built scene's facts that every view reads.
struct Built<'a> {
    trial: &'a TrialScene,
    rest: &'a Rest,
    classes: &'a Classes,
}

/// What a scene starts from, to put every view back before posing it: the trial's scene as
/// built, before its initial state.
struct Rest {
    free_pose: Option<(String, Isometry3<f64>)>,
    cloth: Option<(String, Vec<Point3<f64>>)>,
}

impl Rest {
    fn read(engine: &dyn Engine, trial: &TrialScene) -> Result<Self, SimError> {
        let free_pose = match &trial.part {
            Part::Free { body, .. } => Some((body.clone(), engine.body_pose(body)?)),
            _ => None,
        };
        let cloth = match &trial.desc.cloth {
            Some(c) => {
                let vs = (0..c.count * c.count).map(|v| engine.body_pose(&c.vertex_body(v)).map(|p| Point3::from(p.translation.vector)));
                Some((c.name.clone(), vs.collect::<Result<Vec<_>, _>>()?))
            }
            None => None,
        };
        Ok(Rest { free_pose, cloth })
    }

    /// The scene back as built, then in the trial's initial state.
    fn restore(&self, engine: &mut dyn Engine, trial: &TrialScene) -> Result<(), SimError> {
        if let Some((body, pose)) = &self.free_pose {
            engine.set_free_pose(body, pose)?;
        }
        if let Some((name, vs)) = &self.cloth {
            engine.set_cloth_vertices(name, vs)?;
        }
        set_initial_state(engine, trial).map(|_| ())
    }
}

/// Makes the views of `req`'s scene, built and compiled once (`kin` places the robot
/// embodiment, which needs it). A view that cannot be made is its error; `Err` when the scene
/// cannot be built.
pub fn make_scene_clips(
    req: &SceneRequest<'_>,
    kin: Option<&Kinematics>,
    times: &mut ClipTimes,
) -> Result<Vec<Result<Clip, ClipError>>, ClipError> {
    let mut trial = build_trial(req.task, req.object, req.scene, &req.cfg.camera, req.seed);
    if req.embodiment == Embodiment::Hand {
        trial.desc.bodies.push(hand_proxy(&Isometry3::translation(0.0, 0.0, -2.0), trial.grasp.start_opening_m));
    }
    let opened = timed(&mut times.scene_s, || -> Result<_, SimError> {
        let engine = sim::open(req.cfg.run.backend, &trial.desc, &req.cfg.sim)?;
        let rest = Rest::read(engine.as_ref(), &trial)?;
        Ok((engine, rest))
    });
    let (mut engine, rest) = opened?;
    // The labels' classes are the scene's, the same for every view.
    let classes = Classes::of(engine.as_ref(), &trial, req.embodiment);
    let built = Built { trial: &trial, rest: &rest, classes: &classes };
    Ok((0..req.views).map(|view| make_view(req, kin, engine.as_mut(), &built, view, times)).collect())
}

/// One view of a built scene: the part at the view's progress, the embodiment, the scan, the labels.
fn make_view(
    req: &SceneRequest<'_>,
    kin: Option<&Kinematics>,
    engine: &mut dyn Engine,
    built: &Built<'_>,
    view: u32,
    times: &mut ClipTimes,
) -> Result<Clip, ClipError> {
    let (trial, rest) = (built.trial, built.rest);
    let root = SeedRng::new(req.seed).fork(&format!("view{view}"));
    let progress = root.fork("progress").range(0.0, MAX_PROGRESS);
    let (start, tcp) = timed(&mut times.pose_s, || -> Result<_, ClipError> {
        rest.restore(engine, trial)?;
        let start = record_start(engine, trial)?;
        pose_part(engine, trial, req.task, &start, progress)?;
        let tcp = grasp_pose(engine, &trial.grasp)?;
        place_embodiment(engine, kin, req, trial, &tcp, &root)?;
        Ok((start, tcp))
    })?;
    let camera = trial.desc.camera.pose_optical;
    let opts = ScanOptions {
        observe: &req.cfg.observe,
        fovy_deg: req.cfg.camera.fovy_deg,
        camera: &camera,
        rgb: true,
        remove_robot: req.embodiment != Embodiment::Robot,
        whole_image: false,
    };
    let scanned = timed(&mut times.scan_s, || scan(engine, &opts, &mut root.fork("scan")))?;
    let (cloud, k) = (scanned.cloud, scanned.intrinsics);
    let tcp_camera = camera.inverse_transform_point(&Point3::from(tcp.translation.vector));
    let labelled = timed(&mut times.label_s, || label(req, engine, built, &start, &cloud, &tcp_camera, &root))?;
    Ok(Clip {
        task: req.task.id.to_string(),
        instruction: req.task.instruction.clone(),
        seed: req.seed,
        view,
        progress: progress as f32,
        scene: scene_rows(&cloud),
        camera_k: intrinsics_matrix(&k),
        camera_pose: matrix_f32(&camera),
        grasp_point: f32s(&tcp_camera),
        ..labelled
    })
}

/// The scene's labels, the candidates and their flow by the oracle's rule (the fields of the clip
/// that `make_view` does not fill).
fn label(
    req: &SceneRequest<'_>,
    engine: &dyn Engine,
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
        view: None,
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

/// How many flow steps of ideal motion lie between the part's start and the task's goal: the
/// success distance for lifting and pushing, the joint's far limit for opening and closing, the
/// table for lowering, the far edge for folding.
fn steps_to_goal(task: &TaskSpec, state: &PartState) -> f64 {
    let success_m = match task.success {
        Criterion::Lifted { min_m } | Criterion::Pushed { min_m } => min_m,
        _ => 0.0,
    };
    match (&task.motion, state) {
        (Motion::Rotate { step_deg }, PartState::Joint { q, range, .. }) => {
            (joint_goal(task.action, range) - q).abs() / step_deg.to_radians()
        }
        (Motion::Slide { step_m }, PartState::Joint { q, range, .. }) => (joint_goal(task.action, range) - q).abs() / step_m,
        (Motion::Lift { step_m } | Motion::Push { step_m }, _) => success_m / step_m,
        (Motion::Lower { step_m }, PartState::Free { bottom_z, .. }) => bottom_z.max(0.0) / step_m,
        (Motion::Fold { step_deg }, _) => 180.0 / step_deg,
        _ => 0.0,
    }
}

/// Carries the part `progress` of the way to the goal along its ideal motion.
fn pose_part(engine: &mut dyn Engine, trial: &TrialScene, task: &TaskSpec, start: &PartStart, progress: f64) -> Result<(), SimError> {
    let state = part_state(engine, trial, start)?;
    let steps = progress * steps_to_goal(task, &state);
    let (moved, after) = advance(&task.motion, task.action, &state, steps);
    match (&trial.part, after) {
        (Part::Revolute { joint, .. } | Part::Prismatic { joint, .. }, PartState::Joint { q, .. }) => engine.set_joint(joint, q),
        (Part::Free { body, .. }, _) => {
            let pose = moved * engine.body_pose(body)?;
            engine.set_free_pose(body, &pose)
        }
        (Part::Cloth { .. }, PartState::Cloth { near_start, far_start, .. }) => {
            let angle = (steps * fold_step_rad(&task.motion)).min(std::f64::consts::PI);
            fold_cloth(engine, trial, &near_start, &far_start, angle)
        }
        _ => Ok(()),
    }
}

fn fold_step_rad(motion: &Motion) -> f64 {
    match motion {
        Motion::Fold { step_deg } => step_deg.to_radians(),
        _ => 0.0,
    }
}

/// The cloth folded like a page turned by `angle` over the fold line (midway between the near
/// and far edges): each near-half vertex swings on a circle about the line, so the grasped edge's
/// middle runs along the ideal fold arc. A few millimetres of lift at the end keep the two halves
/// apart.
fn fold_cloth(engine: &mut dyn Engine, trial: &TrialScene, near: &Point3<f64>, far: &Point3<f64>, angle: f64) -> Result<(), SimError> {
    let cloth = trial.desc.cloth.as_ref().ok_or_else(|| SimError::UnknownName { kind: "cloth", name: "(none)".into() })?;
    let mut u = far - near;
    u.z = 0.0;
    let u = u.normalize();
    let center = Point3::new((near.x + far.x) / 2.0, (near.y + far.y) / 2.0, near.z);
    let lift = 0.004 * (1.0 - angle.cos()) / 2.0;
    let mut positions = Vec::new();
    for v in 0..cloth.count * cloth.count {
        let p = Point3::from(engine.body_pose(&cloth.vertex_body(v))?.translation.vector);
        let s = (p - center).dot(&u);
        positions.push(if s < 0.0 {
            let r = -s;
            p + u * (r - r * angle.cos()) + nalgebra::Vector3::z() * (r * angle.sin() + lift)
        } else {
            p
        });
    }
    engine.set_cloth_vertices(&cloth.name, &positions)
}

/// Puts the embodiment at the grasp TCP: the hand proxy, the Panda by IK, or nothing (the arm
/// parked out of view unless it is the embodiment).
fn place_embodiment(
    engine: &mut dyn Engine,
    kin: Option<&Kinematics>,
    req: &SceneRequest<'_>,
    trial: &TrialScene,
    tcp: &Isometry3<f64>,
    root: &SeedRng,
) -> Result<(), ClipError> {
    if !req.embodiment.is_robot() {
        engine.set_arm(&PARKED_Q)?;
    }
    match req.embodiment {
        Embodiment::Hand => engine.place_kinematic(HAND_PROXY_BODY, tcp)?,
        Embodiment::Robot | Embodiment::RobotMasked => {
            let kin = kin.ok_or(ClipError::NoKinematics)?;
            let eye = Point3::from(trial.desc.camera.pose_optical.translation.vector);
            let plan = search_configuration(kin, std::slice::from_ref(tcp), &req.cfg.control, Some(&eye), &mut root.fork("embodiment-ik"))?;
            engine.set_arm(&plan.q)?;
            engine.set_fingers(Some(trial.grasp.start_opening_m), trial.grasp.fingers)?;
        }
        Embodiment::None => {}
    }
    Ok(())
}

/// The engine's segmentation labels sorted into the schema's classes.
struct Classes {
    moving: HashSet<i32>,
    object: HashSet<i32>,
    others: HashSet<i32>,
    embodiment: HashSet<i32>,
}

impl Classes {
    fn of(engine: &dyn Engine, trial: &TrialScene, embodiment: Embodiment) -> Self {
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

    fn of_label(&self, label: i32) -> PointClass {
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

fn f32s(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn scene_rows(cloud: &Cloud) -> Vec<[f32; 6]> {
    cloud.points.iter().zip(&cloud.colors).map(|(p, c)| [p.x as f32, p.y as f32, p.z as f32, c[0], c[1], c[2]]).collect()
}

fn intrinsics_matrix(k: &Intrinsics) -> [[f32; 3]; 3] {
    [[k.fx as f32, 0.0, k.cx as f32], [0.0, k.fy as f32, k.cy as f32], [0.0, 0.0, 1.0]]
}

fn matrix_f64(t: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = t.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn matrix_f32(t: &Isometry3<f64>) -> [[f32; 4]; 4] {
    matrix_f64(t).map(|row| row.map(|x| x as f32))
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

//! One exported clip: a trial's scene (randomised as in evaluation, from the export's own seed),
//! the task's part posed at a seeded progress along its ideal motion, an embodiment holding the
//! grasp point, one scan through the evaluation's observe code, and the oracle's flow for the
//! candidate query points on the active object. Posing is kinematic (no physics step): this is
//! data generation, the one place where the harness may put the part where it likes. This file
//! builds a scene and makes its views; a view's posing is `pose.rs`, its labels `labels.rs`.

use nalgebra::{Isometry3, Point3};

use super::schema::Clip;
use crate::config::Config;
use crate::control::kinematics::Kinematics;
use crate::flow::FlowError;
use crate::grasp::{grasp_pose, GraspError};
use crate::observe::scan::{scan, ScanError, ScanOptions};
use crate::observe::{Cloud, Intrinsics};
use crate::scene::hand_proxy::hand_proxy;
use crate::scene::{build_trial, Part, TrialScene};
use crate::sim::initial::set_initial_state;
use crate::sim::measure::record_start;
use crate::sim::{self, Inspect, Posing, SimError};
use crate::spec::seed::SeedRng;
use crate::spec::task::{ObjectSpec, SceneSpec, TaskSpec};

mod labels;
mod pose;
use labels::{label, Classes};
use pose::{place_embodiment, pose_part};

/// Clips are drawn from the start up to this fraction past the goal (`Clip::progress`).
pub const MAX_PROGRESS: f64 = 1.1;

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
    fn read(engine: &dyn Inspect, trial: &TrialScene) -> Result<Self, SimError> {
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
    fn restore(&self, engine: &mut dyn Posing, trial: &TrialScene) -> Result<(), SimError> {
        if let Some((body, pose)) = &self.free_pose {
            engine.set_free_pose(body, pose)?;
        }
        if let Some((name, vs)) = &self.cloth {
            engine.set_cloth_vertices(name, vs)?;
        }
        set_initial_state(engine, trial).map(|_| ())
    }
}

/// `req`'s scene as its clips build it: the trial's, with the hand's proxy for a hand embodiment.
pub fn scene_trial(req: &SceneRequest<'_>) -> TrialScene {
    let mut trial = build_trial(req.task, req.object, req.scene, &req.cfg.camera, req.seed);
    if req.embodiment == Embodiment::Hand {
        trial.desc.bodies.push(hand_proxy(&Isometry3::translation(0.0, 0.0, -2.0), trial.grasp.start_opening_m));
    }
    trial
}

/// Makes the views of `req`'s scene, built and compiled once (`kin` places the robot
/// embodiment, which needs it). A view that cannot be made is its error; `Err` when the scene
/// cannot be built.
pub fn make_scene_clips(
    req: &SceneRequest<'_>,
    kin: Option<&Kinematics>,
    times: &mut ClipTimes,
) -> Result<Vec<Result<Clip, ClipError>>, ClipError> {
    let trial = scene_trial(req);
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
    engine: &mut dyn Posing,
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

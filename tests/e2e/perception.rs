//! The perception knobs (`observe.depth_noise_m`, `observe.robot_mask`, `observe.remove_robot`,
//! `observe.query.mode`) on a real scene with the hand at the object: at their defaults the
//! observation is the one with every knob spelled out at zero; each knob moves it the way its
//! camera or segmenter error would; the oracle still runs at a heavy setting and reruns bit for
//! bit.

use std::collections::HashSet;

use flowbench::config::{load_config, Config};
use flowbench::episode::grasp_phase::plan_grasp;
use flowbench::episode::observe::{observe_scene, Observation};
use flowbench::flow::builtin::Oracle;
use flowbench::grasp::execute_grasp;
use flowbench::judge::failure::FailureLabel;
use flowbench::observe::query::draw_anchor;
use flowbench::scene::build_trial;
use flowbench::sim::config::SimConfig;
use flowbench::sim::{open, Engine};
use flowbench::spec::seed::SeedRng;

use crate::util::{episode_in, kinematics, root, scratch, tasks, without_timings};

/// The scene: the safe's door in the hand, the arm next to the door in the camera's view.
const TASK: &str = "safe-open";
const SEED: u64 = 7;
/// The stream every observation here draws from.
const OBSERVE_SEED: u64 = 1;

/// The project's config on `backend` with `sets` applied (through the same loader as the CLI).
fn config_with(backend: &str, sets: &[&str]) -> Config {
    let mut all = vec![format!("run.backend={backend}")];
    all.extend(sets.iter().map(|s| s.to_string()));
    load_config(&root().join("flowbench.yaml"), None, &all).unwrap_or_else(|e| panic!("{sets:?}: {e}")).0
}

/// A scene after the grasp phase, with the task object's segmentation labels.
struct Grasped {
    engine: Box<dyn Engine>,
    camera: nalgebra::Isometry3<f64>,
    object: HashSet<i32>,
}

impl Grasped {
    fn new(backend: &str) -> Self {
        Self::at(backend, TASK, SEED)
    }

    fn at(backend: &str, task: &str, seed: u64) -> Self {
        let cfg = config_with(backend, &[]);
        let t = tasks().task(task).unwrap();
        let trial = build_trial(t, tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap(), &cfg.camera, seed);
        let mut engine =
            open(backend.parse().expect("a backend"), &trial.desc, &SimConfig::default()).unwrap_or_else(|e| panic!("{backend}: {e}"));
        let (plan, in_hand) = plan_grasp(engine.as_mut(), &trial, t, kinematics(), &cfg, &SeedRng::new(seed)).unwrap();
        execute_grasp(engine.as_mut(), &trial, &plan, in_hand.as_ref().map(|(b, p)| (b.as_str(), *p)), &cfg.control).unwrap();
        let object = trial.object_bodies.iter().filter_map(|b| engine.label(b)).collect();
        Self { engine, camera: trial.desc.camera.pose_optical, object }
    }

    fn observe(&mut self, cfg: &Config) -> Observation {
        observe_scene(self.engine.as_mut(), cfg, &self.camera, &self.object, true, &mut SeedRng::new(OBSERVE_SEED)).unwrap()
    }

    /// The cloud's points with a label in `labels`.
    fn count_labelled(obs: &Observation, labels: &HashSet<i32>) -> usize {
        obs.cloud.labels.iter().filter(|l| labels.contains(l)).count()
    }

    fn robot(&self) -> HashSet<i32> {
        self.engine.robot_labels().into_iter().collect()
    }
}

/// Everything an observation hands on, bit for bit.
fn same(a: &Observation, b: &Observation) -> bool {
    let bits =
        |o: &Observation| o.cloud.points.iter().flat_map(|p| p.coords.iter().map(|x| x.to_bits()).collect::<Vec<_>>()).collect::<Vec<_>>();
    bits(a) == bits(b) && a.cloud.colors == b.cloud.colors && a.cloud.labels == b.cloud.labels && a.query == b.query
}

#[test]
fn defaults_are_the_explicit_all_zero_setting() {
    let mut g = Grasped::new("mujoco");
    let defaults = g.observe(&config_with("mujoco", &[]));
    // The all-zero setting written out in a --config file, as a sweep would.
    let dir = scratch("perception-zero");
    let overlay = dir.join("zero.yaml");
    std::fs::write(
        &overlay,
        "observe:\n  remove_robot: true\n  depth_noise_m: 0.0\n  robot_mask: {erode_px: 0, dilate_px: 0, missed_blobs: 0}\n  query: {mode: radius}\n",
    )
    .unwrap();
    let zero = load_config(&root().join("flowbench.yaml"), Some(&overlay), &[]).unwrap().0;
    assert!(same(&defaults, &g.observe(&zero)), "the explicit all-zero setting observes differently from the defaults");
    assert_eq!(Grasped::count_labelled(&defaults, &g.robot()), 0, "the perfect mask left robot points in");
    assert!(!defaults.query.is_empty(), "no query points at the grasp");
    // The knobs are live: the smallest setting of each already changes the observation.
    for set in
        ["observe.depth_noise_m=0.0001", "observe.robot_mask.erode_px=1", "observe.robot_mask.dilate_px=1", "observe.query.mode=anchor_knn"]
    {
        assert!(!same(&defaults, &g.observe(&config_with("mujoco", &[set]))), "{set} changed nothing");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

on_each_backend!(each_mask_error_moves_the_cloud_its_way, super::mask_errors);

fn mask_errors(backend: &str) {
    let mut g = Grasped::new(backend);
    let robot = g.robot();
    let robot_points = |g: &mut Grasped, sets: &[&str]| Grasped::count_labelled(&g.observe(&config_with(backend, sets)), &robot);
    let all_in = robot_points(&mut g, &["observe.remove_robot=false"]);
    let rim3 = robot_points(&mut g, &["observe.robot_mask.erode_px=3"]);
    let rim8 = robot_points(&mut g, &["observe.robot_mask.erode_px=8"]);
    let blobs = robot_points(&mut g, &["observe.robot_mask.missed_blobs=10"]);
    // Without the removal the whole visible arm is in; erosion leaves a rim that widens with it,
    // never more than the whole arm; missed blobs leave some in.
    assert!(all_in > 100, "{backend}: only {all_in} robot points without the removal");
    assert!(0 < rim3 && rim3 < rim8 && rim8 < all_in, "{backend}: robot points: erode 3 → {rim3}, 8 → {rim8}, all in {all_in}");
    assert!(0 < blobs && blobs < all_in, "{backend}: robot points with 10 missed blobs: {blobs} (all in {all_in})");
    // The mask errors only change which robot points stay: with the robot left in, they have
    // nothing to act on.
    let kept = g.observe(&config_with(backend, &["observe.remove_robot=false"]));
    assert!(same(&kept, &g.observe(&config_with(backend, &["observe.remove_robot=false", "observe.robot_mask.erode_px=8"]))));

    // Dilation removes the scene next to the arm: the object near the hand loses points, and no
    // robot point comes back.
    let near_hand = |o: &Observation, object: &HashSet<i32>| {
        o.cloud.points.iter().zip(&o.cloud.labels).filter(|(p, l)| object.contains(l) && (*p - o.tcp_cam).norm() < 0.10).count()
    };
    let perfect = g.observe(&config_with(backend, &[]));
    let dilated = g.observe(&config_with(backend, &["observe.robot_mask.dilate_px=8"]));
    let (n0, n8) = (near_hand(&perfect, &g.object), near_hand(&dilated, &g.object));
    assert!(n8 < n0, "{backend}: object points within 10 cm of the TCP: {n0} with the perfect mask, {n8} dilated by 8 px");
    assert_eq!(Grasped::count_labelled(&dilated, &robot), 0);
}

#[test]
fn depth_noise_moves_points_off_the_surfaces() {
    let mut g = Grasped::new("mujoco");
    let table: HashSet<i32> = g.engine.label("table").into_iter().collect();
    assert!(!table.is_empty(), "the table has no label");
    // The table top is the plane z = 0 of the base frame: the median height of its points, mm.
    let height_mm = |g: &mut Grasped, sigma: f64| {
        let o = g.observe(&config_with("mujoco", &[&format!("observe.depth_noise_m={sigma}")]));
        let mut z: Vec<f64> = o
            .cloud
            .points
            .iter()
            .zip(&o.cloud.labels)
            .filter(|(_, l)| table.contains(l))
            .map(|(p, _)| (g.camera * p).z.abs() * 1e3)
            .collect();
        assert!(z.len() > 200, "σ {sigma}: {} table points", z.len());
        z.sort_by(f64::total_cmp);
        z[z.len() / 2]
    };
    let (exact, small, large) = (height_mm(&mut g, 0.0), height_mm(&mut g, 0.005), height_mm(&mut g, 0.02));
    // 1 cm voxels average a few pixels each, so the cloud's error is below the pixels' σ (5 and
    // 20 mm at 1 m), but it grows with it.
    assert!(exact < 0.1, "the exact table lies {exact} mm off its plane");
    assert!(small > 0.3 && large > 2.0 * small, "median table height: σ 0 → {exact:.3} mm, 0.005 → {small:.3} mm, 0.02 → {large:.3} mm");
}

#[test]
fn anchor_knn_queries_the_nearest_to_an_anchor_near_the_tcp() {
    let mut g = Grasped::new("mujoco");
    let cfg = config_with("mujoco", &["observe.query.mode=anchor_knn"]);
    let o = g.observe(&cfg);
    // The anchor the observation drew: its own stream, forked from the observation's.
    let anchor = draw_anchor(&o.tcp_cam, cfg.observe.query.radius_m, &mut SeedRng::new(OBSERVE_SEED).fork("query-anchor"));
    assert_eq!(o.query.len(), cfg.observe.query.cap);
    let chosen: HashSet<usize> = o.query.iter().copied().collect();
    let d = |i: usize| (o.cloud.points[i] - anchor).norm();
    let worst = chosen.iter().map(|&i| d(i)).fold(0.0, f64::max);
    let nearest_other =
        (0..o.cloud.len()).filter(|i| g.object.contains(&o.cloud.labels[*i]) && !chosen.contains(i)).map(d).fold(f64::MAX, f64::min);
    assert!(chosen.iter().all(|&i| g.object.contains(&o.cloud.labels[i])), "a query point off the object");
    assert!(worst <= nearest_other, "a chosen point is {worst} m from the anchor, an object point left out {nearest_other} m");
    let radius = g.observe(&config_with("mujoco", &[]));
    assert_ne!(radius.query, o.query);
}

#[test]
fn the_oracle_runs_at_a_heavy_setting_and_reruns_identically() {
    let cfg = config_with(
        "mujoco",
        &[
            "observe.depth_noise_m=0.02",
            "observe.robot_mask.erode_px=8",
            "observe.robot_mask.dilate_px=4",
            "observe.robot_mask.missed_blobs=10",
            "observe.query.mode=anchor_knn",
        ],
    );
    let first = episode_in(&cfg, TASK, 0, &mut Oracle::new());
    assert!(first.predictions > 0, "the oracle never predicted: {:?} {:?}", first.failure, first.message);
    let broken = [FailureLabel::SimCrash, FailureLabel::ModelError, FailureLabel::UnstableSim];
    assert!(first.failure.is_none_or(|f| !broken.contains(&f)), "{:?}: {:?}", first.failure, first.message);
    let again = episode_in(&cfg, TASK, 0, &mut Oracle::new());
    assert_eq!(without_timings(&first), without_timings(&again), "a rerun at the heavy setting differs");
    // The heavy setting is a different observation, so a different episode.
    let plain = episode_in(&config_with("mujoco", &[]), TASK, 0, &mut Oracle::new());
    assert_ne!(without_timings(&first), without_timings(&plain), "the heavy setting changed nothing");
}

/// The paper's query points are scene points (`Q ← Radius(P_scene, g, 10 cm)`): with the hand
/// on a mug standing on the table, the table's points near the gripper are query points too;
/// the ground-truth `object` source leaves only the mug's.
#[test]
fn scene_queries_take_the_table_near_the_mug_and_object_queries_do_not() {
    let mut g = Grasped::at("mujoco", "mug-pickup", 3);
    let mug = g.object.clone();
    let non_object = |o: &Observation| o.query.iter().filter(|&&i| !mug.contains(&o.cloud.labels[i])).count();
    let scene = g.observe(&config_with("mujoco", &[]));
    let object = g.observe(&config_with("mujoco", &["observe.query.source=object"]));
    assert!(!scene.query.is_empty() && !object.query.is_empty());
    assert!(non_object(&scene) > 0, "scene queries hold no point off the mug");
    assert!(scene.query.iter().any(|&i| mug.contains(&scene.cloud.labels[i])), "scene queries hold no mug point");
    assert_eq!(non_object(&object), 0, "object queries hold points off the mug");
    let robot = g.robot();
    assert!(scene.query.iter().all(|&i| !robot.contains(&scene.cloud.labels[i])), "the robot's points are never query points");
}

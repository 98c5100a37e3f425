//! One conformance check over every registered task, on every engine and controller: the scene builds
//! deterministically, the observation is finite and of the right shapes (cloud ≤ 2048 points,
//! query ≤ 128 indices), and the controller takes over from the grasp phase without moving the
//! hand.

use std::collections::HashSet;

use flowbench::control::configured::controller_for;
use flowbench::control::kinematics::pose_error;
use flowbench::episode::grasp_phase::plan_grasp;
use flowbench::episode::observe::observe_scene;
use flowbench::grasp::execute_grasp;
use flowbench::scene::build_trial;
use flowbench::sim::config::SimConfig;
use flowbench::sim::open;
use flowbench::spec::seed::SeedRng;

use crate::util::{kinematics, task_ids_on, tasks, Setup};

/// How far the TCP may move while the controller holds it after the grasp phase.
const TAKEOVER_MM: f64 = 2.0;
const TAKEOVER_DEG: f64 = 0.5;

on_each_setup!(every_task_builds_and_observes_cleanly, super::conformance);

fn conformance(setup: Setup) {
    let cfg = setup.config();
    for id in task_ids_on(setup.backend) {
        let t = tasks().task(&id).unwrap();
        let (o, s) = (tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap());
        let a = build_trial(t, o, s, &cfg.camera, 7);
        assert_eq!(a, build_trial(t, o, s, &cfg.camera, 7), "{id}: the same seed built another scene");
        assert_ne!(a.desc, build_trial(t, o, s, &cfg.camera, 8).desc, "{id}: another seed built the same scene");
        let mut engine =
            open(setup.backend.parse().expect("a backend"), &a.desc, &SimConfig::default()).unwrap_or_else(|e| panic!("{id}: {e}"));
        let labels: HashSet<i32> = a.object_bodies.iter().filter_map(|b| engine.label(b)).collect();
        assert!(!labels.is_empty(), "{id}: the object has no segmentation labels");
        let camera = a.desc.camera.pose_optical;
        let obs = observe_scene(engine.as_mut(), &cfg, &camera, &labels, true, &mut SeedRng::new(1)).unwrap();
        let c = &obs.cloud;
        assert!(c.len() > 500 && c.len() <= cfg.observe.max_points, "{id}: {} points", c.len());
        assert_eq!(c.points.len(), c.colors.len());
        assert_eq!(c.points.len(), c.labels.len());
        assert!(c.points.iter().all(|p| p.coords.iter().all(|x| x.is_finite()) && p.z > 0.0), "{id}: non-finite or behind-camera points");
        assert!(c.colors.iter().all(|rgb| rgb.iter().all(|x| (0.0..=1.0).contains(x))), "{id}: colours outside [0, 1]");
        // The colours come from a lit render, not from a pass that draws none (SAPIEN's
        // observation camera draws position and labels only; RGB is another camera's).
        let shades: HashSet<[u32; 3]> = c.colors.iter().map(|rgb| rgb.map(f32::to_bits)).collect();
        assert!(shades.len() > 10, "{id}: {} distinct colours in the cloud", shades.len());
        assert!(c.labels.iter().any(|l| labels.contains(l)), "{id}: the task object is not in view");
        let robot: HashSet<i32> = engine.robot_labels().into_iter().collect();
        assert!(!c.labels.iter().any(|l| robot.contains(l)), "{id}: robot points were left in the cloud");
        assert!(obs.query.len() <= cfg.observe.query.cap && obs.query.iter().all(|&i| i < c.len()), "{id}: bad query indices");
        // The camera chain end to end (the engine's camera convention, intrinsics,
        // back-projection, optical → base frame): the object's points land where the engine says
        // the object is.
        if let flowbench::scene::Part::Free { body, bbox, .. } = &a.part {
            let pose = engine.body_pose(body).unwrap();
            let centre = pose * nalgebra::Point3::from((bbox[0].coords + bbox[1].coords) / 2.0);
            let pts: Vec<_> = c.points.iter().zip(&c.labels).filter(|(_, l)| labels.contains(l)).map(|(p, _)| camera * p).collect();
            let mean = pts.iter().fold(nalgebra::Vector3::zeros(), |acc, p| acc + p.coords) / pts.len() as f64;
            assert!(
                (mean - centre.coords).norm() < 0.05,
                "{id}: the object's points are centred {:.3} m from the object",
                (mean - centre.coords).norm()
            );
        }
        // The grasp phase hands over to the controller, which holds the hand where it is.
        let (plan, in_hand) = plan_grasp(engine.as_mut(), &a, t, kinematics(), &cfg, &SeedRng::new(7)).unwrap();
        execute_grasp(engine.as_mut(), &a, &plan, in_hand.as_ref().map(|(b, p)| (b.as_str(), *p)), &cfg.control).unwrap();
        let before = engine.tcp_pose().unwrap();
        let mut ctl = controller_for(&cfg.control, kinematics(), plan.q, engine.as_ref()).unwrap();
        ctl.hold(engine.as_mut(), cfg.control.settle_s).unwrap_or_else(|e| panic!("{id} ({}): {e}", setup.name()));
        let (dp, dr) = pose_error(&before, &engine.tcp_pose().unwrap());
        assert!(
            dp * 1e3 < TAKEOVER_MM && dr < TAKEOVER_DEG,
            "{id} ({}): holding after the grasp phase moved the TCP {:.2} mm, {:.2}°",
            setup.name(),
            dp * 1e3,
            dr
        );
    }
}

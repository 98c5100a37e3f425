//! Pinocchio's FK agrees with each engine's own TCP and link poses: one robot
//! description, three models of it.

use flowbench::control::kinematics::pose_error;
use flowbench::scene::build_trial;
use flowbench::sim::config::SimConfig;
use flowbench::sim::open;
use flowbench::spec::seed::SeedRng;

use crate::util::{config, kinematics, tasks};

on_each_backend!(pinocchio_fk_matches_the_engine_at_random_configurations, super::fk_matches);

fn fk_matches(backend: &str) {
    let cfg = config();
    let t = tasks().task("safe-open").unwrap();
    let trial = build_trial(t, tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap(), &cfg.camera, 1);
    let mut engine = open(backend.parse().expect("a backend"), &trial.desc, &SimConfig::default()).unwrap();
    let kin = kinematics();
    let mut rng = SeedRng::new(20);
    for _ in 0..20 {
        let q = kin.random_q(&mut rng);
        engine.set_arm(&q).unwrap();
        // The engine's own grip site (not Pinocchio's copy of it).
        let (dp, dr) = pose_error(&engine.tcp_pose().unwrap(), &kin.fk(&q).unwrap());
        assert!(dp < 1e-3 && dr < 0.1, "TCP differs by {:.3} mm, {:.3}° at {q:?}", dp * 1e3, dr);
        for body in ["robot0_link2", "robot0_link4", "robot0_link6", "robot0_link7", "gripper0_eef", "gripper0_leftfinger"] {
            let (dp, dr) = pose_error(&engine.body_pose(body).unwrap(), &kin.frame_pose(body, &q).unwrap());
            assert!(dp < 1e-3 && dr < 0.1, "{body} differs by {:.3} mm, {:.3}°", dp * 1e3, dr);
        }
    }
}

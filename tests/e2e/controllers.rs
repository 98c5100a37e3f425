//! Each controller (joint, the native OSC, robosuite's OSC) reaches a commanded 5 cm translation
//! and a 20° rotation of the gripper in free space on MuJoCo, to within 5 mm and 2°, measured on
//! the engine's own TCP site; and the same commands give the same motion, bit for bit.

use flowbench::control::config::ControllerKind;
use flowbench::control::configured::controller_for;
use flowbench::control::controller::Reach;
use flowbench::control::kinematics::pose_error;
use flowbench::scene::build_trial;
use flowbench::sim::config::SimConfig;
use flowbench::sim::{open, Backend};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::util::{config_under, kinematics, tasks};

const TOL_MM: f64 = 5.0;
const TOL_DEG: f64 = 2.0;
/// Where each controller comes to rest: robosuite's OSC at its default kp = 150 lags a moving
/// reference by centimetres and takes about a second to settle (measured on this move: 31 mm when
/// the reference stops, 9 mm 0.2 s later, 0.5 mm after 1.2 s); joint tracking settles in 0.8 s;
/// the native OSC, which feeds the reference's velocity forward, trails by millimetres.
/// The episodes' tracking error records the lag after the shorter policy-step settle.
const SETTLE_S: f64 = 1.5;

/// The reached TCP poses after each move, with the error of each against its target.
fn free_space_moves(controller: ControllerKind) -> Vec<(Isometry3<f64>, f64, f64)> {
    let cfg = config_under(controller);
    let t = tasks().task("mug-pickup").unwrap();
    let trial = build_trial(t, tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap(), &cfg.camera, 3);
    let mut engine = open(Backend::Mujoco, &trial.desc, &SimConfig::default()).unwrap();
    let kin = kinematics();
    // The hand 35 cm above the table, pointing down, well above the mug and the distractors.
    let home = kin.fk(&kin.home).unwrap();
    let start = Isometry3::from_parts(Translation3::new(0.45, -0.05, 0.35), home.rotation);
    let sol = kin.ik(&start, &kin.home, &cfg.control.ik).unwrap();
    assert!(sol.converged, "no IK solution at the free-space start pose");
    engine.set_arm(&sol.q).unwrap();
    let mut ctl = controller_for(&cfg.control, kin, sol.q, engine.as_ref()).unwrap();
    ctl.hold(engine.as_mut(), 0.5).unwrap();
    let x0 = engine.tcp_pose().unwrap();
    let moved =
        Isometry3::from_parts(Translation3::from(Vector3::new(0.03, -0.03, 0.025).normalize() * 0.05), UnitQuaternion::identity()) * x0;
    // 20° about an axis through the TCP, tilted from the approach direction.
    let turned = moved * UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::new(1.0, 0.0, 1.0)), 20f64.to_radians());
    let mut out = Vec::new();
    for target in [moved, turned] {
        assert_eq!(ctl.move_to(engine.as_mut(), &target).unwrap(), Reach::Moved);
        ctl.hold(engine.as_mut(), SETTLE_S).unwrap();
        let reached = engine.tcp_pose().unwrap();
        let (dp, dr) = pose_error(&target, &reached);
        out.push((reached, dp * 1e3, dr));
    }
    out
}

fn reaches_translation_and_rotation(controller: ControllerKind) {
    let first = free_space_moves(controller);
    for ((_, mm, deg), what) in first.iter().zip(["5 cm translation", "20° rotation"]) {
        assert!(*mm < TOL_MM && *deg < TOL_DEG, "{} after the {what}: {mm:.2} mm, {deg:.2}° off", controller.as_str());
    }
    let again = free_space_moves(controller);
    assert_eq!(first, again, "{}: the same commands moved the arm differently", controller.as_str());
}

per_controller!(
    reaches_translation_and_rotation => the_joint_controller_reaches_a_translation_and_a_rotation,
    the_osc_controller_reaches_a_translation_and_a_rotation,
    robosuites_osc_controller_reaches_a_translation_and_a_rotation
);

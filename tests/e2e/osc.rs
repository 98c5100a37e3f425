//! The native operational-space controller (`control.controller: osc`) on each engine: the task
//! state the engine hands it is the engine's own model (the TCP, the Jacobian, the mass matrix
//! with the armature), it holds a pose against gravity, tracks a Cartesian segment, yields to a
//! hinge it is pushed across without letting go of the handle, and on MuJoCo moves as robosuite's
//! OSC does at equal gains. The oracle under it solves every task on a fixed seed.

use flowbench::config::Config;
use flowbench::control::config::ControllerKind;
use flowbench::control::configured::controller_for;
use flowbench::control::controller::Reach;
use flowbench::control::kinematics::pose_error;
use flowbench::control::osc_law::{osc_torques, OscGains, PoseRef};
use flowbench::control::trajectory::CartesianSegment;
use flowbench::episode::grasp_phase::plan_grasp;
use flowbench::grasp::{execute_grasp, ideal_tcp_path};
use flowbench::scene::{build_trial, Part};
use flowbench::sim::config::SimConfig;
use flowbench::sim::measure::{part_state, record_start};
use flowbench::sim::{open, Engine, Stage, TaskState};
use flowbench::spec::seed::SeedRng;
use flowbench::spec::task::{Builder, Motion};
use nalgebra::{Isometry3, SMatrix, SVector, Translation3, Unit, UnitQuaternion, Vector3};

use crate::util::{config_on, episode_under_config, kinematics, task_ids_on, tasks};

/// The project's config on `backend` with the native OSC.
fn osc_config(backend: &str) -> Config {
    let mut cfg = config_on(backend);
    cfg.control.controller = ControllerKind::Osc;
    cfg
}

/// An engine with the arm in free space: the TCP at `at` (base frame), pointing down, above the
/// mug-pickup scene's table (trial 3), at rest. Returns the engine and the arm's configuration.
fn free_space(backend: &str, at: Vector3<f64>) -> (Box<dyn Stage>, [f64; 7]) {
    let cfg = osc_config(backend);
    let t = tasks().task("mug-pickup").unwrap();
    let trial = build_trial(t, tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap(), &cfg.camera, 3);
    let mut engine = open(backend.parse().expect("a backend"), &trial.desc, &SimConfig::default()).unwrap();
    let kin = kinematics();
    let start = Isometry3::from_parts(Translation3::from(at), kin.fk(&kin.home).unwrap().rotation);
    let sol = kin.ik(&start, &kin.home, &cfg.control.ik).unwrap();
    assert!(sol.converged, "no IK solution at the free-space pose {at}");
    engine.set_arm(&sol.q).unwrap();
    (engine, sol.q)
}

/// The task state at the engine's present instant, as the step loop hands it to a law, and that
/// step run holding the arm (the bias alone).
fn read_task(engine: &mut dyn Engine) -> TaskState {
    let mut seen = None;
    engine
        .run_task(1, &mut |_, s, task| {
            seen = Some(*task);
            s.bias
        })
        .unwrap();
    seen.expect("one step ran")
}

/// Free-space poses of the hand, spread over the workspace.
const POSES: [[f64; 3]; 3] = [[0.45, -0.05, 0.35], [0.55, 0.15, 0.45], [0.35, -0.2, 0.3]];
/// Finite-difference step of the Jacobian check, rad.
const FD_RAD: f64 = 1e-4;
/// Relative error allowed: the Jacobian against finite differences of the engine's own TCP
/// (SAPIEN's poses are float32), and the acceleration the mass matrix predicts against the
/// engine's (the joints' 0.1 N·m of dry friction is ~1 % of the test torques).
const JACOBIAN_REL: f64 = 1e-2;
const ACCEL_REL: f64 = 0.03;
/// The acceleration the mass-matrix check asks of each joint, rad/s²: torques M·a of 2-20 N·m,
/// well inside the motors' range.
const TEST_ACCEL: [f64; 7] = [2.0, -2.0, 3.0, -3.0, 4.0, -4.0, 6.0];

fn task_state_is_the_model(backend: &str) {
    for at in POSES {
        let (mut engine, q) = free_space(backend, Vector3::from(at));
        let before = engine.tcp_pose().unwrap();
        let task = read_task(engine.as_mut());
        let (dp, dr) = pose_error(&task.tcp, &before);
        assert!(dp < 1e-6 && dr < 1e-4, "{backend} at {at:?}: the task state's TCP is {:.2e} m, {dr:.2e}° off the engine's", dp);
        // The Jacobian: the engine's own TCP moved joint by joint.
        let mut fd = SMatrix::<f64, 6, 7>::zeros();
        for i in 0..7 {
            let mut qi = q;
            qi[i] += FD_RAD;
            engine.set_arm(&qi).unwrap();
            let moved = engine.tcp_pose().unwrap();
            let dp = (moved.translation.vector - before.translation.vector) / FD_RAD;
            let dw = (moved.rotation * before.rotation.inverse()).scaled_axis() / FD_RAD;
            fd.fixed_view_mut::<3, 1>(0, i).copy_from(&dp);
            fd.fixed_view_mut::<3, 1>(3, i).copy_from(&dw);
        }
        let jac_off = (task.jacobian - fd).norm() / fd.norm();
        assert!(jac_off < JACOBIAN_REL, "{backend} at {at:?}: the Jacobian is {:.2} % off the engine's own motion", jac_off * 100.0);
        // The mass matrix, armature included: from rest, the torque M·a on top of the bias
        // accelerates the arm by a in the engine itself (without the armature, M·a moves it 2-10
        // times too far on some joints).
        engine.set_arm(&q).unwrap();
        let a = SVector::<f64, 7>::from(TEST_ACCEL);
        let push = task.mass * a;
        engine.run_task(1, &mut |_, s, _| std::array::from_fn(|i| s.bias[i] + push[i])).unwrap();
        let got = SVector::<f64, 7>::from(engine.arm_state().unwrap().qd) / engine.physics_dt();
        let off = (got - a).norm() / a.norm();
        println!(
            "{backend} at {at:?}: the Jacobian {:.3} % off, the acceleration {:.2} % off; M's diagonal {:.3?}",
            jac_off * 100.0,
            off * 100.0,
            task.mass.diagonal().as_slice()
        );
        assert!(off < ACCEL_REL, "{backend} at {at:?}: the arm accelerated by {got}, the mass matrix says {a}");
    }
}

on_each_backend!(the_task_state_is_the_engines_own_model, super::task_state_is_the_model);

/// How far the hand may drift while the OSC holds it for `HOLD_S` against gravity.
const HOLD_S: f64 = 2.0;
const HOLD_MM: f64 = 1.0;
const HOLD_DEG: f64 = 0.2;

fn holds_against_gravity(backend: &str) {
    let cfg = osc_config(backend);
    let (mut engine, q) = free_space(backend, Vector3::from(POSES[0]));
    let x0 = engine.tcp_pose().unwrap();
    let mut ctl = controller_for(&cfg.control, kinematics(), q, engine.as_ref()).unwrap();
    let (mut worst_mm, mut worst_deg) = (0.0_f64, 0.0_f64);
    for _ in 0..20 {
        ctl.hold(engine.as_mut(), HOLD_S / 20.0).unwrap();
        let (dp, dr) = pose_error(&x0, &engine.tcp_pose().unwrap());
        (worst_mm, worst_deg) = (worst_mm.max(dp * 1e3), worst_deg.max(dr));
    }
    println!("{backend}: holding for {HOLD_S} s the hand drifted at most {worst_mm:.3} mm, {worst_deg:.3}°");
    assert!(worst_mm < HOLD_MM && worst_deg < HOLD_DEG, "{backend}: the hand drifted {worst_mm:.3} mm, {worst_deg:.3}° in {HOLD_S} s");
}

on_each_backend!(the_osc_holds_a_pose_against_gravity, super::holds_against_gravity);

/// The tracking test's move: 10 cm and 30° at the project's limits. Along it the OSC trails the
/// reference by what its acceleration and deceleration ask of a 150 1/s² spring (no acceleration
/// is fed forward, as in Deoxys), most just after the reference stops: measured at most 3.6 mm,
/// 0.56° on MuJoCo and 3.3 mm, 0.49° on SAPIEN along the move and the policy step's 0.2 s settle
/// after it; 0.5 s after its end 0.18 mm, 0.02° and 0.12 mm, 0.10°.
const TRACK_MM: f64 = 5.0;
const TRACK_DEG: f64 = 1.0;
const SETTLED_S: f64 = 0.5;
const SETTLED_MM: f64 = 0.5;
const SETTLED_DEG: f64 = 0.2;

/// The reference and the engine's TCP at every physics step along `seg` and the settle after it,
/// the OSC at `gains` tracking it, with the reference's velocity fed forward or not.
fn track(engine: &mut dyn Engine, seg: &CartesianSegment, settle_s: f64, gains: &OscGains, feedforward: bool) -> Vec<(f64, f64)> {
    let posture = engine.arm_state().unwrap().q;
    let steps = ((seg.duration_s + settle_s) / engine.physics_dt()).round() as usize;
    let t0 = engine.time();
    let mut errors = Vec::new();
    engine
        .run_task(steps, &mut |t, s, task| {
            let (pose, linear, angular) = seg.reference(t - t0);
            let r = if feedforward { PoseRef { pose, linear, angular } } else { PoseRef::at_rest(pose) };
            let (dp, dr) = pose_error(&pose, &task.tcp);
            errors.push((dp * 1e3, dr));
            osc_torques(s, task, &r, &posture, gains)
        })
        .unwrap();
    errors
}

/// 10 cm along a diagonal and 30° about an axis tilted from the approach direction.
fn tracking_move(x0: &Isometry3<f64>, metres: f64, degrees: f64) -> Isometry3<f64> {
    let along = Isometry3::from_parts(Translation3::from(Vector3::new(1.0, -1.0, 0.5).normalize() * metres), UnitQuaternion::identity());
    along * x0 * UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::new(1.0, 0.0, 1.0)), degrees.to_radians())
}

fn tracks_a_segment(backend: &str) {
    let cfg = osc_config(backend);
    let (mut engine, _) = free_space(backend, Vector3::from(POSES[0]));
    let x0 = engine.tcp_pose().unwrap();
    let seg = CartesianSegment::plan(&x0, &tracking_move(&x0, 0.10, 30.0), cfg.control.limit_scale).unwrap();
    let errors = track(engine.as_mut(), &seg, SETTLED_S, &OscGains::from_config(&cfg.control.osc), true);
    let settled = ((seg.duration_s + cfg.control.settle_s) / engine.physics_dt()).round() as usize;
    let worst = errors[..settled].iter().fold((0.0_f64, 0.0_f64), |(a, b), (mm, deg)| (a.max(*mm), b.max(*deg)));
    let (end_mm, end_deg) = *errors.last().unwrap();
    println!(
        "{backend}: along the {:.2} s segment and its settle the TCP trailed by at most {:.2} mm, {:.2}°; {SETTLED_S} s after it {:.3} mm, {:.3}°",
        seg.duration_s, worst.0, worst.1, end_mm, end_deg
    );
    assert!(worst.0 < TRACK_MM && worst.1 < TRACK_DEG, "{backend}: trailed by {:.2} mm, {:.2}°", worst.0, worst.1);
    assert!(end_mm < SETTLED_MM && end_deg < SETTLED_DEG, "{backend}: {end_mm:.3} mm, {end_deg:.3}° off {SETTLED_S} s after the move");
}

on_each_backend!(the_osc_tracks_a_cartesian_segment, super::tracks_a_segment);

/// The hinge test: safe-open's door, the hand on its handle after the grasp phase, commanded to
/// the ideal motion's pose one policy step (3 flow steps, 24°) on, pushed `OFF_ARC_M` radially
/// outward, off the door's arc. The safe's handle is a 10 cm bar along the door, that is along the
/// radius: a compliant controller turns the door with the tangential part of the pull and lets the
/// radial part slide the closed fingers along the bar to its post, off it never. Measured on both
/// engines: the door turned 25-26°, the TCP slid 29-30 mm along the bar (to the post), 9-12 mm off
/// its axis, the fingers still closed on it.
const OFF_ARC_M: f64 = 0.05;
const MIN_OPENED_DEG: f64 = 5.0;
const MAX_OFF_BAR_M: f64 = 0.02;
const MAX_GRIP_CHANGE_M: f64 = 0.003;

fn yields_to_a_hinge(backend: &str) {
    let cfg = osc_config(backend);
    let task = tasks().task("safe-open").unwrap();
    let trial = build_trial(task, tasks().object(&task.object).unwrap(), tasks().scene(&task.scene).unwrap(), &cfg.camera, 7);
    let Part::Revolute { joint, .. } = &trial.part else { panic!("safe-open's part is a hinge") };
    let Motion::Rotate { step_deg } = task.motion else { panic!("safe-open's motion is a rotation") };
    let mut engine = open(backend.parse().expect("a backend"), &trial.desc, &SimConfig::default()).unwrap();
    let (plan, in_hand) = plan_grasp(engine.as_mut(), &trial, task, kinematics(), &cfg, &SeedRng::new(7)).unwrap();
    execute_grasp(engine.as_mut(), &trial, &plan, in_hand.as_ref().map(|(b, p)| (b.as_str(), *p)), &cfg.control).unwrap();
    let (door0, grip) = (engine.joint_q(joint).unwrap(), engine.finger_opening().unwrap());
    let start = record_start(engine.as_ref(), &trial).unwrap();
    let state = part_state(engine.as_ref(), &trial, &start).unwrap();
    let tcp = engine.tcp_pose().unwrap();
    let ideal = *ideal_tcp_path(&tcp, &task.motion, task.action, &state, cfg.policy.plan_step).last().unwrap();
    let (anchor, axis) = engine.joint_axis(joint).unwrap();
    let arm = ideal.translation.vector - anchor.coords;
    let outward = (arm - axis.into_inner() * arm.dot(&axis)).normalize();
    let target = Isometry3::from_parts(Translation3::from(ideal.translation.vector + outward * OFF_ARC_M), ideal.rotation);
    let mut ctl = controller_for(&cfg.control, kinematics(), plan.q, engine.as_ref()).unwrap();
    assert_eq!(ctl.move_to(engine.as_mut(), &target).unwrap(), Reach::Moved);
    ctl.hold(engine.as_mut(), 1.0).unwrap();
    let opened = (engine.joint_q(joint).unwrap() - door0).to_degrees();
    // The TCP in the door's frame, from the middle of the bar, which runs along the door's y.
    let door = engine.body_pose(&trial.grasp.body).unwrap();
    let tcp_in_door = door.inverse_transform_point(&engine.tcp_pose().unwrap().translation.vector.into());
    let from_bar = tcp_in_door.coords - trial.grasp.tcp_in_body.translation.vector;
    let (along, off_bar) = (from_bar.y, from_bar.x.hypot(from_bar.z));
    let fingers = engine.finger_opening().unwrap();
    println!(
        "{backend}: pushed {OFF_ARC_M} m off the arc the door opened {opened:.1}° (the ideal step {:.0}°); the TCP slid {:.1} mm along the bar, {:.1} mm off its axis; the fingers {:.1} mm apart each, {:.1} at the grasp",
        step_deg * cfg.policy.plan_step as f64,
        along * 1e3,
        off_bar * 1e3,
        fingers * 1e3,
        grip * 1e3
    );
    assert!(opened > MIN_OPENED_DEG, "{backend}: the door opened {opened:.1}°");
    assert!(off_bar < MAX_OFF_BAR_M, "{backend}: the TCP ended {:.1} mm off the bar's axis", off_bar * 1e3);
    // Still closed on the bar: fingers that lost it close on nothing.
    assert!((fingers - grip).abs() < MAX_GRIP_CHANGE_M, "{backend}: the fingers went from {grip} m to {fingers} m apart");
    let Builder::HingedDoor(door_spec) = &tasks().object(&task.object).unwrap().builder else { panic!("the safe is a hinged door") };
    let half = door_spec.handle.length_m / 2.0;
    assert!(along.abs() < half, "{backend}: the TCP slid {:.1} mm along a bar {:.0} mm long, off its end", along * 1e3, 2e3 * half);
}

on_each_backend!(the_osc_yields_to_a_hinge_it_is_pushed_across, super::yields_to_a_hinge);

/// The native law and robosuite's, at robosuite's gains on the same move from the same state.
/// Equal gains: kp 150 and critical damping 2√150 for both parts, robosuite's nullspace posture
/// (kp 10) at the configuration both start from, no residual mass, no velocity fed forward
/// (robosuite feeds none), position and orientation decoupled (robosuite's default). The rotational kp is 300 on the native side: Deoxys's orientation error
/// is sin(θ/2) of the axis, robosuite's sin θ, so 300 there is robosuite's 150 to third order in
/// the angle. Measured: the two TCPs stay within 0.05 mm and 0.01° of each other along the move
/// and its settle.
const SAME_MM: f64 = 0.5;
const SAME_DEG: f64 = 0.1;

#[test]
fn the_native_osc_moves_as_robosuites_at_equal_gains() {
    let kd = 2.0 * 150f64.sqrt();
    let gains = OscGains {
        kp_pos: 150.0,
        kd_pos: kd,
        kp_rot: 300.0,
        kd_rot: kd,
        posture_kp: 10.0,
        posture_kd: 2.0 * 10f64.sqrt(),
        residual_mass: [0.0; 7],
        decoupled: true,
    };
    let cfg = osc_config("mujoco");
    let (mut native, _) = free_space("mujoco", Vector3::from(POSES[0]));
    let (mut robosuite, _) = free_space("mujoco", Vector3::from(POSES[0]));
    let x0 = native.tcp_pose().unwrap();
    let (dp, dr) = pose_error(&x0, &robosuite.tcp_pose().unwrap());
    assert!(dp < 1e-12 && dr < 1e-9, "the two engines start apart: {dp} m, {dr}°");
    let seg = CartesianSegment::plan(&x0, &tracking_move(&x0, 0.05, 15.0), cfg.control.limit_scale).unwrap();
    let steps = ((seg.duration_s + 1.0) / native.physics_dt()).round() as usize;
    let posture = native.arm_state().unwrap().q;
    let (t0, mut worst) = (native.time(), (0.0_f64, 0.0_f64));
    for _ in 0..steps {
        native.run_task(1, &mut |t, s, task| osc_torques(s, task, &PoseRef::at_rest(seg.at(t - t0)), &posture, &gains)).unwrap();
        robosuite.run_pose(1, &mut |t| seg.at(t - t0)).unwrap();
        let (dp, dr) = pose_error(&native.tcp_pose().unwrap(), &robosuite.tcp_pose().unwrap());
        worst = (worst.0.max(dp * 1e3), worst.1.max(dr));
    }
    println!("native against robosuite's OSC over {steps} steps: at most {:.4} mm, {:.4}° apart", worst.0, worst.1);
    assert!(worst.0 < SAME_MM && worst.1 < SAME_DEG, "the two OSCs were {:.3} mm, {:.3}° apart", worst.0, worst.1);
}

/// The oracle under the OSC solves every task the engine has on one of these seeds (the
/// measured ceiling is in docs/controllers.md).
const TRIALS: [u32; 3] = [0, 1, 2];

fn oracle_solves_under_the_osc(backend: &str) {
    let cfg = osc_config(backend);
    let mut unsolved = Vec::new();
    for id in task_ids_on(backend) {
        let tried: Vec<_> = TRIALS.iter().map(|&k| episode_under_config(&cfg, &id, k, "oracle")).take_while(|r| !r.success).collect();
        if tried.len() == TRIALS.len() {
            unsolved.push(format!("{id}: {:?}", tried.iter().map(|r| (r.failure, r.message.clone())).collect::<Vec<_>>()));
        }
    }
    assert!(unsolved.is_empty(), "{backend}: the oracle under the OSC failed every fixed seed of {unsolved:?}");
}

on_each_backend!(the_oracle_under_the_osc_solves_each_task, super::oracle_solves_under_the_osc);

//! MuJoCo and SAPIEN against each other on the same trial: the bodies weigh and turn the same,
//! every joint limit is the same number, and the same torque-controlled robot motion moves an
//! articulated part by the same amount in both.

use flowbench::control::tracking::{follow, hold};
use flowbench::control::trajectory::Segment;
use flowbench::episode::grasp_phase::plan_grasp;
use flowbench::grasp::{execute_grasp, grasp_pose, ideal_tcp_path, steps_to_follow};
use flowbench::scene::desc::{Body, JointKind};
use flowbench::scene::{build_trial, Part, TrialScene};
use flowbench::sim::config::SimConfig;
use flowbench::sim::measure::{part_state, record_start};
use flowbench::sim::{open, Backend, Stage};
use flowbench::spec::seed::{trial_seed, SeedRng};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use pyo3::prelude::*;

use crate::util::{config, kinematics, task_ids_on, tasks};

/// How long the robot drives the part.
const DRIVE_S: f64 = 2.0;

fn trial(id: &str) -> TrialScene {
    let cfg = config();
    let t = tasks().task(id).unwrap();
    build_trial(t, tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap(), &cfg.camera, trial_seed(cfg.run.seed, id, 0))
}

fn walk<'a>(b: &'a Body, out: &mut Vec<&'a Body>) {
    out.push(b);
    for c in &b.children {
        walk(c, out);
    }
}

fn bodies(t: &TrialScene) -> Vec<&Body> {
    let mut out = Vec::new();
    for b in &t.desc.bodies {
        walk(b, &mut out);
    }
    out
}

/// Mass, centre and inertia tensor (in the body frame) from a principal-axes description.
fn tensor(com_quat_wxyz: &[f64], moments: &[f64]) -> Matrix3<f64> {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(com_quat_wxyz[0], com_quat_wxyz[1], com_quat_wxyz[2], com_quat_wxyz[3]));
    let r = q.to_rotation_matrix();
    r.matrix() * Matrix3::from_diagonal(&Vector3::new(moments[0], moments[1], moments[2])) * r.matrix().transpose()
}

type Inertial = (f64, Vector3<f64>, Matrix3<f64>);

/// Every body's (mass, centre of mass, inertia tensor) as compiled by MuJoCo and as PhysX holds it.
fn inertials(t: &TrialScene) -> Vec<(String, Inertial, Inertial)> {
    flowbench::sim::python::init().unwrap();
    Python::attach(|py| -> PyResult<Vec<(String, Inertial, Inertial)>> {
        let mujoco = py.import("mujoco")?;
        let xml: String =
            py.import("envs.mujoco_scene")?.getattr("compose")?.call1((flowbench::sim::mjcf::scene_fragment(&t.desc),))?.extract()?;
        let m = mujoco.getattr("MjModel")?.call_method1("from_xml_string", (xml,))?;
        let spec = flowbench::sim::sapien::builder_input::scene_spec(&t.desc).to_string();
        let world = py.import("envs.sapien_scene")?.getattr("build")?.call1((py.import("json")?.call_method1("loads", (spec,))?,))?;
        let rigid = py.import("sapien")?.getattr("physx")?.getattr("PhysxRigidBodyComponent")?;
        let entities = world.getattr("entities")?;
        let mut out = Vec::new();
        for item in entities.call_method0("items")?.try_iter()? {
            let (name, e): (String, Bound<'_, PyAny>) = item?.extract()?;
            let c = e.call_method1("find_component_by_type", (&rigid,))?;
            if c.is_none() {
                continue; // static: no mass in either engine
            }
            let b = m.call_method1("body", (&name,))?;
            let v = |o: &Bound<'_, PyAny>, a: &str| -> PyResult<Vec<f64>> { o.getattr(a)?.call_method0("tolist")?.extract() };
            let mj_mass: f64 = b.getattr("mass")?.call_method0("item")?.extract()?;
            let mj = (mj_mass, Vector3::from_vec(v(&b, "ipos")?), tensor(&v(&b, "iquat")?, &v(&b, "inertia")?));
            let cm = c.getattr("cmass_local_pose")?;
            let sp = (c.getattr("mass")?.extract::<f64>()?, Vector3::from_vec(v(&cm, "p")?), tensor(&v(&cm, "q")?, &v(&c, "inertia")?));
            out.push((name, mj, sp));
        }
        Ok(out)
    })
    .expect("both engines build the scene")
}

/// MuJoCo lets frames have no mass; PhysX links get a floor (envs/sapien_scene.py).
const MASS_FLOOR_KG: f64 = 1e-5;

#[test]
fn every_body_weighs_and_turns_the_same_in_both_engines() {
    let mut checked = 0;
    for id in task_ids_on("sapien") {
        let t = trial(&id);
        // The scene builder's own numbers (scene/inertia.rs) are MuJoCo's too.
        for b in bodies(&t) {
            let mp = flowbench::scene::inertia::mass_properties(b);
            assert!(mp.mass >= 0.0 && mp.tensor.iter().all(|x| x.is_finite()), "{id}: {}", b.name);
        }
        for (name, (mm, mc, mi), (sm, sc, si)) in inertials(&t) {
            let scale = mi.norm().max(1e-9);
            if mm < MASS_FLOOR_KG {
                assert!(sm <= MASS_FLOOR_KG * 1.0001, "{id} {name}: massless in MuJoCo, {sm} kg in SAPIEN");
                continue;
            }
            assert!((mm - sm).abs() <= 1e-6 * mm, "{id} {name}: mass {mm} vs {sm}");
            assert!((mc - sc).norm() < 1e-6, "{id} {name}: centre of mass {mc:?} vs {sc:?}");
            assert!((mi - si).norm() <= 1e-5 * scale, "{id} {name}: inertia\n{mi}\nvs\n{si}");
            checked += 1;
        }
    }
    assert!(checked > 100, "only {checked} bodies compared");
}

#[test]
fn joint_limits_are_the_same_numbers_in_both_engines() {
    // PhysX keeps limits in single precision: "the same" is MuJoCo's value rounded to f32.
    let f32_eq = |a: f64, b: f64| (a as f32) == (b as f32);
    for id in task_ids_on("sapien") {
        let t = trial(&id);
        let mj = open(Backend::Mujoco, &t.desc, &SimConfig::default()).unwrap();
        let sp = open(Backend::Sapien, &t.desc, &SimConfig::default()).unwrap();
        let mut joints: Vec<(String, [f64; 2])> = Vec::new();
        for b in bodies(&t) {
            if let Some(j) = b.joint.as_ref().filter(|j| j.kind != JointKind::Free) {
                joints.push((j.name.clone(), j.range));
            }
        }
        for j in ["robot0_joint1", "robot0_joint4", "robot0_joint6", "gripper0_finger_joint1", "gripper0_finger_joint2"] {
            joints.push((j.to_string(), mj.joint_range(j).unwrap()));
        }
        for (name, range) in joints {
            let (a, b) = (mj.joint_range(&name).unwrap(), sp.joint_range(&name).unwrap());
            if range[1] > range[0] {
                assert_eq!(a, range, "{id} {name}: MuJoCo's range");
                assert!(f32_eq(a[0], b[0]) && f32_eq(a[1], b[1]), "{id} {name}: MuJoCo {a:?}, SAPIEN {b:?}");
            } else {
                // Unlimited (a wheel): MuJoCo stores no range, PhysX an infinite one.
                assert!(b[0] == f64::NEG_INFINITY && b[1] == f64::INFINITY, "{id} {name}: SAPIEN {b:?} for an unlimited joint");
            }
        }
    }
}

/// A joint's (armature, damping, frictionloss) as MuJoCo compiled them and as PhysX holds them
/// (armature on the joint; damping in the builder's damped list, applied as a joint force each
/// step; frictionloss as a velocity drive of damping 1000 × frictionloss capped at frictionloss).
type JointTerms = (f64, f64, f64);

fn joint_terms(t: &TrialScene, names: &[String]) -> Vec<(JointTerms, JointTerms)> {
    flowbench::sim::python::init().unwrap();
    Python::attach(|py| -> PyResult<Vec<(JointTerms, JointTerms)>> {
        let xml: String =
            py.import("envs.mujoco_scene")?.getattr("compose")?.call1((flowbench::sim::mjcf::scene_fragment(&t.desc),))?.extract()?;
        let m = py.import("mujoco")?.getattr("MjModel")?.call_method1("from_xml_string", (xml,))?;
        let spec = flowbench::sim::sapien::builder_input::scene_spec(&t.desc).to_string();
        let world = py.import("envs.sapien_scene")?.getattr("build")?.call1((py.import("json")?.call_method1("loads", (spec,))?,))?;
        let item = |o: &Bound<'_, PyAny>, attr: &str, i: usize| -> PyResult<f64> { o.getattr(attr)?.get_item(i)?.extract() };
        let mut out = Vec::new();
        for name in names {
            let dof: usize = m.call_method1("joint", (name,))?.getattr("dofadr")?.get_item(0)?.extract()?;
            let mj = (item(&m, "dof_armature", dof)?, item(&m, "dof_damping", dof)?, item(&m, "dof_frictionloss", dof)?);
            let (art, index): (Bound<'_, PyAny>, usize) = world.getattr("joints")?.get_item(name)?.extract()?;
            let joint = art.call_method0("get_active_joints")?.get_item(index)?;
            let mut damping = 0.0;
            for entry in world.getattr("damped")?.try_iter()? {
                let (a, d): (Bound<'_, PyAny>, Bound<'_, PyAny>) = entry?.extract()?;
                if a.is(&art) {
                    damping = d.get_item(index)?.extract()?;
                }
            }
            let drive = joint.getattr("force_limit")?.extract::<f64>()?;
            let friction = if joint.getattr("stiffness")?.extract::<f64>()? == 0.0 && drive < 1e30 { drive } else { 0.0 };
            out.push((mj, (item(&joint, "armature", 0)?, damping, friction)));
        }
        Ok(out)
    })
    .expect("both engines build the scene")
}

#[test]
fn every_joint_carries_its_own_armature_damping_and_friction_in_both_engines() {
    // Regression (issue #12): every hinge and slide carried one armature, 0.01, whatever it was;
    // the toy car's wheels were flywheels. Each joint now carries its own (docs/physics.md).
    let f32_eq = |a: f64, b: f64| (a as f32) == (b as f32);
    let mut wheels = 0;
    for id in task_ids_on("sapien") {
        let t = trial(&id);
        let joints: Vec<_> = bodies(&t).into_iter().filter_map(|b| b.joint.clone()).filter(|j| j.kind != JointKind::Free).collect();
        let names: Vec<String> = joints.iter().map(|j| j.name.clone()).collect();
        for (j, (mj, sp)) in joints.iter().zip(joint_terms(&t, &names)) {
            let want = (j.armature, j.damping, j.frictionloss);
            assert_eq!(mj, want, "{id} {}: MuJoCo's (armature, damping, frictionloss)", j.name);
            assert!(f32_eq(sp.0, want.0) && sp.1 == want.1 && f32_eq(sp.2, want.2), "{id} {}: SAPIEN {sp:?}, want {want:?}", j.name);
            if j.name.contains("_axle") {
                // A wheel's own inertia is about 1.1e-6 kg·m²: its armature is of that order, not 0.01.
                assert!(j.armature > 0.0 && j.armature <= 2e-5, "{id} {}: armature {}", j.name, j.armature);
                wheels += 1;
            } else {
                assert_eq!(j.armature, 0.0, "{id} {}: a passive part's joint adds no inertia", j.name);
            }
        }
    }
    assert!(wheels >= 4, "only {wheels} wheels checked");
}

/// The joint waypoints of the task's ideal motion from the grasp, solved once (on MuJoCo's state),
/// as rest-to-rest Ruckig segments: the motion both engines then track with the same controller.
fn planned_motion(id: &str, t: &TrialScene) -> (flowbench::grasp::GraspPlan, Vec<Segment>) {
    let cfg = config();
    let task = tasks().task(id).unwrap();
    let kin = kinematics();
    let mut mj = open(Backend::Mujoco, &t.desc, &SimConfig::default()).unwrap();
    let seed = trial_seed(cfg.run.seed, id, 0);
    let (plan, _) = plan_grasp(mj.as_mut(), t, task, kin, &cfg, &SeedRng::new(seed)).unwrap();
    let start = record_start(mj.as_ref(), t).unwrap();
    let state = part_state(mj.as_ref(), t, &start).unwrap();
    let target = grasp_pose(mj.as_ref(), &t.grasp).unwrap();
    let path = ideal_tcp_path(&target, &task.motion, task.action, &state, steps_to_follow(task, cfg.policy.plan_step));
    // The search may have chosen the grasp turned half a turn about the approach axis (a parallel
    // gripper is symmetric): follow the path in the orientation the start configuration has.
    let half_turn = nalgebra::Isometry3::rotation(Vector3::z() * std::f64::consts::PI);
    let x0 = kin.fk(&plan.q).unwrap();
    let flipped = flowbench::control::kinematics::pose_error(&x0, &(path[0] * half_turn)).1
        < flowbench::control::kinematics::pose_error(&x0, &path[0]).1;
    let path: Vec<_> = if flipped { path.iter().map(|x| x * half_turn).collect() } else { path };
    let mut q = plan.q;
    let mut segs = Vec::new();
    let mut total = 0.0;
    for x in &path[1..] {
        let sol = kin.ik_with_posture(x, &q, &plan.q, &cfg.control.ik).unwrap();
        assert!(sol.converged, "{id}: the ideal path left IK's reach");
        let seg = Segment::plan(&q, &sol.q, cfg.control.limit_scale).unwrap();
        total += seg.duration_s;
        segs.push(seg);
        q = sol.q;
        if total >= DRIVE_S {
            break;
        }
    }
    (plan, segs)
}

/// Places the trial's initial state and the grasp, then tracks the segments for `DRIVE_S`.
fn drive(engine: &mut dyn Stage, t: &TrialScene, plan: &flowbench::grasp::GraspPlan, segs: &[Segment]) -> f64 {
    let cfg = config();
    if let Some((joint, q)) = &t.initial.joint {
        engine.set_joint(joint, *q).unwrap();
    }
    execute_grasp(engine, t, plan, None, &cfg.control).unwrap();
    let t0 = engine.time();
    let mut q_last = plan.q;
    for s in segs {
        if engine.time() - t0 >= DRIVE_S {
            break;
        }
        follow(engine, s, &cfg.control).unwrap();
        q_last = s.at(s.duration_s).0;
    }
    let left = DRIVE_S - (engine.time() - t0);
    if left > 0.0 {
        hold(engine, &q_last, left, &cfg.control).unwrap();
    }
    let joint = match &t.part {
        Part::Revolute { joint, .. } | Part::Prismatic { joint, .. } => joint,
        _ => unreachable!("articulated tasks only"),
    };
    engine.joint_q(joint).unwrap()
}

#[test]
fn the_same_robot_motion_moves_a_part_the_same_in_both_engines() {
    // A door and a lid (revolute; the lid against gravity) grasped by the handle, a door pulled
    // by an open hand hooked behind the handle, and a drawer (prismatic), each driven along the
    // ideal motion for 2 s.
    let deg5 = 5f64.to_radians();
    for (id, tolerance, unit) in
        [("safe-open", deg5, "rad"), ("laptop-open", deg5, "rad"), ("fridge-open-pull", deg5, "rad"), ("drawer-open-grasp", 0.02, "m")]
    {
        let t = trial(id);
        let (plan, segs) = planned_motion(id, &t);
        let q_mj = drive(open(Backend::Mujoco, &t.desc, &SimConfig::default()).unwrap().as_mut(), &t, &plan, &segs);
        let q_sp = drive(open(Backend::Sapien, &t.desc, &SimConfig::default()).unwrap().as_mut(), &t, &plan, &segs);
        let start = t.initial.joint.as_ref().map(|(_, q)| *q).unwrap_or(0.0);
        assert!((q_mj - start).abs() > 2.0 * tolerance, "{id}: MuJoCo's part hardly moved ({start:.3} → {q_mj:.3} {unit})");
        assert!((q_mj - q_sp).abs() < tolerance, "{id}: MuJoCo {q_mj:.4} {unit}, SAPIEN {q_sp:.4} {unit} (from {start:.4})");
        println!("{id}: from {start:.4} {unit} to MuJoCo {q_mj:.4}, SAPIEN {q_sp:.4} (tolerance {tolerance:.4})");
    }
}

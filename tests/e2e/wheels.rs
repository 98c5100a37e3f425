//! The toy car's wheels roll like wheels: a kinematic box pushes the car of `toycar-push` (the
//! project's own scene) at 0.1 m/s over 10 cm; the wheels turn within 10 % of rolling (ω = v / r),
//! and once the box stops the car stops within 1 cm.
//!
//! Regression (issue #12): every hinge carried an armature of 0.01 kg·m², about 9000× a wheel's
//! own inertia. The wheels were flywheels: pushed at 0.1 m/s they turned at 2.0 rad/s instead of
//! 6.7, and the car coasted 3.75 cm after the pusher stopped.

use flowbench::control::tracking::hold;
use flowbench::scene::desc::{at, Body, Geom, Shape};
use flowbench::scene::{build_trial, Part};
use flowbench::sim::config::SimConfig;
use flowbench::sim::{open, Engine};
use flowbench::spec::seed::trial_seed;
use flowbench::spec::task::Builder;
use nalgebra::{Isometry3, Translation3, Vector3};

use crate::util::{config, kinematics, tasks};

const SPEED_MPS: f64 = 0.1;
const ACCEL_MPS2: f64 = 1.0;
const PUSH_M: f64 = 0.10;
/// How long the car is watched after the pusher stops.
const AFTER_S: f64 = 1.5;
const WHEELS: usize = 4;

/// The pusher's travel along the push at time `t` (s): up to speed at ACCEL_MPS2, then steady,
/// then an abrupt stop at PUSH_M.
fn travel(t: f64) -> f64 {
    let ramp_s = SPEED_MPS / ACCEL_MPS2;
    let s = if t < ramp_s { 0.5 * ACCEL_MPS2 * t * t } else { 0.5 * SPEED_MPS * ramp_s + SPEED_MPS * (t - ramp_s) };
    s.min(PUSH_M)
}

fn along(engine: &dyn Engine, body: &str, start: &Isometry3<f64>, forward: &Vector3<f64>) -> f64 {
    (engine.body_pose(body).unwrap().translation.vector - start.translation.vector).dot(forward)
}

fn wheels_roll_and_the_car_stops(backend: &str) {
    let cfg = config();
    let task = tasks().task("toycar-push").unwrap();
    let object = tasks().object(&task.object).unwrap();
    let Builder::ToyCar(car) = &object.builder else { panic!("toycar-push moves a toy car") };
    let mut trial = build_trial(task, object, tasks().scene(&task.scene).unwrap(), &cfg.camera, trial_seed(cfg.run.seed, "toycar-push", 0));
    let Part::Free { body: car_body, bbox, forward } = trial.part.clone() else { panic!("the car is a free body") };
    let car_pose = trial.desc.bodies.iter().find(|b| b.name == car_body).expect("the car").pose;
    let mut fwd = car_pose.rotation * forward;
    fwd.z = 0.0;
    let fwd = fwd.normalize();
    // A 2 cm box across the car's rear, 2 mm behind it, at the height of the car's body (its
    // wheels reach less far back) and clear of the table.
    let mut pusher = Body::new("pusher", car_pose * at(bbox[0].x - 0.012, 0.0, 0.035));
    pusher.kinematic = true;
    pusher.geoms.push(Geom {
        shape: Shape::Box { size: Vector3::new(0.02, 0.08, 0.02) },
        pose: at(0.0, 0.0, 0.0),
        rgba: [0.9, 0.1, 0.1, 1.0],
        friction: 0.3,
        mass_kg: 1.0,
    });
    let pusher_start = pusher.pose;
    trial.desc.bodies.push(pusher);

    let mut engine = open(backend.parse().expect("a backend"), &trial.desc, &SimConfig::default()).unwrap();
    let home = kinematics().home;
    engine.set_arm(&home).unwrap();
    // The car settles onto its wheels first.
    hold(engine.as_mut(), &home, 0.3, &cfg.control).unwrap();
    let start = engine.body_pose(&car_body).unwrap();
    let id = car_body.strip_suffix("_body").expect("the car's body is `{id}_body`");
    let axles: Vec<String> = (0..WHEELS).map(|i| format!("{id}_axle{i}")).collect();
    let dt = engine.physics_dt();
    let mut t = 0.0;
    let mut cruise: Option<(f64, Vec<f64>)> = None;
    let cruise_from_s = SPEED_MPS / ACCEL_MPS2 + 0.2;
    while travel(t) < PUSH_M {
        t += dt;
        let p = Isometry3::from_parts(Translation3::from(pusher_start.translation.vector + fwd * travel(t)), pusher_start.rotation);
        engine.move_kinematic("pusher", &p).unwrap();
        hold(engine.as_mut(), &home, dt, &cfg.control).unwrap();
        if cruise.is_none() && t >= cruise_from_s {
            cruise = Some((along(engine.as_ref(), &car_body, &start, &fwd), axles.iter().map(|a| engine.joint_q(a).unwrap()).collect()));
        }
    }
    let (x0, q0) = cruise.expect("the push reaches cruising speed");
    let left_at = along(engine.as_ref(), &car_body, &start, &fwd);
    let q1: Vec<f64> = axles.iter().map(|a| engine.joint_q(a).unwrap()).collect();
    assert!(left_at > 0.8 * PUSH_M, "{backend}: the car moved only {left_at:.4} m under a {PUSH_M} m push");
    let rolled = left_at - x0;
    for (i, (a, b)) in q0.iter().zip(&q1).enumerate() {
        let ratio = (b - a) * car.wheel_radius_m / rolled;
        println!("{backend} wheel {i}: turned {:.3} rad over {rolled:.4} m: {ratio:.3} of rolling", b - a);
        assert!((ratio - 1.0).abs() < 0.1, "{backend} wheel {i}: turned {ratio:.3} × the rolling angle (ω = v / r)");
    }
    hold(engine.as_mut(), &home, AFTER_S, &cfg.control).unwrap();
    let coasted = along(engine.as_ref(), &car_body, &start, &fwd) - left_at;
    println!("{backend}: pushed {left_at:.4} m, then coasted {coasted:.4} m");
    assert!(coasted.abs() < 0.01, "{backend}: the car coasted {coasted:.4} m after the pusher stopped");
}

on_each_backend!(a_pushed_cars_wheels_roll_and_it_stops_with_the_pusher, super::wheels_roll_and_the_car_stops);

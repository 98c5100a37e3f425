//! Builders for free objects and the cloth: a mug with a handle, a toy car on four spinning
//! wheels, and a square flex cloth. Free bodies have their origin at the bottom centre.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::articulated::Built;
use super::desc::{along, at, Body, Cloth, Geom, Joint, JointKind, Shape};
use super::{Fingers, Grasp, Part};
use crate::spec::task::{ClothSpec, GraspMode, MugSpec, ToyCarSpec};

/// Tool z down, fingers closing along the body's local y (across the object).
fn down_across_y() -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(0.0, 0.0, FRAC_PI_2) * UnitQuaternion::from_euler_angles(PI, 0.0, 0.0)
}

/// A mug: a cylinder with a C-shaped handle on its local +x side.
pub fn mug(id: &str, pose: Isometry3<f64>, spec: &MugSpec, rgba: [f64; 4], mode: GraspMode) -> Built {
    let MugSpec { radius_m: radius, height_m: height, mass_kg: mass, friction } = *spec;
    let mut b = Body::new(format!("{id}_body"), pose);
    b.joint = Some(Joint::free(format!("{id}_free")));
    b.geoms.push(Geom {
        shape: Shape::Cylinder { radius, length: height },
        pose: at(0.0, 0.0, height / 2.0),
        rgba,
        friction,
        mass_kg: mass * 0.9,
    });
    let hr = 0.006;
    let reach = 0.028;
    let (z_lo, z_hi) = (height * 0.25, height * 0.75);
    let handle_mass = mass * 0.1 / 3.0;
    let x_out = radius + reach;
    for (c, dir, len) in [
        (Point3::new(radius + reach / 2.0, 0.0, z_hi), Vector3::x(), reach),
        (Point3::new(radius + reach / 2.0, 0.0, z_lo), Vector3::x(), reach),
        (Point3::new(x_out, 0.0, height / 2.0), Vector3::z(), z_hi - z_lo),
    ] {
        b.geoms.push(Geom { shape: Shape::Capsule { radius: hr, length: len }, pose: along(c, dir), rgba, friction, mass_kg: handle_mass });
    }
    let grasp = Grasp {
        body: b.name.clone(),
        tcp_in_body: Isometry3::from_parts(Vector3::new(0.0, 0.0, height * 0.62).into(), down_across_y()),
        fingers: Fingers::Closed,
        start_opening_m: if mode == GraspMode::InHand { radius - 0.001 } else { 0.04 },
        attach: Vec::new(),
        position_only: false,
    };
    let bbox = [Point3::new(-radius, -radius, 0.0), Point3::new(x_out + hr, radius, height)];
    let part = Part::Free { body: b.name.clone(), bbox, forward: Vector3::x() };
    Built::whole(b, part, grasp)
}

/// How far the pushing hand leans back from vertical (see `toy_car`).
const PUSH_PITCH_DEG: f64 = 40.0;

/// A toy car: a box body over four wheels on free-spinning hinges; forward is local +x.
pub fn toy_car(id: &str, pose: Isometry3<f64>, spec: &ToyCarSpec, rgba: [f64; 4], mode: GraspMode) -> Built {
    let ToyCarSpec { size_m, wheel_radius_m: wheel_r, mass_kg: mass, friction } = *spec;
    let [l, w, h] = size_m;
    let wheel_w = 0.012;
    let wheel_mass = mass * 0.05;
    let mut b = Body::new(format!("{id}_body"), pose);
    b.joint = Some(Joint::free(format!("{id}_free")));
    let clearance = 0.004;
    let zc = wheel_r + clearance + h / 2.0;
    b.geoms.push(Geom { shape: Shape::Box { size: Vector3::new(l, w, h) }, pose: at(0.0, 0.0, zc), rgba, friction, mass_kg: mass * 0.7 });
    // A cabin on top, so the car reads as a car in the point cloud.
    b.geoms.push(Geom {
        shape: Shape::Box { size: Vector3::new(l * 0.5, w * 0.9, h * 0.6) },
        pose: at(-l * 0.1, 0.0, zc + h * 0.8),
        rgba: [rgba[0] * 0.7, rgba[1] * 0.7, rgba[2] * 0.7, 1.0],
        friction,
        mass_kg: mass * 0.1,
    });
    let tire = [0.08, 0.08, 0.08, 1.0];
    for (i, (sx, sy)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)].iter().enumerate() {
        let mut wheel = Body::new(format!("{id}_wheel{i}"), at(sx * l * 0.33, sy * (w / 2.0 + wheel_w / 2.0 + 0.001), wheel_r));
        wheel.joint = Some(Joint {
            name: format!("{id}_axle{i}"),
            kind: JointKind::Hinge,
            axis: Vector3::y(),
            range: [0.0, 0.0],
            damping: 0.0005,
            frictionloss: 0.0,
        });
        wheel.geoms.push(Geom {
            shape: Shape::Cylinder { radius: wheel_r, length: wheel_w },
            pose: along(Point3::origin(), Vector3::y()),
            rgba: tire,
            friction,
            mass_kg: wheel_mass,
        });
        b.children.push(wheel);
    }
    let tcp = match mode {
        // Closed fingers just behind the rear bumper, at the body's height.
        GraspMode::Behind => Vector3::new(-l / 2.0 - 0.022, 0.0, zc),
        _ => Vector3::new(0.0, 0.0, zc + 0.005),
    };
    let start_opening_m = match mode {
        GraspMode::Behind => 0.0,
        GraspMode::InHand => w / 2.0 - 0.001,
        _ => 0.04,
    };
    // Pushing, the hand leans back towards the robot (and the camera, which looks down at about
    // 50° from behind it) by PUSH_PITCH_DEG: the approach axis then roughly follows the line of
    // sight, so the hand stays in the shadow of its own fingertips instead of standing over the
    // car. The fingers close across the car (tool x along its y), so the hand's thin side faces
    // the view. Columns: tool x = y, tool y = (cos θ, 0, sin θ), tool z = (sin θ, 0, −cos θ).
    let rot = if mode == GraspMode::Behind {
        let th = PUSH_PITCH_DEG.to_radians();
        let m = nalgebra::Matrix3::new(0.0, th.cos(), th.sin(), 1.0, 0.0, 0.0, 0.0, th.sin(), -th.cos());
        UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m))
    } else {
        down_across_y()
    };
    let grasp = Grasp {
        body: b.name.clone(),
        tcp_in_body: Isometry3::from_parts(tcp.into(), rot),
        fingers: Fingers::Closed,
        start_opening_m,
        attach: Vec::new(),
        position_only: false,
    };
    let bbox = [Point3::new(-l / 2.0, -w / 2.0 - wheel_w, 0.0), Point3::new(l / 2.0, w / 2.0 + wheel_w, zc + h * 1.1)];
    let part = Part::Free { body: b.name.clone(), bbox, forward: Vector3::x() };
    Built::whole(b, part, grasp)
}

/// The cloth lies flat at `pose`; its near edge (local −x, towards the robot) is the grasped one.
/// The assisted grasp attaches the middle three vertices of that edge.
pub fn cloth(id: &str, pose: Isometry3<f64>, spec: &ClothSpec, rgba: [f64; 4]) -> (Cloth, Part, Grasp) {
    let ClothSpec { count, spacing_m: spacing, mass_kg: mass, young, thickness_m: thickness } = *spec;
    let mid = count / 2;
    let near_edge: Vec<u32> = (0..count).collect();
    let far_edge: Vec<u32> = (0..count).map(|j| (count - 1) * count + j).collect();
    let attachable: Vec<u32> = vec![mid - 1, mid, mid + 1];
    let cloth = Cloth {
        name: id.to_string(),
        pose,
        count,
        spacing_m: spacing,
        mass_kg: mass,
        young,
        thickness_m: thickness,
        rgba,
        attachable: attachable.clone(),
    };
    // 2 cm above the middle near-edge vertex, so the fingertips clear the table. Vertex bodies
    // only translate, so the offset and the rotation are taken in the world (position_only).
    let grasp = Grasp {
        body: cloth.vertex_body(mid),
        tcp_in_body: Isometry3::from_parts(Vector3::new(0.0, 0.0, 0.02).into(), pose.rotation * down_across_y()),
        fingers: Fingers::Closed,
        start_opening_m: 0.0,
        attach: attachable.iter().map(|&v| cloth.vertex_body(v)).collect(),
        position_only: true,
    };
    (cloth, Part::Cloth { near_edge, far_edge }, grasp)
}

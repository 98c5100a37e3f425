//! Builders for free objects and the cloth: a mug with a handle, a toy car on four spinning
//! wheels, and a square flex cloth. Free bodies have their origin at the bottom centre.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::articulated::Built;
use super::desc::{along, at, Body, Cloth, Geom, Joint, JointKind, Shape};
use super::{Fingers, Grasp, Part, PAD_INSET_M, PALM_BEHIND_TCP_M, PALM_CLEARANCE_M};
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
        // As high as the palm allows: at 0.62 of the height the palm started 5 mm inside the rim
        // and pushed a held mug down 5 mm during the grasp phase (issue #12).
        tcp_in_body: Isometry3::from_parts(Vector3::new(0.0, 0.0, height - PALM_BEHIND_TCP_M + PALM_CLEARANCE_M).into(), down_across_y()),
        fingers: Fingers::Closed,
        // In hand, the pads start on the mug's surface, not inside it.
        start_opening_m: if mode == GraspMode::InHand { radius + PAD_INSET_M } else { 0.04 },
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
    let ToyCarSpec { size_m, wheel_radius_m: wheel_r, mass_kg: mass, friction, wheel_armature_kgm2, axle_frictionloss_nm } = *spec;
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
            // Dry axle friction stops the car; viscous damping would brake it harder the faster
            // it is pushed and still let it creep (docs/physics.md).
            damping: 0.0,
            frictionloss: axle_frictionloss_nm,
            armature: wheel_armature_kgm2,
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
    let cabin_top = zc + h * 0.8 + h * 0.3;
    let tcp = match mode {
        // Closed fingers just behind the rear bumper, at the body's height.
        GraspMode::Behind => Vector3::new(-l / 2.0 - 0.022, 0.0, zc),
        // From above, the palm clear of the cabin (at zc + 5 mm it started 2.5 mm inside it).
        _ => Vector3::new(0.0, 0.0, cabin_top - PALM_BEHIND_TCP_M + PALM_CLEARANCE_M),
    };
    let start_opening_m = match mode {
        GraspMode::Behind => 0.0,
        // The pads start on the car's sides, not inside them: 2 mm in, PhysX pushed the fingers
        // apart while the car fell free (issue #12).
        GraspMode::InHand => w / 2.0 + PAD_INSET_M,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::desc::Shape;

    /// The highest point of a body's geoms, in its frame.
    fn top(b: &Body) -> f64 {
        b.geoms
            .iter()
            .map(|g| {
                let half = match g.shape {
                    Shape::Box { size } => size.z / 2.0,
                    Shape::Cylinder { length, .. } | Shape::Capsule { length, .. } if g.pose.rotation.angle() < 1e-9 => length / 2.0,
                    Shape::Capsule { radius, .. } | Shape::Cylinder { radius, .. } | Shape::Sphere { radius } => radius,
                };
                g.pose.translation.vector.z + half
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn car_spec() -> ToyCarSpec {
        ToyCarSpec {
            size_m: [0.12, 0.06, 0.035],
            wheel_radius_m: 0.015,
            mass_kg: 0.2,
            friction: 1.0,
            wheel_armature_kgm2: 1e-5,
            axle_frictionloss_nm: 1.2e-3,
        }
    }

    #[test]
    fn grasps_from_above_keep_the_palm_clear_of_the_object() {
        // Regression (issue #12): the palm started 5 mm inside a held mug's rim and 2.5 mm inside
        // the car's cabin, and pushed the object down during the grasp phase.
        let mug_spec = MugSpec { radius_m: 0.033, height_m: 0.095, mass_kg: 0.28, friction: 1.0 };
        for mode in [GraspMode::InHand, GraspMode::BodyClosed] {
            for built in [
                mug("m", Isometry3::identity(), &mug_spec, [1.0; 4], mode),
                toy_car("c", Isometry3::identity(), &car_spec(), [1.0; 4], mode),
            ] {
                let palm = built.grasp.tcp_in_body * Point3::new(0.0, 0.0, -PALM_BEHIND_TCP_M);
                let t = top(&built.root);
                assert!(palm.z >= t + PALM_CLEARANCE_M - 1e-12, "{}: palm at {:.4} m, object top at {t:.4} m", built.root.name, palm.z);
                // The pads still close on the body's sides, below its top.
                assert!(built.grasp.tcp_in_body.translation.vector.z < t - 0.01);
            }
        }
    }

    #[test]
    fn in_hand_pads_start_on_the_surface() {
        let built = toy_car("c", Isometry3::identity(), &car_spec(), [1.0; 4], GraspMode::InHand);
        assert!((built.grasp.start_opening_m - PAD_INSET_M - 0.03).abs() < 1e-12);
    }
}

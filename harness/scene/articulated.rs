//! Builders for articulated objects: a box body with a hinged door (safe, refrigerator), a hinged
//! lid (box, laptop), or a drawer (cabinet). Each part's joint coordinate is 0 when closed and grows
//! as it opens.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::desc::{along, at, Body, Geom, Joint, JointKind, Shape};
use super::{Fingers, Grasp, Part};
use crate::spec::task::{DrawerSpec, GraspMode, HandleSpec, HingedDoorSpec, HingedLidSpec};

const PANEL_MASS_KG: f64 = 4.0;
/// Doors, lids and drawers have no motor behind their joint, so nothing but the part itself turns
/// with it: its inertia comes from its geoms, and the joint adds none (docs/physics.md).
const PART_ARMATURE: f64 = 0.0;
/// How far a closed grasp on the drawer's handle leans back from vertical (see `handle_grasp`).
const DRAWER_LEAN_DEG: f64 = 40.0;

fn panel(size: [f64; 3], center: [f64; 3], rgba: [f64; 4], mass_kg: f64) -> Geom {
    Geom {
        shape: Shape::Box { size: Vector3::new(size[0], size[1], size[2]) },
        pose: at(center[0], center[1], center[2]),
        rgba,
        friction: 0.8,
        mass_kg,
    }
}

/// The hollow shell open at its front (−x) face: back, sides, top and bottom panels.
fn shell(d: f64, w: f64, h: f64, wall: f64, rgba: [f64; 4], open_top: bool) -> Vec<Geom> {
    let m = PANEL_MASS_KG / 5.0;
    let mut g = vec![
        panel([wall, w, h], [d - wall / 2.0, 0.0, h / 2.0], rgba, m),
        panel([d, wall, h], [d / 2.0, w / 2.0 - wall / 2.0, h / 2.0], rgba, m),
        panel([d, wall, h], [d / 2.0, -w / 2.0 + wall / 2.0, h / 2.0], rgba, m),
        panel([d, w, wall], [d / 2.0, 0.0, wall / 2.0], rgba, m),
    ];
    if !open_top {
        g.push(panel([d, w, wall], [d / 2.0, 0.0, h - wall / 2.0], rgba, m));
    }
    g
}

/// A bar handle along `dir` at `center`, with two posts of length `standoff` back along `back`.
fn handle(h: &HandleSpec, center: Point3<f64>, dir: Vector3<f64>, back: Vector3<f64>) -> Vec<Geom> {
    let rgba = [0.75, 0.75, 0.78, 1.0];
    let bar = Geom {
        shape: Shape::Capsule { radius: h.radius_m, length: h.length_m },
        pose: along(center, dir),
        rgba,
        friction: 1.0,
        mass_kg: 0.05,
    };
    let mut out = vec![bar];
    for s in [-1.0, 1.0] {
        let end = center + dir * (s * (h.length_m / 2.0 - h.radius_m));
        let post_center = end + back * (h.standoff_m / 2.0);
        out.push(Geom {
            shape: Shape::Cylinder { radius: h.radius_m * 0.7, length: h.standoff_m },
            pose: along(post_center, back),
            rgba,
            friction: 1.0,
            mass_kg: 0.01,
        });
    }
    out
}

/// The TCP pose for a handle whose bar runs along `bar_dir`, approached from above with the
/// fingers closing across the bar. For a hook (open gripper) the TCP sits so that the finger on
/// the part's side is between the bar and the part's face.
///
/// `lean` (rad) tilts a closed grasp's hand back about the bar (a bar along the part's y, on a
/// face towards −x): the fingers still close across the bar, while the hand's long side, which
/// runs along the closing direction, rises clear of the part's top edge above the handle, and the
/// approach axis comes closer to the camera's line of sight from behind the robot.
fn handle_grasp(body: &str, bar: Point3<f64>, yaw: f64, toward_face: Vector3<f64>, h: &HandleSpec, mode: GraspMode, lean: f64) -> Grasp {
    // Tool z down, tool x (finger closing) horizontal at `yaw`.
    let mut rot = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw) * UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
    if lean != 0.0 {
        rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -lean) * rot;
    }
    // The middle of the gap between the bar and the part's face.
    let finger_at = h.radius_m + (h.standoff_m - h.radius_m) / 2.0;
    let (offset, fingers, start_opening_m) = match mode {
        GraspMode::HandleHook => {
            // Open fingers are 4 cm either side of the TCP along the tool's x axis (tilted by any
            // lean); put the face-side finger in the middle of the gap, at the bar's height.
            let mut closing = rot * Vector3::x();
            if closing.dot(&toward_face) < 0.0 {
                closing = -closing;
            }
            (toward_face * finger_at - closing * 0.04, Fingers::Open, 0.04)
        }
        // Closing on the bar, the fingers start only as wide open as the gap allows: fully open
        // (4 cm) the face-side finger would start inside the part's face (a 4.5 cm standoff) and
        // push a light lid open as the contact resolves, i.e. the grasp phase would do the task.
        _ => (Vector3::zeros(), Fingers::Closed, finger_at.min(0.04)),
    };
    Grasp {
        body: body.to_string(),
        tcp_in_body: Isometry3::from_parts((bar + offset).coords.into(), rot),
        fingers,
        start_opening_m,
        attach: Vec::new(),
        position_only: false,
    }
}

pub struct Built {
    pub root: Body,
    pub part: Part,
    pub grasp: Grasp,
    /// The bodies that are the instructed object (what segmentation would call "the laptop"):
    /// every body of `root` but a riser it stands on.
    pub object_bodies: Vec<String>,
}

impl Built {
    /// A built object whose every body is the object itself.
    pub fn whole(root: Body, part: Part, grasp: Grasp) -> Self {
        let object_bodies = root.names();
        Self { root, part, grasp, object_bodies }
    }
}

/// A box body with a door on its front face, hinged on a vertical edge; the door swings towards
/// the robot. The object frame is at the middle of the front bottom edge.
pub fn hinged_door(id: &str, pose: Isometry3<f64>, spec: &HingedDoorSpec, rgba: [f64; 4], mode: GraspMode) -> Built {
    let HingedDoorSpec { size_m, wall_m: wall, hinge_side, door_mass_kg: door_mass, limit_deg, damping, frictionloss, handle: ref h } =
        *spec;
    let [d, w, hh] = size_m;
    let s = hinge_side.sign();
    let t = wall;
    let mut root = Body::new(format!("{id}_body"), pose);
    root.geoms = shell(d, w, hh, wall, rgba, false);
    // The hinge runs along the door's outer front edge, 2 mm clear of the shell, so the door
    // swings out without sweeping through the side wall.
    let gap = 0.002;
    let mut door = Body::new(format!("{id}_door"), at(-t - gap, s * w / 2.0, 0.0));
    door.joint = Some(Joint {
        name: format!("{id}_hinge"),
        kind: JointKind::Hinge,
        // Opening swings the free edge towards −x (the robot).
        axis: Vector3::new(0.0, 0.0, -s),
        range: [limit_deg[0].to_radians(), limit_deg[1].to_radians()],
        damping,
        frictionloss,
        armature: PART_ARMATURE,
    });
    let door_rgba = [rgba[0] * 0.85, rgba[1] * 0.85, rgba[2] * 0.85, 1.0];
    door.geoms.push(panel([t, w - 0.004, hh - 0.004], [t / 2.0, -s * w / 2.0, hh / 2.0], door_rgba, door_mass));
    let bar = Point3::new(-h.standoff_m, -s * (w - h.from_free_edge_m), hh - h.from_top_m);
    door.geoms.extend(handle(h, bar, Vector3::y(), Vector3::x()));
    let grasp = handle_grasp(&door.name, bar, 0.0, Vector3::x(), h, mode, 0.0);
    let part = Part::Revolute {
        body: door.name.clone(),
        joint: format!("{id}_hinge"),
        limit: [limit_deg[0].to_radians(), limit_deg[1].to_radians()],
    };
    root.children.push(door);
    Built::whole(root, part, grasp)
}

/// A box body with a lid on top hinged along its side edge (the axis points away from the robot),
/// standing on an optional riser. The lid's free edge swings up and over.
pub fn hinged_lid(id: &str, pose: Isometry3<f64>, spec: &HingedLidSpec, rgba: [f64; 4], mode: GraspMode) -> Built {
    let HingedLidSpec {
        size_m,
        wall_m: wall,
        lid_thickness_m: lid_t,
        hinge_side,
        lid_mass_kg: lid_mass,
        stand_m: stand,
        limit_deg,
        damping,
        frictionloss,
        handle: ref h,
    } = *spec;
    let [d, w, hh] = size_m;
    let s = hinge_side.sign();
    let mut root = Body::new(format!("{id}_stand"), pose);
    if stand > 0.0 {
        root.geoms.push(panel([d, w, stand], [d / 2.0, 0.0, stand / 2.0], [0.25, 0.25, 0.27, 1.0], 1.0));
    }
    let mut base = Body::new(format!("{id}_base"), at(0.0, 0.0, stand));
    base.geoms = if hh > 2.0 * wall {
        shell_closed_front(d, w, hh, wall, rgba)
    } else {
        vec![panel([d, w, hh], [d / 2.0, 0.0, hh / 2.0], rgba, 0.8)]
    };
    let mut lid = Body::new(format!("{id}_lid"), at(d / 2.0, s * w / 2.0, stand + hh));
    lid.joint = Some(Joint {
        name: format!("{id}_hinge"),
        kind: JointKind::Hinge,
        // Opening lifts the free edge (at −s·w) upwards.
        axis: Vector3::new(-s, 0.0, 0.0),
        range: [limit_deg[0].to_radians(), limit_deg[1].to_radians()],
        damping,
        frictionloss,
        armature: PART_ARMATURE,
    });
    let lid_rgba = [rgba[0] * 0.8, rgba[1] * 0.8, rgba[2] * 0.8, 1.0];
    lid.geoms.push(panel([d, w, lid_t], [0.0, -s * w / 2.0, lid_t / 2.0 + 0.001], lid_rgba, lid_mass));
    let bar = Point3::new(0.0, -s * (w + h.standoff_m), lid_t / 2.0 + 0.001);
    lid.geoms.extend(handle(h, bar, Vector3::x(), Vector3::y() * s));
    let grasp = handle_grasp(&lid.name, bar, std::f64::consts::FRAC_PI_2, Vector3::y() * s, h, mode, 0.0);
    let part = Part::Revolute {
        body: lid.name.clone(),
        joint: format!("{id}_hinge"),
        limit: [limit_deg[0].to_radians(), limit_deg[1].to_radians()],
    };
    // The riser is furniture, not the object: the flow model's query points come from the object.
    let object_bodies = vec![base.name.clone(), lid.name.clone()];
    root.children.push(base);
    root.children.push(lid);
    Built { root, part, grasp, object_bodies }
}

/// A box open at the top, closed on all sides (a lidded box's body).
fn shell_closed_front(d: f64, w: f64, h: f64, wall: f64, rgba: [f64; 4]) -> Vec<Geom> {
    let mut g = shell(d, w, h, wall, rgba, true);
    g.push(panel([wall, w, h], [wall / 2.0, 0.0, h / 2.0], rgba, PANEL_MASS_KG / 5.0));
    g
}

/// A cabinet with one drawer that slides out towards the robot.
pub fn drawer(id: &str, pose: Isometry3<f64>, spec: &DrawerSpec, rgba: [f64; 4], mode: GraspMode) -> Built {
    let DrawerSpec { size_m, wall_m: wall, travel_m: travel, drawer_mass_kg: mass, damping, frictionloss, handle: ref h } = *spec;
    let [d, w, hh] = size_m;
    let mut root = Body::new(format!("{id}_body"), pose);
    root.geoms = shell(d, w, hh, wall, rgba, false);
    let (iw, ih, id_) = (w - 2.0 * wall - 0.006, hh - 2.0 * wall - 0.006, d - wall - 0.01);
    let mut dr = Body::new(format!("{id}_drawer"), at(0.0, 0.0, wall + 0.003));
    dr.joint = Some(Joint {
        name: format!("{id}_slide"),
        kind: JointKind::Slide,
        axis: -Vector3::x(),
        range: [0.0, travel],
        damping,
        frictionloss,
        armature: PART_ARMATURE,
    });
    let front_rgba = [rgba[0] * 0.85, rgba[1] * 0.85, rgba[2] * 0.85, 1.0];
    let t = wall;
    let m = mass / 5.0;
    dr.geoms = vec![
        panel([t, w - 0.004, ih + 0.004], [-t / 2.0, 0.0, ih / 2.0], front_rgba, m),
        panel([id_, iw, 0.008], [id_ / 2.0, 0.0, 0.004], front_rgba, m),
        panel([id_, 0.008, ih * 0.6], [id_ / 2.0, iw / 2.0 - 0.004, ih * 0.3], front_rgba, m),
        panel([id_, 0.008, ih * 0.6], [id_ / 2.0, -iw / 2.0 + 0.004, ih * 0.3], front_rgba, m),
        panel([0.008, iw, ih * 0.6], [id_ - 0.004, 0.0, ih * 0.3], front_rgba, m),
    ];
    let bar = Point3::new(-t - h.standoff_m, 0.0, ih - h.from_top_m);
    dr.geoms.extend(handle(h, bar, Vector3::y(), Vector3::x()));
    // Straight down, the hand's long side (along x, across the bar) would rest on the cabinet's top
    // front edge, 6 cm above the handle, and the fingers would not reach the bar.
    let grasp = handle_grasp(&dr.name, bar, 0.0, Vector3::x(), h, mode, DRAWER_LEAN_DEG.to_radians());
    let part = Part::Prismatic { body: dr.name.clone(), joint: format!("{id}_slide"), travel };
    root.children.push(dr);
    Built::whole(root, part, grasp)
}

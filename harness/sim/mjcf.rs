//! Writes the engine-neutral scene description as an MJCF fragment (objects, camera, cloth and its
//! assisted-grasp constraints), to be merged with robosuite's Panda by `envs/mujoco_scene.py`.

use std::fmt::Write;

use nalgebra::{Isometry3, UnitQuaternion};

use crate::scene::desc::{Body, Cloth, Geom, JointKind, SceneDesc, Shape, FLOOR_Z, LIGHTS};

/// The hand body that the cloth's assisted grasp attaches vertices to.
pub const HAND_BODY: &str = "gripper0_eef";

/// Numbers at full precision (the shortest text that reads back as the same f64): the other
/// engine takes the scene description's numbers as they are, and joint limits and masses must be
/// the same in both, not rounded in one.
fn v3(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(" ")
}

fn quat(q: &UnitQuaternion<f64>) -> String {
    v3(&[q.w, q.i, q.j, q.k])
}

fn pose_attrs(p: &Isometry3<f64>) -> String {
    format!("pos=\"{}\" quat=\"{}\"", v3(p.translation.vector.as_slice()), quat(&p.rotation))
}

fn geom_xml(out: &mut String, g: &Geom, name: &str) {
    let (kind, size) = match &g.shape {
        Shape::Box { size } => ("box", v3(&[size.x / 2.0, size.y / 2.0, size.z / 2.0])),
        Shape::Cylinder { radius, length } => ("cylinder", v3(&[*radius, length / 2.0])),
        Shape::Capsule { radius, length } => ("capsule", v3(&[*radius, length / 2.0])),
        Shape::Sphere { radius } => ("sphere", v3(&[*radius])),
    };
    let mass = if g.mass_kg > 0.0 { format!(" mass=\"{}\"", g.mass_kg) } else { String::new() };
    // condim 4 adds torsional friction, which holds grasped objects against twisting.
    let _ = writeln!(
        out,
        "<geom name=\"{name}\" type=\"{kind}\" size=\"{size}\" {} rgba=\"{}\" friction=\"{} 0.005 0.0001\" condim=\"4\" group=\"0\"{mass}/>",
        pose_attrs(&g.pose),
        v3(&g.rgba),
        g.friction
    );
}

fn body_xml(out: &mut String, b: &Body) {
    let mocap = if b.kinematic { " mocap=\"true\"" } else { "" };
    let _ = writeln!(out, "<body name=\"{}\" {}{mocap}>", b.name, pose_attrs(&b.pose));
    if let Some(j) = &b.joint {
        match j.kind {
            JointKind::Free => {
                let _ = writeln!(out, "<freejoint name=\"{}\"/>", j.name);
            }
            JointKind::Hinge | JointKind::Slide => {
                let kind = if j.kind == JointKind::Hinge { "hinge" } else { "slide" };
                let limited = j.range[1] > j.range[0];
                let range = if limited { format!(" range=\"{}\" limited=\"true\"", v3(&j.range)) } else { " limited=\"false\"".into() };
                let _ = writeln!(
                    out,
                    "<joint name=\"{}\" type=\"{kind}\" axis=\"{}\" pos=\"0 0 0\"{range} damping=\"{}\" frictionloss=\"{}\" armature=\"{}\"/>",
                    j.name,
                    v3(j.axis.as_slice()),
                    j.damping,
                    j.frictionloss,
                    j.armature
                );
            }
        }
    }
    for (i, g) in b.geoms.iter().enumerate() {
        geom_xml(out, g, &format!("{}_g{i}", b.name));
    }
    for c in &b.children {
        body_xml(out, c);
    }
    let _ = writeln!(out, "</body>");
}

fn cloth_xml(out: &mut String, c: &Cloth) {
    let n = c.count;
    let _ = writeln!(
        out,
        "<flexcomp name=\"{}\" type=\"grid\" count=\"{n} {n} 1\" spacing=\"{s} {s} {s}\" {} radius=\"0.004\" mass=\"{}\" dim=\"2\" rgba=\"{}\">",
        c.name,
        pose_attrs(&(Isometry3::translation(0.0, 0.0, 0.005) * c.pose)),
        c.mass_kg,
        v3(&c.rgba),
        s = c.spacing_m,
    );
    let _ = writeln!(out, "<edge equality=\"true\"/>");
    let _ = writeln!(out, "<elasticity young=\"{}\" poisson=\"0\" thickness=\"{}\" elastic2d=\"bend\"/>", c.young, c.thickness_m);
    // priority 1: the cloth's condim 3 wins over the table's condim 4 (torsional friction
    // means nothing at a cloth element), one row fewer per contact.
    let _ = writeln!(out, "<contact selfcollide=\"none\" condim=\"3\" priority=\"1\" solref=\"0.01 1\"/>");
    let _ = writeln!(out, "</flexcomp>");
}

/// The objects fragment: a `<mujoco>` document with worldbody and equality sections.
pub fn scene_fragment(scene: &SceneDesc) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "<mujoco model=\"flowbench\">");
    let _ = writeln!(out, "<worldbody>");
    for l in LIGHTS {
        let _ = writeln!(
            out,
            "<light name=\"{}\" pos=\"{}\" dir=\"{}\" directional=\"true\" castshadow=\"false\" diffuse=\"{d} {d} {d}\"/>",
            l.name,
            v3(&l.pos),
            v3(&l.dir),
            d = l.diffuse
        );
    }
    let _ = writeln!(
        out,
        "<geom name=\"floor\" type=\"plane\" pos=\"0 0 {FLOOR_Z}\" size=\"4 4 0.1\" rgba=\"{} 1\" group=\"0\"/>",
        v3(&scene.floor_rgb)
    );
    // MuJoCo cameras look along their −z with y up: x = optical x, y = −optical y.
    let r = scene.camera.pose_optical.rotation.to_rotation_matrix();
    let (x, y) = (r.matrix().column(0).into_owned(), -r.matrix().column(1).into_owned());
    let _ = writeln!(
        out,
        "<camera name=\"{}\" pos=\"{}\" xyaxes=\"{} {}\" fovy=\"{}\"/>",
        scene.camera.name,
        v3(scene.camera.pose_optical.translation.vector.as_slice()),
        v3(x.as_slice()),
        v3(y.as_slice()),
        scene.camera.fovy_deg
    );
    for b in &scene.bodies {
        body_xml(&mut out, b);
    }
    if let Some(c) = &scene.cloth {
        cloth_xml(&mut out, c);
    }
    let _ = writeln!(out, "</worldbody>");
    let _ = writeln!(out, "<equality>");
    if let Some(c) = &scene.cloth {
        for v in &c.attachable {
            let _ = writeln!(
                out,
                "<connect name=\"attach_{v}\" body1=\"{HAND_BODY}\" body2=\"{}\" anchor=\"0 0 0\" active=\"false\" solref=\"0.005 1\"/>",
                c.vertex_body(*v)
            );
        }
    }
    let _ = writeln!(out, "</equality>");
    let _ = writeln!(out, "</mujoco>");
    out
}

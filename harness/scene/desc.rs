//! The engine-neutral scene description that object builders produce and engines load.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// A primitive collision + visual shape. Sizes are full extents for boxes, (radius, full length)
/// for cylinders and capsules, and (radius) for spheres.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Box { size: Vector3<f64> },
    Cylinder { radius: f64, length: f64 },
    Capsule { radius: f64, length: f64 },
    Sphere { radius: f64 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Geom {
    pub shape: Shape,
    /// Pose in the body frame; cylinders and capsules lie along the local z axis.
    pub pose: Isometry3<f64>,
    pub rgba: [f64; 4],
    pub friction: f64,
    /// Mass of this geom; the body's inertia comes from its geoms.
    pub mass_kg: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub enum JointKind {
    /// About `axis` through the body origin; range in radians.
    Hinge,
    /// Along `axis`; range in metres.
    Slide,
    /// A free body (6 DoF).
    Free,
}

/// The floor, below the table, in the robot base frame (only the camera sees it).
pub const FLOOR_Z: f64 = -0.75;

/// A directional light: the direction it shines in (world frame) and its diffuse intensity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    pub name: &'static str,
    pub pos: [f64; 3],
    pub dir: [f64; 3],
    pub diffuse: f64,
}

/// The scene's lights, the same in every engine: a key light from above and a weaker fill.
pub const LIGHTS: [Light; 2] = [
    Light { name: "key", pos: [0.3, -0.4, 2.5], dir: [0.1, 0.2, -1.0], diffuse: 0.7 },
    Light { name: "fill", pos: [-0.5, 0.5, 2.0], dir: [0.3, -0.2, -1.0], diffuse: 0.3 },
];

#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// In the body frame.
    pub axis: Vector3<f64>,
    pub range: [f64; 2],
    pub damping: f64,
    pub frictionloss: f64,
    /// Inertia added on the joint's own coordinate (kg·m² for a hinge, kg for a slide), in every
    /// engine: a motor's rotor reflected through its gearing. Set per joint at physical scale
    /// (docs/physics.md); a passive part's own inertia comes from its geoms, not from here.
    pub armature: f64,
}

impl Joint {
    /// A free joint (6 DoF): the body moves only by contact and gravity.
    pub fn free(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            kind: JointKind::Free,
            axis: Vector3::z(),
            range: [0.0, 0.0],
            damping: 0.0,
            frictionloss: 0.0,
            armature: 0.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub name: String,
    /// Pose relative to the parent body (the world for top-level bodies).
    pub pose: Isometry3<f64>,
    pub joint: Option<Joint>,
    pub geoms: Vec<Geom>,
    pub children: Vec<Body>,
    /// A top-level body without a joint that the harness moves (`Stage::move_kinematic`) and
    /// physics does not: a mocap body in MuJoCo, a kinematic actor in SAPIEN. Contacts push other
    /// bodies out of its way, and nothing pushes it back (a test's pusher).
    pub kinematic: bool,
}

impl Body {
    pub fn new(name: impl Into<String>, pose: Isometry3<f64>) -> Self {
        Self { name: name.into(), pose, joint: None, geoms: Vec::new(), children: Vec::new(), kinematic: false }
    }

    /// Every body name in this subtree, depth first.
    pub fn names(&self) -> Vec<String> {
        let mut out = vec![self.name.clone()];
        for c in &self.children {
            out.extend(c.names());
        }
        out
    }
}

/// A square cloth as a flex grid, vertices named `{name}_{i*count + j}` with local
/// x = (i − (count−1)/2)·spacing and y = (j − (count−1)/2)·spacing (MuJoCo's flexcomp order).
#[derive(Debug, Clone, PartialEq)]
pub struct Cloth {
    pub name: String,
    pub pose: Isometry3<f64>,
    pub count: u32,
    pub spacing_m: f64,
    pub mass_kg: f64,
    pub young: f64,
    pub thickness_m: f64,
    pub rgba: [f64; 4],
    /// Vertices that the assisted grasp can attach to the gripper (inactive at the start).
    pub attachable: Vec<u32>,
}

impl Cloth {
    pub fn vertex_body(&self, index: u32) -> String {
        format!("{}_{}", self.name, index)
    }
}

/// The pinhole camera, as a pose of its OpenCV optical frame in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub name: String,
    pub pose_optical: Isometry3<f64>,
    pub width: usize,
    pub height: usize,
    pub fovy_deg: f64,
}

/// Everything an engine needs to build one trial's world (the robot comes from the engine's own
/// Panda assets).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneDesc {
    pub bodies: Vec<Body>,
    pub cloth: Option<Cloth>,
    pub camera: Camera,
    pub floor_rgb: [f64; 3],
}

/// A pose from a position and a rotation about z (yaw, radians).
pub fn pose_xyz_yaw(x: f64, y: f64, z: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(0.0, 0.0, yaw))
}

pub fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::translation(x, y, z)
}

/// A pose whose local z axis points along `dir` (for cylinders and capsules).
pub fn along(center: Point3<f64>, dir: Vector3<f64>) -> Isometry3<f64> {
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &dir)
        .unwrap_or_else(|| UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0));
    Isometry3::from_parts(Translation3::from(center.coords), rot)
}

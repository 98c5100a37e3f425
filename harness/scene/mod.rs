//! Scenes: object builders (one per kind of object) that turn a task and a trial seed into an
//! engine-neutral scene description, plus what the episode needs to know about the moving part.

pub mod articulated;
pub mod config;
pub mod desc;
pub mod free;
pub mod hand_proxy;
pub mod inertia;
pub mod layout;
pub mod motion;

use nalgebra::{Isometry3, Point3, Vector3};

pub use desc::SceneDesc;
pub use layout::{build_trial, build_trial_from, draw_trial, extreme_draws, TrialDraw};

/// robosuite's Panda finger pads stand this far inside the finger joint's opening: at an opening
/// of o (metres per finger) their faces are o − PAD_INSET_M from the TCP.
pub const PAD_INSET_M: f64 = 0.001;

/// robosuite's Panda hand: the underside of its palm stands this far behind the TCP along the
/// approach axis (its collision mesh, measured in the compiled model). A grasp from above must
/// keep the palm clear of the object's top, or the palm starts inside it and pushes it away.
pub const PALM_BEHIND_TCP_M: f64 = 0.031;
/// How far above an object's top a grasp from above keeps the palm.
pub const PALM_CLEARANCE_M: f64 = 0.003;

/// How the fingers are set when the grasp phase ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fingers {
    Open,
    Closed,
}

/// The part of the task object that the task moves, as the judge and the oracle see it.
#[derive(Debug, Clone, PartialEq)]
pub enum Part {
    /// A hinge whose coordinate is 0 when closed and grows when opening (radians).
    Revolute { body: String, joint: String, limit: [f64; 2] },
    /// A slide whose coordinate is 0 when closed and grows when opening (metres).
    Prismatic { body: String, joint: String, travel: f64 },
    /// A free body; `bbox` is its local bounding box, `forward` its local forward axis.
    Free { body: String, bbox: [Point3<f64>; 2], forward: Vector3<f64> },
    /// The cloth: the vertices of the grasped (near) edge and of the far edge.
    Cloth { near_edge: Vec<u32>, far_edge: Vec<u32> },
}

/// Where the grasp phase puts the TCP: a pose relative to a body of the task object, read from
/// the engine after the reset (privileged state, standing in for the paper's manual placement).
#[derive(Debug, Clone, PartialEq)]
pub struct Grasp {
    pub body: String,
    pub tcp_in_body: Isometry3<f64>,
    pub fingers: Fingers,
    /// The finger opening (metres per finger) the arm is placed with, before `fingers` acts:
    /// open around a handle or body, touching a held object, shut for pushing.
    pub start_opening_m: f64,
    /// Cloth only: the vertex bodies attached to the hand by the assisted grasp.
    pub attach: Vec<String>,
    /// The body only translates (a cloth vertex): offset and rotation are in the world frame.
    pub position_only: bool,
}

/// The task object's state at the start of a trial.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialState {
    /// An articulated part's joint and its starting coordinate.
    pub joint: Option<(String, f64)>,
    /// putdown: the object starts in the hand at this height of its bottom above the table.
    pub held_height_m: Option<f64>,
}

/// One trial's scene and the facts about it that the episode loop uses.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialScene {
    pub desc: SceneDesc,
    /// Bodies of the task object: the segments a query point may come from (the paper segments
    /// the instructed object).
    pub object_bodies: Vec<String>,
    /// Bodies (or the cloth) that the task moves: the oracle's flow is non-zero only on these.
    pub moving_bodies: Vec<String>,
    pub part: Part,
    pub grasp: Grasp,
    pub initial: InitialState,
}

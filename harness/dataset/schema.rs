//! What one exported clip holds, and the codes its labels use (docs/dataset.md). A clip is one
//! state of a task's scene as the closed loop would meet it: the scene cloud, the candidate query
//! points on the active object, and their true positions over the next T flow steps, all in the
//! clip's camera optical frame (OpenCV: x right, y down, z forward), metres.

/// Bumped whenever a shard's arrays or the manifest change meaning; `score` refuses others.
pub const SCHEMA_VERSION: u32 = 1;

/// `scene_label` and `query_label` codes (u8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum PointClass {
    /// The table, the floor, and anything that is not an object or the embodiment.
    Background = 0,
    /// The part of the instructed object that the task moves (the whole object for free objects
    /// and the cloth).
    ActiveMoving = 1,
    /// The rest of the instructed object (a safe's body, a drawer's cabinet).
    ActiveStatic = 2,
    /// Every other object on the table (the distractors).
    OtherObject = 3,
    /// The hand proxy or the robot holding the grasp point.
    Embodiment = 4,
}

/// `scene_label` of a padding row (a clip whose cloud has fewer than the shard's rows).
pub const PADDING: u8 = 255;

impl PointClass {
    pub const ALL: [PointClass; 5] =
        [PointClass::Background, PointClass::ActiveMoving, PointClass::ActiveStatic, PointClass::OtherObject, PointClass::Embodiment];

    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn name(self) -> &'static str {
        match self {
            PointClass::Background => "background",
            PointClass::ActiveMoving => "active_moving",
            PointClass::ActiveStatic => "active_static",
            PointClass::OtherObject => "other_object",
            PointClass::Embodiment => "embodiment",
        }
    }
}

/// One clip. Points and flows are f32, as stored; the increments stay f64 so that a built-in
/// reference model (the oracle) reproduces the labels exactly.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Clip {
    pub task: String,
    pub instruction: String,
    /// The seed of the clip's scene (the export namespace's, never an evaluation trial's).
    pub seed: u64,
    /// Which view of that scene: each view poses the part at its own progress.
    pub view: u32,
    /// How far along the task's motion the part stands: 0 at the trial's start, 1 at the goal.
    pub progress: f32,
    /// XYZRGB, RGB in [0, 1].
    pub scene: Vec<[f32; 6]>,
    /// A `PointClass` code per scene point.
    pub scene_label: Vec<u8>,
    /// The candidate query points (on the active object, never on the embodiment).
    pub query: Vec<[f32; 3]>,
    /// `PointClass::ActiveMoving` or `ActiveStatic` per candidate.
    pub query_label: Vec<u8>,
    /// Per candidate, its position at t = 0..=T (t = 0 is `query` itself).
    pub flow: Vec<Vec<[f32; 3]>>,
    /// Pinhole intrinsics, row major: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]].
    pub camera_k: [[f32; 3]; 3],
    /// The camera's optical frame in the robot base frame (4×4, row major).
    pub camera_pose: [[f32; 4]; 4],
    /// Where the embodiment holds the object (the grasp TCP), camera frame.
    pub grasp_point: [f32; 3],
    /// The ideal motion's world-frame increments, one per flow step (4×4, row major).
    pub increments: Vec<[[f64; 4]; 4]>,
}

impl Clip {
    /// T, the number of future flow steps.
    pub fn horizon(&self) -> usize {
        self.increments.len()
    }
}

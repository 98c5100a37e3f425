//! Simulation engines behind one interface (`engine.rs`, in parts), so the loop, the policy and
//! the judge never know which engine runs. No engine type leaks above this layer.

mod allocator;
pub mod backend;
pub mod config;
pub mod doctor;
mod engine;
pub mod initial;
pub mod measure;
pub mod mjcf;
pub mod mujoco;
pub mod python;
pub mod sapien;
pub mod versions;

use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, SMatrix};

pub use backend::Backend;
pub use engine::{BareEngine, Engine, FullEngine, Inspect, Posing, Render, Stage, Step};

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("no Python venv with site-packages at {0}; run `make setup` (or set FLOWBENCH_VENV)")]
    NoVenv(PathBuf),
    #[error("python: {0}")]
    Python(String),
    #[error("the scene has no {kind} named `{name}`")]
    UnknownName { kind: &'static str, name: String },
    #[error("physics became unstable (non-finite state) at t = {time_s:.3} s")]
    Unstable { time_s: f64 },
    #[error("the {backend} backend cannot model {what}")]
    Unsupported { backend: Backend, what: &'static str },
    /// A viewer frame larger than the offscreen buffer the model was built with.
    #[error("a {width}×{height} video frame does not fit the engine's {buffer_width}×{buffer_height} offscreen buffer")]
    FrameTooLarge { width: usize, height: usize, buffer_width: usize, buffer_height: usize },
}

/// A viewer camera for rollout videos: a pinhole at `position` looking at `look_at`, with world z
/// up in the image (no roll), the vertical field of view `fovy_deg` and the principal point at the
/// image centre. Engine-neutral: each backend builds its own camera from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookAtCamera {
    pub position: Point3<f64>,
    pub look_at: Point3<f64>,
    pub fovy_deg: f64,
    pub width: usize,
    pub height: usize,
}

/// The arm's joint positions, velocities and the engine's own bias forces (gravity, Coriolis),
/// which the controller feeds forward (docs/backends.md: compensate with the engine's own model).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArmState {
    pub q: [f64; 7],
    pub qd: [f64; 7],
    pub bias: [f64; 7],
}

/// What an operational-space law needs of the arm besides its joint state, read at the same
/// instant: the TCP's pose, its Jacobian and the arm's joint-space inertia. Each engine takes
/// them from the model it steps (docs/controllers.md), and only `Step::run_task` reads them, so
/// a law that does not need them pays nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskState {
    /// The TCP (robosuite's `grip_site`) in the base frame, as `Inspect::tcp_pose` reads it.
    pub tcp: Isometry3<f64>,
    /// The TCP's twist per joint velocity: linear rows first, then angular, both in world axes,
    /// the linear part at the TCP's origin.
    pub jacobian: SMatrix<f64, 6, 7>,
    /// The arm's 7×7 block of the joint-space mass matrix, the motors' armature included (the
    /// fingers ride on the hand's inertia, as if locked).
    pub mass: SMatrix<f64, 7, 7>,
}

/// One rendered view: linear depth (metres along the optical axis), segmentation labels (see
/// `Inspect::label`; −1 for none) and optional RGB, all row-major with row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub depth: Vec<f32>,
    pub labels: Vec<i32>,
    pub rgb: Option<Vec<u8>>,
}

impl Frame {
    /// Blacks out the colour of every pixel labelled as one of `robot` (the robot's bodies).
    pub fn blacken(&mut self, robot: &[i32]) {
        let Some(rgb) = self.rgb.as_mut() else { return };
        for (px, label) in rgb.chunks_exact_mut(3).zip(&self.labels) {
            if robot.contains(label) {
                px.fill(0);
            }
        }
    }
}

/// Wall time an engine spent in its own work since it was built, seconds (timings only).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineTime {
    /// Rendering observations (depth, segmentation, RGB) and reading them back.
    pub render_s: f64,
    /// Physics steps, with the control law evaluated at each.
    pub physics_s: f64,
    /// Of `physics_s`, the time inside the engine's own step calls (MuJoCo's `mj_step1` and
    /// `mj_step2`, SAPIEN's scene step): the rest is the step loop's own work (reading the state,
    /// the control law, writing the torques).
    pub physics_in_engine_s: f64,
    /// The CPU seconds of the thread that ran those physics steps: `physics_s` without the time
    /// a shared machine gave to other processes (0 where not measured: the bare-engine floor).
    pub physics_cpu_s: f64,
    /// How many physics steps and observation renders those seconds cover (the floor in
    /// `flowbench perf` reruns the same counts on the bare engine).
    pub physics_steps: u64,
    pub renders: u64,
    /// The constraint solver's iterations over those physics steps, each step counting its
    /// slowest island's (MuJoCo's `solver_niter`; 0 on an engine that does not report them).
    pub solver_iterations: u64,
}

impl EngineTime {
    /// Counts `steps` physics steps that began at `started`, `in_engine` seconds of them inside
    /// the engine's own step calls.
    pub fn add_physics(&mut self, started: LoopStart, in_engine: f64, steps: usize) {
        self.physics_s += started.wall.elapsed().as_secs_f64();
        self.physics_cpu_s += thread_cpu_s() - started.cpu_s;
        self.physics_in_engine_s += in_engine;
        self.physics_steps += steps as u64;
    }
}

/// When a physics loop began, by the wall clock and by its thread's CPU clock.
pub struct LoopStart {
    wall: std::time::Instant,
    cpu_s: f64,
}

impl LoopStart {
    pub fn now() -> Self {
        Self { wall: std::time::Instant::now(), cpu_s: thread_cpu_s() }
    }
}

/// The calling thread's CPU seconds so far (user + system).
fn thread_cpu_s() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime fills the timespec it is given.
    if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } != 0 {
        return 0.0;
    }
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// The segmentation labels of the bodies (or the cloth) named `names`, those the engine has.
pub fn labels_of(engine: &dyn Inspect, names: &[String]) -> std::collections::HashSet<i32> {
    names.iter().filter_map(|n| engine.label(n)).collect()
}

/// The robot's description, robosuite's Panda MJCF: both engines build their robot from it, and
/// Pinocchio its kinematics.
pub fn robot_mjcf() -> Result<&'static str, SimError> {
    mujoco::robot_mjcf()
}

/// What a backend cannot model in a scene, if anything: such a task is `n/a` there (never run,
/// never counted).
pub fn unsupported(backend: Backend, scene: &crate::scene::SceneDesc) -> Option<&'static str> {
    (scene.cloth.is_some() && !backend.models_cloth()).then_some("cloth")
}

/// Builds one trial's world on `backend`, with the engine's knobs `sim` (`sim.*`).
pub fn open(backend: Backend, scene: &crate::scene::SceneDesc, sim: &config::SimConfig) -> Result<Box<dyn FullEngine>, SimError> {
    match backend {
        Backend::Mujoco => Ok(Box::new(mujoco::MujocoEngine::new(scene, &sim.cloth)?)),
        Backend::Sapien => Ok(Box::new(sapien::SapienEngine::new(scene)?)),
    }
}

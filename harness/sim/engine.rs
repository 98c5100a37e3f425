//! The engine's interface, in parts, so each caller is bounded by what it uses. An episode steps,
//! inspects and renders (`Engine`); setting up its scene takes the privileged setters (`Stage`);
//! data generation alone poses without a physics step (`Posing`), and `flowbench perf` alone
//! measures the bare engine (`BareEngine`). Each backend implements every part (`FullEngine`); the
//! episode's recorder wraps only what an episode calls (`Engine` and `Stage`).

use nalgebra::{Isometry3, Point3, Unit, Vector3};

use super::{ArmState, EngineTime, Frame, LookAtCamera, SimError, TaskState};
use crate::scene::Fingers;

/// Advancing the physics, with the control law evaluated in Rust before every step.
pub trait Step {
    /// Simulated time since the scene was built.
    fn time(&self) -> f64;
    fn physics_dt(&self) -> f64;
    /// Advances `steps` physics steps; before each, `law(time, state)` gives the arm torques.
    fn run(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState) -> [f64; 7]) -> Result<(), SimError>;
    /// As `run`, with the arm's `TaskState` handed to the law too, read before each step.
    fn run_task(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState, &TaskState) -> [f64; 7]) -> Result<(), SimError>;
    /// Advances `steps` physics steps with the engine's own operational-space controller driving
    /// the TCP towards `reference(time)` (a base-frame pose, sampled before each step). Its torques
    /// carry their own gravity and bias compensation. On MuJoCo this is robosuite's OSC
    /// (`control.controller: osc-robosuite`), whose nullspace posture is the arm's configuration
    /// at the first call (docs/controllers.md); SAPIEN has none.
    fn run_pose(&mut self, steps: usize, reference: &mut dyn FnMut(f64) -> Isometry3<f64>) -> Result<(), SimError>;
}

/// Reading the state, changing nothing: the controller's feedback, the judge's measures.
pub trait Inspect {
    fn arm_state(&self) -> Result<ArmState, SimError>;
    /// The TCP: robosuite's `grip_site`, midway between the fingertips.
    fn tcp_pose(&self) -> Result<Isometry3<f64>, SimError>;
    /// Each finger's opening, metres.
    fn finger_opening(&self) -> Result<f64, SimError>;
    fn body_pose(&self, body: &str) -> Result<Isometry3<f64>, SimError>;
    fn body_speed(&self, body: &str) -> Result<f64, SimError>;
    fn joint_q(&self, joint: &str) -> Result<f64, SimError>;
    /// A hinge's or slide's anchor and the world direction in which its coordinate grows.
    fn joint_axis(&self, joint: &str) -> Result<(Point3<f64>, Unit<Vector3<f64>>), SimError>;
    /// A hinge's or slide's limits as the engine holds them (radians or metres).
    fn joint_range(&self, joint: &str) -> Result<[f64; 2], SimError>;
    /// The segmentation label of a body, or of the cloth by its name.
    fn label(&self, name: &str) -> Option<i32>;
    /// Labels of every robot body (to remove the robot from the cloud).
    fn robot_labels(&self) -> Vec<i32>;
}

/// Images of the scene: the observation camera's, and a viewer camera's for videos. Rendering
/// reads the robot's labels, hence `Inspect`.
pub trait Render: Inspect {
    fn render(&mut self, rgb: bool) -> Result<Frame, SimError>;
    /// As `render(true)`, for a caller that wants the colour of every pixel but the robot's,
    /// which are black: a cloud that leaves the robot out (`observe::scan`). MuJoCo's colour pass
    /// then does not draw the robot, whose meshes are most of the pass's time; by default the
    /// whole frame is rendered and the robot's pixels blacked out.
    fn render_without_robot_colour(&mut self) -> Result<Frame, SimError> {
        let mut frame = self.render(true)?;
        frame.blacken(&self.robot_labels());
        Ok(frame)
    }
    /// An RGB image (row-major, row 0 at the top, 3 bytes a pixel) from a viewer camera, for
    /// videos only: it reads the state and changes nothing the physics or the observations see.
    fn render_view(&mut self, view: &LookAtCamera) -> Result<Vec<u8>, SimError>;
}

/// What an episode needs from a physics engine with the Panda in it: the loop, the policy and
/// the judge see this alone.
pub trait Engine: Step + Inspect + Render {
    /// Wall time spent rendering and stepping so far, for the per-stage timings.
    fn busy(&self) -> EngineTime {
        EngineTime::default()
    }
}

/// The harness's privileged setters: placing the scene's parts at rest without a physics step,
/// and the stand-ins for what the protocol does by hand (the grasp phase's setup, the release).
pub trait Stage: Engine {
    /// Places the arm (zero velocity): the grasp phase's stand-in for manual positioning.
    fn set_arm(&mut self, q: &[f64; 7]) -> Result<(), SimError>;
    /// Places the fingers at an opening (metres per finger) and commands them open or closed.
    fn set_fingers(&mut self, opening_m: Option<f64>, command: Fingers) -> Result<(), SimError>;
    /// Places an articulated part's joint (at rest) when the trial starts.
    fn set_joint(&mut self, joint: &str, q: f64) -> Result<(), SimError>;
    /// Places a free body (at rest).
    fn set_free_pose(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError>;
    /// Carries the weight of a free body and of every body jointed below it (a toy car's wheels)
    /// while `on`: gravity then does not move it, contacts still do. The grasp phase holds an
    /// in-hand object so until the fingers have closed on it.
    fn set_weightless(&mut self, body: &str, on: bool) -> Result<(), SimError>;
    /// Switches the assisted grasp's constraints, holding the vertices where they are now.
    fn set_attached(&mut self, bodies: &[String], on: bool) -> Result<(), SimError>;
    /// Where a kinematic body (`Body::kinematic`) is to be after the next physics step: the
    /// engine moves it there at the implied velocity, whatever is in its way.
    fn move_kinematic(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError>;
}

/// Data generation's posing (`flowbench export`), never used in an episode: parts put where the
/// clip wants them, at once and without a physics step.
pub trait Posing: Stage {
    /// Puts a kinematic body at `pose` at once.
    fn place_kinematic(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError>;
    /// Puts the cloth's vertices at `positions` (world frame, vertex order), at rest: a fold in
    /// progress.
    fn set_cloth_vertices(&mut self, cloth: &str, positions: &[Point3<f64>]) -> Result<(), SimError>;
}

/// The bare engine, for `flowbench perf` alone (docs/perf.md).
pub trait BareEngine: Engine {
    /// The next `steps` physics steps start from the present state: `bare_replay` steps them
    /// again from a copy of it. Changes nothing the episode sees.
    fn bare_mark(&mut self, steps: u64) -> Result<(), SimError>;
    /// What the bare engine takes for the marked steps, each mark's from its own state with the
    /// controls held as they were, driven by a plain loop with none of the harness around it
    /// (the physics part of the result; no renders). Works on a copy.
    fn bare_replay(&mut self) -> Result<EngineTime, SimError>;
    /// What the bare engine takes for `steps` physics steps and `renders` observation renders
    /// from the present state, driven by a plain loop with none of the harness around it. Works
    /// on a copy: changes nothing the episode sees.
    fn bare_run(&mut self, steps: u64, renders: u64) -> Result<EngineTime, SimError>;
}

/// A backend's engine, every part of it: what `sim::open` builds.
pub trait FullEngine: Posing + BareEngine {}

impl<T: Posing + BareEngine> FullEngine for T {}

//! The one hook into a running episode: a `Recorder` sees the loop's milestones and may cut the
//! engine's physics calls into chunks, acting between them. Filming is a recorder (frames at a
//! fixed sim-time rate, with the policy step's flow and plan drawn in); so are the end-to-end
//! tests' faults on cue. A recorder that only watches (renders, reads the state) leaves the
//! episode as it is: the same physics steps run, in the same calls' worth of chunks.

use nalgebra::{Isometry3, Point3, Unit, Vector3};

use crate::scene::Fingers;
use crate::sim::{
    ArmState, BareEngine, Engine, EngineTime, Frame, FullEngine, Inspect, LookAtCamera, Render, SimError, Stage, Step, TaskState,
};
use crate::video::draw::Overlay;

/// What an episode tells its recorder, and when. Every method has a default that does nothing.
pub trait Recorder {
    /// Before a chunk of a physics call (`left` steps of it still to run, at least one): how many
    /// steps to run now (at least one). The engine is the trial's, in its state before the chunk,
    /// with its setters: a fault on cue stages one (the hand opens).
    fn before_physics(&mut self, engine: &mut dyn Stage, left: usize) -> usize {
        let _ = engine;
        left
    }
    /// A chunk of `steps` physics steps (the count `before_physics` chose) is about to run from
    /// the engine's present state. `flowbench perf` marks it for the bare engine's replay here.
    fn physics_chunk(&mut self, engine: &mut dyn BareEngine, steps: usize) {
        let _ = (engine, steps);
    }
    /// The closed loop starts: the grasp phase is over and the controller holds the arm.
    fn loop_started(&mut self) {}
    /// What the policy step in progress does: its flow and plan in the world frame, or `None` for
    /// a step without query points, in which the arm holds.
    fn step_planned(&mut self, plan: Option<Overlay>) {
        let _ = plan;
    }
    /// The episode has ended (the engine is in its last state); not called when no scene was built.
    /// `flowbench perf` measures the bare engine's floor here, from that state.
    fn episode_ended(&mut self, engine: &mut dyn BareEngine) {
        let _ = engine;
    }
    /// Wall time the recorder spent rendering, seconds (the record's `render` stage).
    fn render_s(&self) -> f64 {
        0.0
    }
}

/// The recorder of an episode nobody watches.
pub struct NoRecorder;

impl Recorder for NoRecorder {}

/// The trial's engine with the recorder between its physics chunks: it is what an episode calls
/// (the engine's `Engine` and `Stage` parts), every call but the physics going through unchanged.
/// The recorder's hooks get the engine itself.
pub struct RecordedEngine<'r> {
    pub inner: Box<dyn FullEngine>,
    pub recorder: &'r mut dyn Recorder,
}

impl RecordedEngine<'_> {
    /// Runs `steps` physics steps as the recorder's chunks, each through `advance`. A call of no
    /// steps goes to the engine as it is (a run of none is the engine's to answer).
    fn chunked(&mut self, steps: usize, advance: &mut dyn FnMut(&mut dyn Step, usize) -> Result<(), SimError>) -> Result<(), SimError> {
        if steps == 0 {
            return advance(self.inner.as_mut(), 0);
        }
        let mut left = steps;
        while left > 0 {
            let n = self.recorder.before_physics(self.inner.as_mut(), left).clamp(1, left);
            self.recorder.physics_chunk(self.inner.as_mut(), n);
            advance(self.inner.as_mut(), n)?;
            left -= n;
        }
        Ok(())
    }
}

impl Step for RecordedEngine<'_> {
    fn time(&self) -> f64 {
        self.inner.time()
    }
    fn physics_dt(&self) -> f64 {
        self.inner.physics_dt()
    }
    fn run(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState) -> [f64; 7]) -> Result<(), SimError> {
        self.chunked(steps, &mut |e, n| e.run(n, law))
    }
    fn run_task(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState, &TaskState) -> [f64; 7]) -> Result<(), SimError> {
        self.chunked(steps, &mut |e, n| e.run_task(n, law))
    }
    fn run_pose(&mut self, steps: usize, reference: &mut dyn FnMut(f64) -> Isometry3<f64>) -> Result<(), SimError> {
        self.chunked(steps, &mut |e, n| e.run_pose(n, reference))
    }
}

impl Inspect for RecordedEngine<'_> {
    fn arm_state(&self) -> Result<ArmState, SimError> {
        self.inner.arm_state()
    }
    fn tcp_pose(&self) -> Result<Isometry3<f64>, SimError> {
        self.inner.tcp_pose()
    }
    fn finger_opening(&self) -> Result<f64, SimError> {
        self.inner.finger_opening()
    }
    fn body_pose(&self, body: &str) -> Result<Isometry3<f64>, SimError> {
        self.inner.body_pose(body)
    }
    fn body_speed(&self, body: &str) -> Result<f64, SimError> {
        self.inner.body_speed(body)
    }
    fn joint_q(&self, joint: &str) -> Result<f64, SimError> {
        self.inner.joint_q(joint)
    }
    fn joint_axis(&self, joint: &str) -> Result<(Point3<f64>, Unit<Vector3<f64>>), SimError> {
        self.inner.joint_axis(joint)
    }
    fn joint_range(&self, joint: &str) -> Result<[f64; 2], SimError> {
        self.inner.joint_range(joint)
    }
    fn label(&self, name: &str) -> Option<i32> {
        self.inner.label(name)
    }
    fn robot_labels(&self) -> Vec<i32> {
        self.inner.robot_labels()
    }
}

impl Render for RecordedEngine<'_> {
    fn render(&mut self, rgb: bool) -> Result<Frame, SimError> {
        self.inner.render(rgb)
    }
    fn render_without_robot_colour(&mut self) -> Result<Frame, SimError> {
        self.inner.render_without_robot_colour()
    }
    fn render_view(&mut self, view: &LookAtCamera) -> Result<Vec<u8>, SimError> {
        self.inner.render_view(view)
    }
}

impl Engine for RecordedEngine<'_> {
    fn busy(&self) -> EngineTime {
        self.inner.busy()
    }
}

/// The grasp phase stages the scene between recorded physics chunks, and the release lets go:
/// both go to the engine unchanged.
impl Stage for RecordedEngine<'_> {
    fn set_arm(&mut self, q: &[f64; 7]) -> Result<(), SimError> {
        self.inner.set_arm(q)
    }
    fn set_fingers(&mut self, opening_m: Option<f64>, command: Fingers) -> Result<(), SimError> {
        self.inner.set_fingers(opening_m, command)
    }
    fn set_joint(&mut self, joint: &str, q: f64) -> Result<(), SimError> {
        self.inner.set_joint(joint, q)
    }
    fn set_free_pose(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError> {
        self.inner.set_free_pose(body, pose)
    }
    fn set_weightless(&mut self, body: &str, on: bool) -> Result<(), SimError> {
        self.inner.set_weightless(body, on)
    }
    fn set_attached(&mut self, bodies: &[String], on: bool) -> Result<(), SimError> {
        self.inner.set_attached(bodies, on)
    }
    fn move_kinematic(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError> {
        self.inner.move_kinematic(body, pose)
    }
}

#[cfg(test)]
mod tests {
    use std::cell::RefCell;
    use std::rc::Rc;

    use super::*;

    /// An engine that only counts its physics calls; the calls these tests never make fail.
    struct Counting {
        runs: Rc<RefCell<Vec<usize>>>,
    }

    fn not_counted() -> SimError {
        SimError::Unsupported { backend: crate::sim::Backend::Mujoco, what: "anything but physics steps (the counting test engine)" }
    }

    impl Step for Counting {
        fn time(&self) -> f64 {
            0.0
        }
        fn physics_dt(&self) -> f64 {
            0.002
        }
        fn run(&mut self, steps: usize, _: &mut dyn FnMut(f64, &ArmState) -> [f64; 7]) -> Result<(), SimError> {
            self.runs.borrow_mut().push(steps);
            Ok(())
        }
        fn run_task(&mut self, _: usize, _: &mut dyn FnMut(f64, &ArmState, &TaskState) -> [f64; 7]) -> Result<(), SimError> {
            Err(not_counted())
        }
        fn run_pose(&mut self, _: usize, _: &mut dyn FnMut(f64) -> Isometry3<f64>) -> Result<(), SimError> {
            Err(not_counted())
        }
    }

    impl Inspect for Counting {
        fn arm_state(&self) -> Result<ArmState, SimError> {
            Err(not_counted())
        }
        fn tcp_pose(&self) -> Result<Isometry3<f64>, SimError> {
            Err(not_counted())
        }
        fn finger_opening(&self) -> Result<f64, SimError> {
            Err(not_counted())
        }
        fn body_pose(&self, _: &str) -> Result<Isometry3<f64>, SimError> {
            Err(not_counted())
        }
        fn body_speed(&self, _: &str) -> Result<f64, SimError> {
            Err(not_counted())
        }
        fn joint_q(&self, _: &str) -> Result<f64, SimError> {
            Err(not_counted())
        }
        fn joint_axis(&self, _: &str) -> Result<(Point3<f64>, Unit<Vector3<f64>>), SimError> {
            Err(not_counted())
        }
        fn joint_range(&self, _: &str) -> Result<[f64; 2], SimError> {
            Err(not_counted())
        }
        fn label(&self, _: &str) -> Option<i32> {
            None
        }
        fn robot_labels(&self) -> Vec<i32> {
            Vec::new()
        }
    }

    impl Render for Counting {
        fn render(&mut self, _: bool) -> Result<Frame, SimError> {
            Err(not_counted())
        }
        fn render_view(&mut self, _: &LookAtCamera) -> Result<Vec<u8>, SimError> {
            Err(not_counted())
        }
    }

    impl Engine for Counting {}

    impl Stage for Counting {
        fn set_arm(&mut self, _: &[f64; 7]) -> Result<(), SimError> {
            Err(not_counted())
        }
        fn set_fingers(&mut self, _: Option<f64>, _: Fingers) -> Result<(), SimError> {
            Err(not_counted())
        }
        fn set_joint(&mut self, _: &str, _: f64) -> Result<(), SimError> {
            Err(not_counted())
        }
        fn set_free_pose(&mut self, _: &str, _: &Isometry3<f64>) -> Result<(), SimError> {
            Err(not_counted())
        }
        fn set_weightless(&mut self, _: &str, _: bool) -> Result<(), SimError> {
            Err(not_counted())
        }
        fn set_attached(&mut self, _: &[String], _: bool) -> Result<(), SimError> {
            Err(not_counted())
        }
        fn move_kinematic(&mut self, _: &str, _: &Isometry3<f64>) -> Result<(), SimError> {
            Err(not_counted())
        }
    }

    impl crate::sim::Posing for Counting {
        fn place_kinematic(&mut self, _: &str, _: &Isometry3<f64>) -> Result<(), SimError> {
            Err(not_counted())
        }
        fn set_cloth_vertices(&mut self, _: &str, _: &[Point3<f64>]) -> Result<(), SimError> {
            Err(not_counted())
        }
    }

    impl BareEngine for Counting {
        fn bare_mark(&mut self, steps: u64) -> Result<(), SimError> {
            self.runs.borrow_mut().push(steps as usize + MARKED);
            Ok(())
        }
        fn bare_replay(&mut self) -> Result<EngineTime, SimError> {
            Err(not_counted())
        }
        fn bare_run(&mut self, _: u64, _: u64) -> Result<EngineTime, SimError> {
            Err(not_counted())
        }
    }

    /// Added to a marked chunk's steps in `Counting`'s list, to tell marks from runs.
    const MARKED: usize = 1000;

    /// Asks for chunks of at most `every` steps, marking each when `marks`.
    struct Every(usize, bool);

    impl Recorder for Every {
        fn before_physics(&mut self, _: &mut dyn Stage, left: usize) -> usize {
            left.min(self.0)
        }
        fn physics_chunk(&mut self, engine: &mut dyn BareEngine, steps: usize) {
            if self.1 {
                engine.bare_mark(steps as u64).unwrap();
            }
        }
    }

    fn runs(recorder: &mut dyn Recorder, calls: &[usize]) -> Vec<usize> {
        let seen = Rc::new(RefCell::new(Vec::new()));
        let mut engine = RecordedEngine { inner: Box::new(Counting { runs: seen.clone() }), recorder };
        for &n in calls {
            engine.run(n, &mut |_, _| [0.0; 7]).unwrap();
        }
        let runs = seen.borrow().clone();
        runs
    }

    #[test]
    fn a_watching_recorder_runs_the_same_steps_in_its_chunks() {
        // Without a recorder's cuts, every call reaches the engine as it was made, none included.
        assert_eq!(runs(&mut NoRecorder, &[5, 0, 3]), [5, 0, 3]);
        // Cut at every 2 steps: the same 8 steps, in chunks; a call of none still goes through.
        assert_eq!(runs(&mut Every(2, false), &[5, 0, 3]), [2, 2, 1, 0, 2, 1]);
        // A recorder that asks for no steps (or more than are left) is held to 1..=left.
        assert_eq!(runs(&mut Every(0, false), &[2]), [1, 1]);
        assert_eq!(runs(&mut Every(9, false), &[2]), [2]);
    }

    /// The chunk hook sees each chunk just before it runs, with the count that runs; a call of
    /// no steps is no chunk.
    #[test]
    fn each_chunk_is_announced_before_it_runs() {
        let m = MARKED;
        assert_eq!(runs(&mut Every(2, true), &[5, 0, 3]), [m + 2, 2, m + 2, 2, m + 1, 1, 0, m + 2, 2, m + 1, 1]);
    }
}

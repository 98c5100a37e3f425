//! The SAPIEN 3 backend: PhysX on the CPU and SAPIEN's Vulkan renderer (Mesa lavapipe), through
//! pyo3. The objects come from the scene description, the Panda from the robosuite MJCF that the
//! MuJoCo backend uses (`envs/sapien_scene.py` builds both); the control law runs in Rust at every
//! physics step and its torques are applied as joint forces on top of SAPIEN's passive-force
//! (gravity, Coriolis) computation, which the law feeds forward as the bias. This file builds the
//! engine from the scene; each part of the engine's interface (`sim/engine.rs`) has its file:
//! `step.rs`, `inspect.rs`, `render.rs`, `stage.rs` and `pose.rs` (it has no floor).

use std::collections::HashMap;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

use super::python::describe;
use super::{ArmState, Backend, BareEngine, Engine, EngineTime, SimError};
use crate::scene::desc::SceneDesc;

pub mod builder_input;
mod inspect;
mod pose;
mod render;
mod stage;
mod step;
mod task;
use task::TaskModel;

const ARM_JOINTS: [&str; 7] =
    ["robot0_joint1", "robot0_joint2", "robot0_joint3", "robot0_joint4", "robot0_joint5", "robot0_joint6", "robot0_joint7"];
const FINGER_JOINTS: [&str; 2] = ["gripper0_finger_joint1", "gripper0_finger_joint2"];
/// Finger position targets: joint 1 opens towards +, joint 2 towards − (robosuite's gripper).
const FINGER_OPEN_M: f64 = 0.04;

fn py_err(e: PyErr) -> SimError {
    Python::attach(|py| SimError::Python(describe(py, &e)))
}

/// A joint of some articulation: the articulation, its DoF index there, and the joint itself.
struct JointRef {
    art: Py<PyAny>,
    index: usize,
    joint: Py<PyAny>,
}

pub struct SapienEngine {
    world: Py<PyAny>,
    scene: Py<PyAny>,
    robot: Py<PyAny>,
    /// Arm and finger DoF indices in the robot articulation.
    arm: [usize; 7],
    fingers: [usize; 2],
    finger_joints: [Py<PyAny>; 2],
    robot_dof: usize,
    /// The arm's torque-motor ranges (MuJoCo's ctrlrange), which clamp the law's torques.
    torque_range: [[f64; 2]; 7],
    /// Viscous joint damping per robot DoF, applied as a joint force each step (MuJoCo's damping).
    robot_damping: Vec<f64>,
    /// Other articulations with joint damping, and their damping per DoF.
    damped: Vec<(Py<PyAny>, Vec<f64>)>,
    entities: HashMap<String, Py<PyAny>>,
    labels: HashMap<String, i32>,
    robot_labels: Vec<i32>,
    joints: HashMap<String, JointRef>,
    /// Free bodies: their articulation when they have jointed parts (a toy car), else `None`.
    free: HashMap<String, Option<Py<PyAny>>>,
    tcp_body: String,
    tcp_in_body: Isometry3<f64>,
    steps: u64,
    dt: f64,
    /// Time spent rendering and stepping, for the episode's `render` and `physics` stages.
    busy: EngineTime,
    /// The robot's task-state model (`task.rs`), made at the first `run_task`.
    task_model: Option<TaskModel>,
}

fn f64s(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let np = obj.py().import("numpy")?;
    let a = np.call_method1("ascontiguousarray", (obj, "float64"))?.cast_into::<PyArrayDyn<f64>>()?;
    Ok(a.readonly().as_slice()?.to_vec())
}

/// A SAPIEN pose (p, q = w x y z) as an isometry.
fn iso(pose: &Bound<'_, PyAny>) -> PyResult<Isometry3<f64>> {
    let p = f64s(&pose.getattr("p")?)?;
    let q = f64s(&pose.getattr("q")?)?;
    Ok(Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))))
}

fn to_pose<'py>(py: Python<'py>, p: &Isometry3<f64>) -> PyResult<Bound<'py, PyAny>> {
    let (t, r) = (p.translation.vector, p.rotation);
    py.import("sapien")?.getattr("Pose")?.call1((vec![t.x, t.y, t.z], vec![r.w, r.i, r.j, r.k]))
}

fn f32_array<'py>(py: Python<'py>, v: &[f64]) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_vec(py, v.to_vec());
    a.call_method1("astype", ("float32",))
}

/// The arm's and the fingers' DoF indices in the robot articulation, and the arm's torque ranges.
#[allow(clippy::type_complexity)]
fn robot_dofs(world: &Bound<'_, PyAny>) -> PyResult<([usize; 7], [usize; 2], [[f64; 2]; 7])> {
    let names: Vec<String> = world.getattr("robot_joint_names")?.extract()?;
    let index_of = |n: &str| names.iter().position(|x| x == n).ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(n.to_string()));
    let mut arm = [0; 7];
    for i in 0..7 {
        arm[i] = index_of(ARM_JOINTS[i])?;
    }
    let fingers = [index_of(FINGER_JOINTS[0])?, index_of(FINGER_JOINTS[1])?];
    let tr = f64s(&world.getattr("torque_range")?)?;
    let mut torque_range = [[0.0; 2]; 7];
    for i in 0..7 {
        torque_range[i] = [tr[2 * arm[i]], tr[2 * arm[i] + 1]];
    }
    Ok((arm, fingers, torque_range))
}

/// The scene's other articulations with joint damping, and their damping per DoF.
fn damped_articulations(world: &Bound<'_, PyAny>) -> PyResult<Vec<(Py<PyAny>, Vec<f64>)>> {
    let mut damped = Vec::new();
    for item in world.getattr("damped")?.try_iter()? {
        let (art, d): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item?.extract()?;
        damped.push((art.unbind(), f64s(&d)?));
    }
    Ok(damped)
}

/// Every named entity, and its segmentation label.
#[allow(clippy::type_complexity)]
fn entities_of(world: &Bound<'_, PyAny>) -> PyResult<(HashMap<String, Py<PyAny>>, HashMap<String, i32>)> {
    let mut entities = HashMap::new();
    let mut labels = HashMap::new();
    for item in world.getattr("entities")?.call_method0("items")?.try_iter()? {
        let (name, e): (String, Bound<'_, PyAny>) = item?.extract()?;
        labels.insert(name.clone(), e.getattr("per_scene_id")?.extract::<i32>()?);
        entities.insert(name, e.unbind());
    }
    Ok((entities, labels))
}

/// Every named joint, with its articulation and DoF index.
fn joints_of(world: &Bound<'_, PyAny>) -> PyResult<HashMap<String, JointRef>> {
    let mut joints = HashMap::new();
    for item in world.getattr("joints")?.call_method0("items")?.try_iter()? {
        let (name, (art, index)): (String, (Bound<'_, PyAny>, usize)) = item?.extract()?;
        let joint = art.call_method0("get_active_joints")?.get_item(index)?;
        joints.insert(name, JointRef { art: art.unbind(), index, joint: joint.unbind() });
    }
    Ok(joints)
}

/// The free bodies, with their articulation when they have jointed parts (a toy car).
fn free_bodies(world: &Bound<'_, PyAny>) -> PyResult<HashMap<String, Option<Py<PyAny>>>> {
    let mut free = HashMap::new();
    for item in world.getattr("free")?.call_method0("items")?.try_iter()? {
        let (name, art): (String, Option<Bound<'_, PyAny>>) = item?.extract()?;
        free.insert(name, art.map(Bound::unbind));
    }
    Ok(free)
}

impl SapienEngine {
    /// Builds one trial's scene. A scene with cloth cannot be built: SAPIEN has no cloth.
    pub fn new(scene: &SceneDesc) -> Result<Self, SimError> {
        if let Some(what) = super::unsupported(Backend::Sapien, scene) {
            return Err(SimError::Unsupported { backend: Backend::Sapien, what });
        }
        // Sets the interpreter up and builds robosuite's Panda once, so a broken install fails here.
        super::robot_mjcf()?;
        let spec = builder_input::scene_spec(scene).to_string();
        // A debugging aid: the builder's input, to rebuild the scene in Python.
        if let Some(path) = std::env::var_os("FLOWBENCH_DUMP_SAPIEN") {
            let _ = std::fs::write(path, &spec);
        }
        Python::attach(|py| -> PyResult<Self> {
            let json = py.import("json")?;
            let world = py.import("envs.sapien_scene")?.getattr("build")?.call1((json.call_method1("loads", (spec,))?,))?;
            let robot = world.getattr("robot")?;
            let (arm, fingers, torque_range) = robot_dofs(&world)?;
            let robot_damping = f64s(&world.getattr("robot_joint_damping")?)?;
            let damped = damped_articulations(&world)?;
            let (entities, labels) = entities_of(&world)?;
            let robot_names: Vec<String> = world.getattr("robot_names")?.extract()?;
            let mut robot_labels: Vec<i32> = robot_names.iter().filter_map(|n| labels.get(n).copied()).collect();
            robot_labels.sort_unstable();
            let joints = joints_of(&world)?;
            let finger_joints = [joints[FINGER_JOINTS[0]].joint.clone_ref(py), joints[FINGER_JOINTS[1]].joint.clone_ref(py)];
            let free = free_bodies(&world)?;
            let robot_dof: usize = robot.getattr("dof")?.extract()?;
            let dt: f64 = world.getattr("dt")?.extract()?;
            Ok(Self {
                scene: world.getattr("scene")?.unbind(),
                robot: robot.unbind(),
                tcp_body: world.getattr("tcp_body")?.extract()?,
                tcp_in_body: iso(&world.getattr("tcp_in_body")?)?,
                world: world.unbind(),
                arm,
                fingers,
                finger_joints,
                robot_dof,
                torque_range,
                robot_damping,
                damped,
                entities,
                labels,
                robot_labels,
                joints,
                free,
                steps: 0,
                dt,
                busy: EngineTime::default(),
                task_model: None,
            })
        })
        .map_err(py_err)
    }

    fn entity<'py>(&self, py: Python<'py>, name: &str) -> Result<Bound<'py, PyAny>, SimError> {
        self.entities.get(name).map(|e| e.bind(py).clone()).ok_or_else(|| SimError::UnknownName { kind: "body", name: name.into() })
    }

    fn joint(&self, name: &str) -> Result<&JointRef, SimError> {
        self.joints.get(name).ok_or_else(|| SimError::UnknownName { kind: "joint", name: name.into() })
    }

    /// Sets some DoFs of an articulation's positions, with their velocities zeroed.
    fn place(&self, py: Python<'_>, art: &Bound<'_, PyAny>, dofs: &[(usize, f64)]) -> PyResult<()> {
        let mut q = f64s(&art.call_method0("get_qpos")?)?;
        let mut qd = f64s(&art.call_method0("get_qvel")?)?;
        for &(i, v) in dofs {
            q[i] = v;
            qd[i] = 0.0;
        }
        art.call_method1("set_qpos", (f32_array(py, &q)?,))?;
        art.call_method1("set_qvel", (f32_array(py, &qd)?,))?;
        Ok(())
    }

    fn robot_state(&self, robot: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let q = f64s(&robot.call_method0("get_qpos")?)?;
        let qd = f64s(&robot.call_method0("get_qvel")?)?;
        let bias = f64s(&robot.call_method1("compute_passive_force", (true, true))?)?;
        Ok((q, qd, bias))
    }

    fn arm_from(&self, q: &[f64], qd: &[f64], bias: &[f64]) -> ArmState {
        let mut s = ArmState::default();
        for i in 0..7 {
            s.q[i] = q[self.arm[i]];
            s.qd[i] = qd[self.arm[i]];
            s.bias[i] = bias[self.arm[i]];
        }
        s
    }
}

impl Engine for SapienEngine {
    fn busy(&self) -> EngineTime {
        self.busy
    }
}

/// SAPIEN has no bare-engine loop for `flowbench perf` (`envs/mujoco_bare_engine.py` is MuJoCo's).
impl BareEngine for SapienEngine {
    fn bare_mark(&mut self, _steps: u64) -> Result<(), SimError> {
        Err(no_bare_engine())
    }
    fn bare_replay(&mut self) -> Result<EngineTime, SimError> {
        Err(no_bare_engine())
    }
    fn bare_run(&mut self, _steps: u64, _renders: u64) -> Result<EngineTime, SimError> {
        Err(no_bare_engine())
    }
}

fn no_bare_engine() -> SimError {
    SimError::Unsupported { backend: Backend::Sapien, what: "the bare-engine floor (flowbench perf)" }
}

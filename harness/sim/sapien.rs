//! The SAPIEN 3 backend: PhysX on the CPU and SAPIEN's Vulkan renderer (Mesa lavapipe), through
//! pyo3. The objects come from the scene description, the Panda from the robosuite MJCF that the
//! MuJoCo backend uses (`envs/sapien_scene.py` builds both); the control law runs in Rust at every
//! physics step and its torques are applied as joint forces on top of SAPIEN's passive-force
//! (gravity, Coriolis) computation, which the law feeds forward as the bias.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::python::describe;
use super::{ArmState, Backend, Engine, EngineTime, Floor, Frame, Inspect, Posing, Render, SimError, Stage, Step, TaskState};
use crate::scene::desc::SceneDesc;
use crate::scene::Fingers;

pub mod builder_input;
mod task;
use task::{pose_of, TaskModel};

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

/// A control law of the step loop: (time, arm state, the task state when the loop reads it) →
/// motor torques.
type Law<'a> = dyn FnMut(f64, &ArmState, Option<&TaskState>) -> [f64; 7] + 'a;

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

    /// Every free body's pose and every articulation's joint positions are finite and bounded.
    fn objects_finite(&self, py: Python<'_>) -> PyResult<bool> {
        for name in self.free.keys() {
            let p = f64s(&self.entities[name].bind(py).call_method0("get_pose")?.getattr("p")?)?;
            if p.iter().any(|x| !x.is_finite() || x.abs() > 1e4) {
                return Ok(false);
            }
        }
        for (art, _) in &self.damped {
            if f64s(&art.bind(py).call_method0("get_qpos")?)?.iter().any(|x| !x.is_finite() || x.abs() > 1e4) {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The physics steps with the law evaluated at each, given the task state when `task_model`
    /// is there to read it; `Some(time)` when the state blew up. `in_engine` gathers the seconds
    /// spent inside the scene's step calls.
    fn step_loop(
        &mut self,
        steps: usize,
        task_model: Option<&TaskModel>,
        law: &mut Law<'_>,
        in_engine: &mut f64,
    ) -> Result<Option<f64>, SimError> {
        Python::attach(|py| -> PyResult<Option<f64>> {
            let robot = self.robot.bind(py);
            let scene = self.scene.bind(py);
            let tcp = self.entities[&self.tcp_body].bind(py);
            let mut qf = vec![0.0; self.robot_dof];
            for _ in 0..steps {
                let time = self.time();
                let (q, qd, bias) = self.robot_state(robot)?;
                let s = self.arm_from(&q, &qd, &bias);
                if s.q.iter().chain(s.qd.iter()).any(|x| !x.is_finite()) {
                    return Ok(Some(time));
                }
                let task = match task_model {
                    Some(model) => Some(model.read(py, &q, pose_of(tcp)? * self.tcp_in_body)?),
                    None => None,
                };
                let tau = law(time, &s, task.as_ref());
                // The torque motors' range clamps the law, as MuJoCo's ctrlrange does; the
                // joints' own viscous damping acts on top, as it does in MuJoCo.
                for (i, f) in qf.iter_mut().enumerate() {
                    *f = -self.robot_damping[i] * qd[i];
                }
                for i in 0..7 {
                    let [lo, hi] = self.torque_range[i];
                    qf[self.arm[i]] += if tau[i].is_finite() { tau[i].clamp(lo, hi) } else { 0.0 };
                }
                robot.call_method1("set_qf", (f32_array(py, &qf)?,))?;
                for (art, d) in &self.damped {
                    let art = art.bind(py);
                    let v = f64s(&art.call_method0("get_qvel")?)?;
                    let f: Vec<f64> = v.iter().zip(d).map(|(v, d)| -d * v).collect();
                    art.call_method1("set_qf", (f32_array(py, &f)?,))?;
                }
                let t = std::time::Instant::now();
                scene.call_method0("step")?;
                *in_engine += t.elapsed().as_secs_f64();
                self.steps += 1;
            }
            if !self.objects_finite(py)? {
                return Ok(Some(self.time()));
            }
            Ok(None)
        })
        .map_err(py_err)
    }

    /// The step loop, timed as the episode's physics, its blow-up an error.
    fn timed_steps(&mut self, steps: usize, task_model: Option<&TaskModel>, law: &mut Law<'_>) -> Result<(), SimError> {
        let started = super::LoopStart::now();
        let mut in_engine = 0.0;
        let unstable = self.step_loop(steps, task_model, law, &mut in_engine);
        self.busy.add_physics(started, in_engine, steps);
        match unstable? {
            Some(time_s) => Err(SimError::Unstable { time_s }),
            None => Ok(()),
        }
    }

    /// Depth, labels and (when asked) RGB of the observation, in one render
    /// (`envs/sapien_scene.py`'s `World.render`).
    fn render_frame(&mut self, rgb: bool) -> Result<Frame, SimError> {
        Python::attach(|py| -> PyResult<Frame> {
            let world = self.world.bind(py);
            let (depth, labels, colours): (Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>) =
                world.call_method1("render", (rgb,))?.extract()?;
            let depth = depth.cast_into::<PyArrayDyn<f32>>()?;
            let (height, width) = (depth.shape()[0], depth.shape()[1]);
            let depth = depth.readonly().as_slice()?.to_vec();
            let labels = labels.cast_into::<PyArrayDyn<i32>>()?.readonly().as_slice()?.to_vec();
            let rgb = if rgb { Some(colours.cast_into::<PyArrayDyn<u8>>()?.readonly().as_slice()?.to_vec()) } else { None };
            Ok(Frame { width, height, depth, labels, rgb })
        })
        .map_err(py_err)
    }
}

impl Step for SapienEngine {
    fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    fn physics_dt(&self) -> f64 {
        self.dt
    }

    fn run(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState) -> [f64; 7]) -> Result<(), SimError> {
        self.timed_steps(steps, None, &mut |t, s, _| law(t, s))
    }

    fn run_task(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState, &TaskState) -> [f64; 7]) -> Result<(), SimError> {
        // Made on first use: a joint-controlled run never builds it.
        let model = match self.task_model.take() {
            Some(m) => m,
            None => Python::attach(|py| TaskModel::new(self.world.bind(py))).map_err(py_err)?,
        };
        let result = self.timed_steps(steps, Some(&model), &mut |t, s, task| law(t, s, task.expect("the loop reads it")));
        self.task_model = Some(model);
        result
    }

    /// robosuite's operational-space controller runs on MuJoCo's model only; the config refuses
    /// `control.controller: osc-robosuite` on this backend before an episode starts.
    fn run_pose(&mut self, _steps: usize, _reference: &mut dyn FnMut(f64) -> Isometry3<f64>) -> Result<(), SimError> {
        Err(SimError::Unsupported {
            backend: Backend::Sapien,
            what: "robosuite's operational-space controller (use control.controller: osc or joint)",
        })
    }
}

impl Inspect for SapienEngine {
    fn arm_state(&self) -> Result<ArmState, SimError> {
        Python::attach(|py| -> PyResult<ArmState> {
            let (q, qd, bias) = self.robot_state(self.robot.bind(py))?;
            Ok(self.arm_from(&q, &qd, &bias))
        })
        .map_err(py_err)
    }

    fn tcp_pose(&self) -> Result<Isometry3<f64>, SimError> {
        Ok(self.body_pose(&self.tcp_body)? * self.tcp_in_body)
    }

    fn finger_opening(&self) -> Result<f64, SimError> {
        Python::attach(|py| -> PyResult<f64> {
            let q = f64s(&self.robot.bind(py).call_method0("get_qpos")?)?;
            Ok((q[self.fingers[0]] - q[self.fingers[1]]) / 2.0)
        })
        .map_err(py_err)
    }

    fn body_pose(&self, body: &str) -> Result<Isometry3<f64>, SimError> {
        Python::attach(|py| -> Result<Isometry3<f64>, SimError> {
            iso(&self.entity(py, body)?.call_method0("get_pose").map_err(py_err)?).map_err(py_err)
        })
    }

    fn body_speed(&self, body: &str) -> Result<f64, SimError> {
        Python::attach(|py| -> Result<f64, SimError> {
            let e = self.entity(py, body)?;
            (|| -> PyResult<f64> {
                let physx = py.import("sapien")?.getattr("physx")?;
                let c = e.call_method1("find_component_by_type", (physx.getattr("PhysxRigidBodyComponent")?,))?;
                // PhysX reports the centre of mass's velocity; the body frame's origin (what
                // MuJoCo's mj_objectVelocity reports) moves at v + ω × (origin − com).
                let v = f64s(&c.call_method0("get_linear_velocity")?)?;
                let w = f64s(&c.call_method0("get_angular_velocity")?)?;
                let pose = iso(&e.call_method0("get_pose")?)?;
                let com = pose * Point3::from(Vector3::from_vec(f64s(&c.call_method0("get_cmass_local_pose")?.getattr("p")?)?));
                let r = pose.translation.vector - com.coords;
                let origin = Vector3::new(v[0], v[1], v[2]) + Vector3::new(w[0], w[1], w[2]).cross(&r);
                Ok(origin.norm())
            })()
            .map_err(py_err)
        })
    }

    fn joint_q(&self, joint: &str) -> Result<f64, SimError> {
        let j = self.joint(joint)?;
        Python::attach(|py| -> PyResult<f64> { Ok(f64s(&j.art.bind(py).call_method0("get_qpos")?)?[j.index]) }).map_err(py_err)
    }

    fn joint_axis(&self, joint: &str) -> Result<(Point3<f64>, Unit<Vector3<f64>>), SimError> {
        let j = self.joint(joint)?;
        Python::attach(|py| -> PyResult<(Point3<f64>, Unit<Vector3<f64>>)> {
            // The joint frame on the child's side, as MuJoCo's xanchor (which moves with a slide's
            // child); PhysX joints act along their frame's x.
            let jb = j.joint.bind(py);
            let child = iso(&jb.call_method0("get_child_link")?.getattr("entity")?.call_method0("get_pose")?)?;
            let frame = child * iso(&jb.call_method0("get_pose_in_child")?)?;
            Ok((Point3::from(frame.translation.vector), Unit::new_normalize(frame.rotation * Vector3::x())))
        })
        .map_err(py_err)
    }

    fn joint_range(&self, joint: &str) -> Result<[f64; 2], SimError> {
        let j = self.joint(joint)?;
        Python::attach(|py| -> PyResult<[f64; 2]> {
            let l = f64s(&j.joint.bind(py).call_method0("get_limits")?)?;
            Ok([l[0], l[1]])
        })
        .map_err(py_err)
    }

    fn label(&self, name: &str) -> Option<i32> {
        self.labels.get(name).copied()
    }

    fn robot_labels(&self) -> Vec<i32> {
        self.robot_labels.clone()
    }
}

impl Render for SapienEngine {
    fn render(&mut self, rgb: bool) -> Result<Frame, SimError> {
        let started = std::time::Instant::now();
        let frame = self.render_frame(rgb);
        self.busy.render_s += started.elapsed().as_secs_f64();
        self.busy.renders += 1;
        frame
    }

    fn render_view(&mut self, _view: &crate::sim::View) -> Result<Vec<u8>, SimError> {
        Err(SimError::Unsupported { backend: Backend::Sapien, what: "viewer-camera rendering (rollout videos)" })
    }
}

impl Engine for SapienEngine {
    fn busy(&self) -> EngineTime {
        self.busy
    }
}

impl Stage for SapienEngine {
    fn set_arm(&mut self, q: &[f64; 7]) -> Result<(), SimError> {
        Python::attach(|py| {
            let dofs: Vec<(usize, f64)> = (0..7).map(|i| (self.arm[i], q[i])).collect();
            self.place(py, self.robot.bind(py), &dofs)
        })
        .map_err(py_err)
    }

    fn set_fingers(&mut self, opening_m: Option<f64>, command: Fingers) -> Result<(), SimError> {
        Python::attach(|py| -> PyResult<()> {
            if let Some(o) = opening_m {
                let o = o.clamp(0.0, FINGER_OPEN_M);
                self.place(py, self.robot.bind(py), &[(self.fingers[0], o), (self.fingers[1], -o)])?;
            }
            let target = if command == Fingers::Open { FINGER_OPEN_M } else { 0.0 };
            self.finger_joints[0].bind(py).call_method1("set_drive_target", (target,))?;
            self.finger_joints[1].bind(py).call_method1("set_drive_target", (-target,))?;
            Ok(())
        })
        .map_err(py_err)
    }

    fn set_joint(&mut self, joint: &str, q: f64) -> Result<(), SimError> {
        let j = self.joint(joint)?;
        Python::attach(|py| self.place(py, j.art.bind(py), &[(j.index, q)])).map_err(py_err)
    }

    fn set_free_pose(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError> {
        let art = self.free.get(body).ok_or_else(|| SimError::UnknownName { kind: "free body", name: body.into() })?;
        Python::attach(|py| -> PyResult<()> {
            let zero = vec![0.0f64; 3];
            match art {
                Some(a) => {
                    let a = a.bind(py);
                    a.call_method1("set_root_pose", (to_pose(py, pose)?,))?;
                    a.call_method1("set_root_linear_velocity", (zero.clone(),))?;
                    a.call_method1("set_root_angular_velocity", (zero,))?;
                    let dof: usize = a.getattr("dof")?.extract()?;
                    a.call_method1("set_qvel", (f32_array(py, &vec![0.0; dof])?,))?;
                }
                None => {
                    let e = self.entities[body].bind(py);
                    e.call_method1("set_pose", (to_pose(py, pose)?,))?;
                    let c = e.call_method1(
                        "find_component_by_type",
                        (py.import("sapien")?.getattr("physx")?.getattr("PhysxRigidDynamicComponent")?,),
                    )?;
                    c.call_method1("set_linear_velocity", (zero.clone(),))?;
                    c.call_method1("set_angular_velocity", (zero,))?;
                }
            }
            Ok(())
        })
        .map_err(py_err)
    }

    fn set_weightless(&mut self, body: &str, on: bool) -> Result<(), SimError> {
        let art = self.free.get(body).ok_or_else(|| SimError::UnknownName { kind: "free body", name: body.into() })?;
        Python::attach(|py| -> PyResult<()> {
            let components: Vec<Bound<'_, PyAny>> = match art {
                Some(a) => a.bind(py).call_method0("get_links")?.try_iter()?.collect::<PyResult<_>>()?,
                None => {
                    let rigid = py.import("sapien")?.getattr("physx")?.getattr("PhysxRigidDynamicComponent")?;
                    vec![self.entities[body].bind(py).call_method1("find_component_by_type", (rigid,))?]
                }
            };
            for c in components {
                c.setattr("disable_gravity", on)?;
            }
            Ok(())
        })
        .map_err(py_err)
    }

    fn set_attached(&mut self, _bodies: &[String], _on: bool) -> Result<(), SimError> {
        Err(SimError::Unsupported { backend: Backend::Sapien, what: "the cloth's assisted grasp" })
    }

    fn move_kinematic(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError> {
        Python::attach(|py| -> Result<(), SimError> {
            let e = self.entity(py, body)?;
            let moved = (|| -> PyResult<bool> {
                let rigid = py.import("sapien")?.getattr("physx")?.getattr("PhysxRigidDynamicComponent")?;
                let c = e.call_method1("find_component_by_type", (rigid,))?;
                if c.is_none() || !c.getattr("kinematic")?.extract::<bool>()? {
                    return Ok(false);
                }
                c.call_method1("set_kinematic_target", (to_pose(py, pose)?,))?;
                Ok(true)
            })()
            .map_err(py_err)?;
            if moved {
                Ok(())
            } else {
                Err(SimError::UnknownName { kind: "kinematic body", name: body.into() })
            }
        })
    }
}

impl Posing for SapienEngine {
    fn place_kinematic(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError> {
        Python::attach(|py| -> Result<(), SimError> {
            let e = self.entity(py, body)?;
            e.call_method1("set_pose", (to_pose(py, pose).map_err(py_err)?,)).map_err(py_err)?;
            Ok(())
        })
    }

    fn set_cloth_vertices(&mut self, _cloth: &str, _positions: &[Point3<f64>]) -> Result<(), SimError> {
        Err(SimError::Unsupported { backend: Backend::Sapien, what: "posing the cloth" })
    }
}

impl Floor for SapienEngine {
    fn floor(&mut self, _steps: u64, _renders: u64) -> Result<EngineTime, SimError> {
        Err(SimError::Unsupported { backend: Backend::Sapien, what: "the bare-engine floor (flowbench perf)" })
    }
}

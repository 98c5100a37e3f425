//! The MuJoCo backend: the scene's MJCF composed with robosuite's Panda, stepped through the
//! `mujoco` Python bindings from Rust (pyo3), with the control law evaluated in Rust each step.

use std::collections::HashMap;
use std::sync::OnceLock;
use std::time::Instant;

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyModule;

use super::config::ClothStep;
use super::python::{describe, init};
use super::{mjcf, ArmState, Engine, EngineTime, Floor, Frame, Inspect, Posing, Render, SimError, Stage, Step, TaskState};
use crate::scene::{Fingers, SceneDesc};

mod cull;
mod floor;
mod model;
mod render;
mod task;
mod template_cache;
mod templates;
use model::{f64s, ints, Names, RobotIndices};
use render::{Colour, DepthMap, View, ViewerState};
use task::{TaskIndex, TaskReader};
pub use templates::{cache_dir, template_cache_at, CACHE_VAR};

/// Finger position targets: joint 1 opens towards +, joint 2 towards − (robosuite's gripper).
const FINGER_OPEN_M: f64 = 0.04;

fn py_err(e: PyErr) -> SimError {
    Python::attach(|py| SimError::Python(describe(py, &e)))
}

/// The robot-only MJCF (robosuite's Panda and gripper), built once per process.
pub fn robot_mjcf() -> Result<&'static str, SimError> {
    // As for `python::init`: the first failure is kept as text, since a PyErr cannot be shared.
    static XML: OnceLock<Result<String, String>> = OnceLock::new();
    init()?;
    let r = XML.get_or_init(|| {
        Python::attach(|py| -> PyResult<String> { py.import("envs.mujoco_scene")?.getattr("robot_xml")?.call0()?.extract() })
            .map_err(|e| Python::attach(|py| describe(py, &e)))
    });
    r.as_deref().map_err(|e| SimError::Python(e.clone()))
}

/// A control law that may call into Python: (interpreter, time, arm state, the task state when
/// the loop reads it) → motor torques.
type PyTorques<'a> = dyn FnMut(Python<'_>, f64, &ArmState, Option<&TaskState>) -> PyResult<[f64; 7]> + 'a;

/// What one step loop spent inside MuJoCo's step calls, and its solver's iterations.
#[derive(Default)]
struct LoopCount {
    in_engine_s: f64,
    solver_iterations: u64,
}

/// The last step's solver iterations: its slowest island's (the cloth's, in a fold), none
/// without constraints. MuJoCo keeps one count per island and leaves those past `nisland` stale.
fn solver_iterations(d: &Bound<'_, PyAny>, niter: &Bound<'_, PyArrayDyn<i32>>) -> PyResult<u64> {
    if d.getattr("nefc")?.extract::<usize>()? == 0 {
        return Ok(0);
    }
    let islands = d.getattr("nisland")?.extract::<usize>()?.max(1);
    // SAFETY: a view into MjData's buffer, read while the GIL is held.
    let counts = unsafe { niter.as_slice()? };
    Ok(counts[..islands.min(counts.len())].iter().copied().max().unwrap_or(0).max(0) as u64)
}

pub struct MujocoEngine {
    mj: Py<PyModule>,
    m: Py<PyAny>,
    d: Py<PyAny>,
    /// The handle `m` goes back to the worker's kept models with (`model::give_back`).
    kept: Py<PyAny>,
    view: Option<View>,
    /// The viewer camera of rollout videos, made on the first video frame.
    viewer: Option<ViewerState>,
    depth_map: DepthMap,
    camera: String,
    width: usize,
    height: usize,
    arm_qpos: [usize; 7],
    arm_dof: [usize; 7],
    arm_ctrl: [usize; 7],
    arm_ctrl_range: [[f64; 2]; 7],
    finger_qpos: [usize; 2],
    finger_dof: [usize; 2],
    finger_ctrl: [usize; 2],
    tcp_site: usize,
    task_index: TaskIndex,
    bodies: HashMap<String, usize>,
    joints: HashMap<String, usize>,
    flex: HashMap<String, usize>,
    geom_body: Vec<i32>,
    nbody: usize,
    robot_labels: Vec<i32>,
    equalities: HashMap<String, usize>,
    dt: f64,
    busy: EngineTime,
    /// robosuite's OSC on this model and data (envs/mujoco_osc.py), made at the first `run_pose`.
    osc: Option<Py<PyAny>>,
}

impl Drop for MujocoEngine {
    fn drop(&mut self) {
        // Only a cache: a model not given back is compiled afresh the next time.
        Python::attach(|py| {
            let _ = model::give_back(py, self.m.bind(py), self.kept.bind(py));
        });
    }
}

impl MujocoEngine {
    /// Builds the model of one trial's scene: robosuite's Panda merged with the scene fragment,
    /// stepped with `cloth`'s options when it has a cloth.
    pub fn new(scene: &SceneDesc, cloth: &ClothStep) -> Result<Self, SimError> {
        // Sets the interpreter up and builds robosuite's Panda once, so a broken install fails here.
        robot_mjcf()?;
        let fragment = mjcf::scene_fragment(scene);
        Python::attach(|py| -> PyResult<Self> {
            let mj = py.import("mujoco")?;
            let (m, kept) = model::take(py, &mj, fragment, scene, cloth)?;
            let depth_map = model::depth_map(&m)?;
            let d = mj.getattr("MjData")?.call1((&m,))?;
            let RobotIndices { arm_qpos, arm_dof, arm_ctrl, arm_ctrl_range, finger_qpos, finger_dof, finger_ctrl, tcp_site } =
                RobotIndices::of(&m)?;
            let Names { bodies, nbody, robot_labels, joints, flex, equalities, geom_body } = Names::of(&mj, &m)?;
            let dt: f64 = m.getattr("opt")?.getattr("timestep")?.extract()?;
            let task_index = TaskIndex::of(&m, arm_dof, tcp_site)?;
            mj.getattr("mj_forward")?.call1((&m, &d))?;
            Ok(Self {
                mj: mj.unbind(),
                m: m.unbind(),
                d: d.unbind(),
                kept: kept.unbind(),
                view: None,
                viewer: None,
                depth_map,
                camera: scene.camera.name.clone(),
                width: scene.camera.width,
                height: scene.camera.height,
                arm_qpos,
                arm_dof,
                arm_ctrl,
                arm_ctrl_range,
                finger_qpos,
                finger_dof,
                finger_ctrl,
                tcp_site,
                task_index,
                bodies,
                joints,
                flex,
                geom_body,
                nbody,
                robot_labels,
                equalities,
                dt,
                busy: EngineTime::default(),
                osc: None,
            })
        })
        .map_err(py_err)
    }

    fn body_id(&self, name: &str) -> Result<usize, SimError> {
        self.bodies.get(name).copied().ok_or_else(|| SimError::UnknownName { kind: "body", name: name.into() })
    }

    fn joint_id(&self, name: &str) -> Result<usize, SimError> {
        self.joints.get(name).copied().ok_or_else(|| SimError::UnknownName { kind: "joint", name: name.into() })
    }

    fn timed_render(&mut self, colour: Colour) -> Result<Frame, SimError> {
        let started = std::time::Instant::now();
        let frame = self.render_frame(colour);
        self.busy.render_s += started.elapsed().as_secs_f64();
        self.busy.renders += 1;
        frame
    }

    fn forward(&self, py: Python<'_>) -> PyResult<()> {
        self.mj.bind(py).getattr("mj_forward")?.call1((self.m.bind(py), self.d.bind(py)))?;
        Ok(())
    }

    /// Runs `f` on a mutable view of one of MjData's arrays.
    fn with_data<R>(&self, py: Python<'_>, attr: &str, f: impl FnOnce(&mut [f64]) -> R) -> PyResult<R> {
        let a = self.d.bind(py).getattr(attr)?.cast_into::<PyArrayDyn<f64>>()?;
        // SAFETY: MjData owns the buffer; nothing else touches it while the GIL is held here.
        let s = unsafe { a.as_slice_mut()? };
        Ok(f(s))
    }

    fn read(&self, py: Python<'_>, attr: &str, at: usize, n: usize) -> PyResult<Vec<f64>> {
        self.with_data(py, attr, |s| s[at..at + n].to_vec())
    }

    /// `step_loop`, its time, steps and solver iterations counted in `busy`.
    fn counted_steps(&mut self, steps: usize, with_task: bool, torques: &mut PyTorques<'_>) -> Result<(), SimError> {
        let started = super::LoopStart::now();
        let mut count = LoopCount::default();
        let result = self.step_loop(steps, with_task, torques, &mut count);
        self.busy.add_physics(started, count.in_engine_s, steps);
        self.busy.solver_iterations += count.solver_iterations;
        result
    }

    /// The physics loop of `run`, `run_task` and `run_pose`: before each step, `torques(py, time,
    /// state, task)` gives the arm's motor commands (clamped to the motors' range), with the task
    /// state read only `with_task`. `count` gathers the seconds spent inside MuJoCo's two step
    /// calls and the solver's iterations.
    fn step_loop(&self, steps: usize, with_task: bool, torques: &mut PyTorques<'_>, count: &mut LoopCount) -> Result<(), SimError> {
        let result = Python::attach(|py| -> PyResult<Option<f64>> {
            let mj = self.mj.bind(py);
            let (m, d) = (self.m.bind(py), self.d.bind(py));
            let step1 = mj.getattr("mj_step1")?;
            let step2 = mj.getattr("mj_step2")?;
            let qpos = d.getattr("qpos")?.cast_into::<PyArrayDyn<f64>>()?;
            let qvel = d.getattr("qvel")?.cast_into::<PyArrayDyn<f64>>()?;
            let bias = d.getattr("qfrc_bias")?.cast_into::<PyArrayDyn<f64>>()?;
            let ctrl = d.getattr("ctrl")?.cast_into::<PyArrayDyn<f64>>()?;
            let niter = d.getattr("solver_niter")?.cast_into::<PyArrayDyn<i32>>()?;
            let reader = if with_task { Some(TaskReader::new(mj, m, d, self.task_index.clone())?) } else { None };
            let mut time: f64 = d.getattr("time")?.extract()?;
            for _ in 0..steps {
                // step1 computes positions, velocities and the bias forces for this instant; the
                // torques set between step1 and step2 act over the step (MuJoCo's split step).
                let t = Instant::now();
                step1.call1((m, d))?;
                count.in_engine_s += t.elapsed().as_secs_f64();
                let mut s = ArmState::default();
                {
                    // SAFETY: views into MjData's buffers, read while the GIL is held; none
                    // outlives its block, so none is alive while `torques` runs Python code.
                    let (qp, qv, b) = unsafe { (qpos.as_slice()?, qvel.as_slice()?, bias.as_slice()?) };
                    for i in 0..7 {
                        s.q[i] = qp[self.arm_qpos[i]];
                        s.qd[i] = qv[self.arm_dof[i]];
                        s.bias[i] = b[self.arm_dof[i]];
                    }
                }
                if s.q.iter().chain(s.qd.iter()).any(|x| !x.is_finite()) {
                    return Ok(Some(time));
                }
                let task = reader.as_ref().map(|r| r.read(m, d)).transpose()?;
                let tau = torques(py, time, &s, task.as_ref())?;
                {
                    // SAFETY: as above.
                    let c = unsafe { ctrl.as_slice_mut()? };
                    for i in 0..7 {
                        let [lo, hi] = self.arm_ctrl_range[i];
                        c[self.arm_ctrl[i]] = if tau[i].is_finite() { tau[i].clamp(lo, hi) } else { 0.0 };
                    }
                }
                let t = Instant::now();
                step2.call1((m, d))?;
                count.in_engine_s += t.elapsed().as_secs_f64();
                count.solver_iterations += solver_iterations(d, &niter)?;
                time += self.dt;
            }
            // Objects can blow up too, not only the arm.
            let qp = unsafe { qpos.as_slice()? };
            let qv = unsafe { qvel.as_slice()? };
            if qp.iter().chain(qv.iter()).any(|x| !x.is_finite() || x.abs() > 1e4) {
                return Ok(Some(time));
            }
            Ok(None)
        })
        .map_err(py_err)?;
        match result {
            Some(time_s) => Err(SimError::Unstable { time_s }),
            None => Ok(()),
        }
    }

    /// robosuite's operational-space controller for this model, made on first use so that its
    /// nullspace posture is the arm's configuration when OSC control starts (after the grasp phase).
    fn osc(&mut self) -> Result<Py<PyAny>, SimError> {
        if self.osc.is_none() {
            let c = Python::attach(|py| -> PyResult<Py<PyAny>> {
                Ok(py.import("envs.mujoco_osc")?.getattr("make")?.call1((self.m.bind(py), self.d.bind(py)))?.unbind())
            })
            .map_err(py_err)?;
            self.osc = Some(c);
        }
        Ok(Python::attach(|py| self.osc.as_ref().expect("made above").clone_ref(py)))
    }
}

impl Step for MujocoEngine {
    fn time(&self) -> f64 {
        Python::attach(|py| self.d.bind(py).getattr("time").and_then(|t| t.extract()).unwrap_or(f64::NAN))
    }

    fn physics_dt(&self) -> f64 {
        self.dt
    }

    fn run(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState) -> [f64; 7]) -> Result<(), SimError> {
        self.counted_steps(steps, false, &mut |_, t, s, _| Ok(law(t, s)))
    }

    fn run_task(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState, &TaskState) -> [f64; 7]) -> Result<(), SimError> {
        self.counted_steps(steps, true, &mut |_, t, s, task| Ok(law(t, s, task.expect("the loop reads it"))))
    }

    fn run_pose(&mut self, steps: usize, reference: &mut dyn FnMut(f64) -> Isometry3<f64>) -> Result<(), SimError> {
        let osc = self.osc()?;
        let torques = Python::attach(|py| -> PyResult<Py<PyAny>> { Ok(py.import("envs.mujoco_osc")?.getattr("torques")?.unbind()) })
            .map_err(py_err)?;
        self.counted_steps(steps, false, &mut |py, t, _, _| {
            let x = reference(t);
            let (p, r) = (x.translation.vector, x.rotation.scaled_axis());
            let goal = numpy::PyArray1::from_slice(py, &[p.x, p.y, p.z, r.x, r.y, r.z]);
            // robosuite's torques already carry qfrc_bias: nothing is added to them here.
            let tau = torques.bind(py).call1((osc.bind(py), goal))?.cast_into::<PyArrayDyn<f64>>()?;
            let tau = tau.readonly();
            let mut out = [0.0; 7];
            out.copy_from_slice(&tau.as_slice()?[..7]);
            Ok(out)
        })
    }
}

impl Inspect for MujocoEngine {
    fn arm_state(&self) -> Result<ArmState, SimError> {
        Python::attach(|py| -> PyResult<ArmState> {
            let mut s = ArmState::default();
            let qpos = self.read(py, "qpos", 0, self.arm_qpos[6] + 1)?;
            let qvel = self.read(py, "qvel", 0, self.arm_dof[6] + 1)?;
            let bias = self.read(py, "qfrc_bias", 0, self.arm_dof[6] + 1)?;
            for i in 0..7 {
                s.q[i] = qpos[self.arm_qpos[i]];
                s.qd[i] = qvel[self.arm_dof[i]];
                s.bias[i] = bias[self.arm_dof[i]];
            }
            Ok(s)
        })
        .map_err(py_err)
    }

    fn tcp_pose(&self) -> Result<Isometry3<f64>, SimError> {
        let s = self.tcp_site;
        Python::attach(|py| -> PyResult<Isometry3<f64>> {
            let p = self.read(py, "site_xpos", 3 * s, 3)?;
            let r = self.read(py, "site_xmat", 9 * s, 9)?;
            let m = nalgebra::Matrix3::from_row_slice(&r);
            let rot = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m));
            Ok(Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), rot))
        })
        .map_err(py_err)
    }

    fn finger_opening(&self) -> Result<f64, SimError> {
        Python::attach(|py| -> PyResult<f64> {
            let a = self.read(py, "qpos", self.finger_qpos[0], 1)?[0];
            let b = self.read(py, "qpos", self.finger_qpos[1], 1)?[0];
            Ok((a - b) / 2.0)
        })
        .map_err(py_err)
    }

    fn body_pose(&self, body: &str) -> Result<Isometry3<f64>, SimError> {
        let b = self.body_id(body)?;
        Python::attach(|py| -> PyResult<Isometry3<f64>> {
            let p = self.read(py, "xpos", 3 * b, 3)?;
            let q = self.read(py, "xquat", 4 * b, 4)?;
            Ok(Isometry3::from_parts(
                Translation3::new(p[0], p[1], p[2]),
                UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
            ))
        })
        .map_err(py_err)
    }

    fn body_speed(&self, body: &str) -> Result<f64, SimError> {
        let b = self.body_id(body)?;
        Python::attach(|py| -> PyResult<f64> {
            let mj = self.mj.bind(py);
            let np = py.import("numpy")?;
            let res = np.call_method1("zeros", (6,))?;
            let body_t = mj.getattr("mjtObj")?.getattr("mjOBJ_BODY")?;
            mj.getattr("mj_objectVelocity")?.call1((self.m.bind(py), self.d.bind(py), body_t, b, &res, 0))?;
            let v = res.cast_into::<PyArrayDyn<f64>>()?.readonly().as_slice()?.to_vec();
            Ok((v[3] * v[3] + v[4] * v[4] + v[5] * v[5]).sqrt())
        })
        .map_err(py_err)
    }

    fn joint_q(&self, joint: &str) -> Result<f64, SimError> {
        let j = self.joint_id(joint)?;
        Python::attach(|py| -> PyResult<f64> {
            let qadr = ints(self.m.bind(py), "jnt_qposadr")?[j] as usize;
            Ok(self.read(py, "qpos", qadr, 1)?[0])
        })
        .map_err(py_err)
    }

    fn joint_axis(&self, joint: &str) -> Result<(Point3<f64>, Unit<Vector3<f64>>), SimError> {
        let j = self.joint_id(joint)?;
        Python::attach(|py| -> PyResult<(Point3<f64>, Unit<Vector3<f64>>)> {
            let a = self.read(py, "xanchor", 3 * j, 3)?;
            let x = self.read(py, "xaxis", 3 * j, 3)?;
            Ok((Point3::new(a[0], a[1], a[2]), Unit::new_normalize(Vector3::new(x[0], x[1], x[2]))))
        })
        .map_err(py_err)
    }

    fn joint_range(&self, joint: &str) -> Result<[f64; 2], SimError> {
        let j = self.joint_id(joint)?;
        Python::attach(|py| -> PyResult<[f64; 2]> {
            let r = f64s(self.m.bind(py), "jnt_range")?;
            Ok([r[2 * j], r[2 * j + 1]])
        })
        .map_err(py_err)
    }

    fn label(&self, name: &str) -> Option<i32> {
        if let Some(b) = self.bodies.get(name) {
            return Some(*b as i32);
        }
        self.flex.get(name).map(|f| (self.nbody + f) as i32)
    }

    fn robot_labels(&self) -> Vec<i32> {
        self.robot_labels.clone()
    }
}

impl Render for MujocoEngine {
    fn render(&mut self, rgb: bool) -> Result<Frame, SimError> {
        self.timed_render(if rgb { Colour::Full } else { Colour::None })
    }

    fn render_without_robot_colour(&mut self) -> Result<Frame, SimError> {
        self.timed_render(Colour::WithoutRobot)
    }

    fn render_view(&mut self, view: &crate::sim::View) -> Result<Vec<u8>, SimError> {
        self.render_viewer(view)
    }
}

impl Engine for MujocoEngine {
    fn busy(&self) -> EngineTime {
        self.busy
    }
}

impl Stage for MujocoEngine {
    fn set_arm(&mut self, q: &[f64; 7]) -> Result<(), SimError> {
        Python::attach(|py| -> PyResult<()> {
            self.with_data(py, "qpos", |s| {
                for i in 0..7 {
                    s[self.arm_qpos[i]] = q[i];
                }
            })?;
            self.with_data(py, "qvel", |s| {
                for i in 0..7 {
                    s[self.arm_dof[i]] = 0.0;
                }
            })?;
            self.forward(py)
        })
        .map_err(py_err)
    }

    fn set_fingers(&mut self, opening_m: Option<f64>, command: Fingers) -> Result<(), SimError> {
        Python::attach(|py| -> PyResult<()> {
            if let Some(o) = opening_m {
                let o = o.clamp(0.0, FINGER_OPEN_M);
                self.with_data(py, "qpos", |s| {
                    s[self.finger_qpos[0]] = o;
                    s[self.finger_qpos[1]] = -o;
                })?;
                self.with_data(py, "qvel", |s| {
                    s[self.finger_dof[0]] = 0.0;
                    s[self.finger_dof[1]] = 0.0;
                })?;
            }
            let target = if command == Fingers::Open { FINGER_OPEN_M } else { 0.0 };
            self.with_data(py, "ctrl", |s| {
                s[self.finger_ctrl[0]] = target;
                s[self.finger_ctrl[1]] = -target;
            })?;
            self.forward(py)
        })
        .map_err(py_err)
    }

    fn set_joint(&mut self, joint: &str, q: f64) -> Result<(), SimError> {
        let j = self.joint_id(joint)?;
        Python::attach(|py| -> PyResult<()> {
            let m = self.m.bind(py);
            let qadr = ints(m, "jnt_qposadr")?[j] as usize;
            let dadr = ints(m, "jnt_dofadr")?[j] as usize;
            self.with_data(py, "qpos", |s| s[qadr] = q)?;
            self.with_data(py, "qvel", |s| s[dadr] = 0.0)?;
            self.forward(py)
        })
        .map_err(py_err)
    }

    fn set_free_pose(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError> {
        let b = self.body_id(body)?;
        Python::attach(|py| -> PyResult<Result<(), SimError>> {
            let m = self.m.bind(py);
            let jnt_adr = ints(m, "body_jntadr")?[b];
            if jnt_adr < 0 {
                return Ok(Err(SimError::UnknownName { kind: "free joint on body", name: body.into() }));
            }
            let j = jnt_adr as usize;
            let qadr = ints(m, "jnt_qposadr")?[j] as usize;
            let dadr = ints(m, "jnt_dofadr")?[j] as usize;
            let t = pose.translation.vector;
            let r = pose.rotation;
            self.with_data(py, "qpos", |s| {
                s[qadr..qadr + 7].copy_from_slice(&[t.x, t.y, t.z, r.w, r.i, r.j, r.k]);
            })?;
            self.with_data(py, "qvel", |s| s[dadr..dadr + 6].fill(0.0))?;
            self.forward(py)?;
            Ok(Ok(()))
        })
        .map_err(py_err)?
    }

    fn set_weightless(&mut self, body: &str, on: bool) -> Result<(), SimError> {
        let root = self.body_id(body)?;
        Python::attach(|py| -> PyResult<()> {
            let m = self.m.bind(py);
            let parent = ints(m, "body_parentid")?;
            let mass = f64s(m, "body_mass")?;
            let g = f64s(&m.getattr("opt")?, "gravity")?;
            // A body is in the subtree if its chain of parents reaches `root` (parents come first).
            let mut inside = vec![false; parent.len()];
            inside[root] = true;
            for b in root + 1..parent.len() {
                inside[b] = inside[parent[b] as usize];
            }
            self.with_data(py, "xfrc_applied", |s| {
                for (b, _) in inside.iter().enumerate().filter(|(_, &i)| i) {
                    // xfrc_applied acts at the body's centre of mass, where its weight does.
                    for k in 0..3 {
                        s[6 * b + k] = if on { -mass[b] * g[k] } else { 0.0 };
                    }
                }
            })
        })
        .map_err(py_err)
    }

    fn set_attached(&mut self, bodies: &[String], on: bool) -> Result<(), SimError> {
        let hand = self.body_pose(mjcf::HAND_BODY)?;
        let mut edits = Vec::new();
        for b in bodies {
            let name = b.rsplit('_').next().map(|v| format!("attach_{v}")).unwrap_or_default();
            let e = self.equalities.get(&name).copied().ok_or_else(|| SimError::UnknownName { kind: "equality", name: name.clone() })?;
            let p = self.body_pose(b)?.translation.vector;
            let anchor = hand.inverse_transform_point(&Point3::from(p));
            edits.push((e, anchor));
        }
        Python::attach(|py| -> PyResult<()> {
            let m = self.m.bind(py);
            let eq_data = m.getattr("eq_data")?.cast_into::<PyArrayDyn<f64>>()?;
            let ncol = eq_data.shape()[1];
            let active = self.d.bind(py).getattr("eq_active")?;
            for (e, anchor) in &edits {
                {
                    // SAFETY: MjModel's buffer, edited with the GIL held.
                    let s = unsafe { eq_data.as_slice_mut()? };
                    let row = &mut s[e * ncol..e * ncol + 6];
                    // A connect's data: the anchor in body1 (the hand), then in body2 (the vertex).
                    row.copy_from_slice(&[anchor.x, anchor.y, anchor.z, 0.0, 0.0, 0.0]);
                }
                active.set_item(*e, u8::from(on))?;
            }
            self.forward(py)
        })
        .map_err(py_err)
    }

    fn move_kinematic(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError> {
        let b = self.body_id(body)?;
        Python::attach(|py| -> PyResult<Result<(), SimError>> {
            let mocap = ints(self.m.bind(py), "body_mocapid")?[b];
            if mocap < 0 {
                return Ok(Err(SimError::UnknownName { kind: "kinematic body", name: body.into() }));
            }
            let k = mocap as usize;
            let (t, r) = (pose.translation.vector, pose.rotation);
            self.with_data(py, "mocap_pos", |s| s[3 * k..3 * k + 3].copy_from_slice(&[t.x, t.y, t.z]))?;
            self.with_data(py, "mocap_quat", |s| s[4 * k..4 * k + 4].copy_from_slice(&[r.w, r.i, r.j, r.k]))?;
            Ok(Ok(()))
        })
        .map_err(py_err)?
    }
}

impl Posing for MujocoEngine {
    fn place_kinematic(&mut self, body: &str, pose: &Isometry3<f64>) -> Result<(), SimError> {
        self.move_kinematic(body, pose)?;
        Python::attach(|py| self.forward(py)).map_err(py_err)
    }

    fn set_cloth_vertices(&mut self, cloth: &str, positions: &[Point3<f64>]) -> Result<(), SimError> {
        let ids = (0..positions.len()).map(|i| self.body_id(&format!("{cloth}_{i}"))).collect::<Result<Vec<_>, _>>()?;
        Python::attach(|py| -> PyResult<()> {
            let m = self.m.bind(py);
            let (jnt_adr, jnt_num, qpos_adr) = (ints(m, "body_jntadr")?, ints(m, "body_jntnum")?, ints(m, "jnt_qposadr")?);
            let axes = f64s(m, "jnt_axis")?;
            // A vertex body slides along its own axes: move each coordinate by the body-frame
            // displacement from where the vertex is now.
            let mut moves = Vec::new();
            for (&b, target) in ids.iter().zip(positions) {
                let p = self.read(py, "xpos", 3 * b, 3)?;
                let q = self.read(py, "xquat", 4 * b, 4)?;
                let r = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
                let local = r.inverse() * (target.coords - Vector3::new(p[0], p[1], p[2]));
                for j in jnt_adr[b]..jnt_adr[b] + jnt_num[b] {
                    let a = Vector3::new(axes[3 * j as usize], axes[3 * j as usize + 1], axes[3 * j as usize + 2]);
                    moves.push((qpos_adr[j as usize] as usize, a.dot(&local)));
                }
            }
            self.with_data(py, "qpos", |s| moves.iter().for_each(|&(i, dq)| s[i] += dq))?;
            self.with_data(py, "qvel", |s| s.fill(0.0))?;
            self.forward(py)
        })
        .map_err(py_err)
    }
}

impl Floor for MujocoEngine {
    fn floor(&mut self, steps: u64, renders: u64) -> Result<EngineTime, SimError> {
        self.bare_floor(steps, renders)
    }
}

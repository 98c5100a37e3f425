//! The MuJoCo backend: the scene's MJCF composed with robosuite's Panda, stepped through the
//! `mujoco` Python bindings from Rust (pyo3), with the control law evaluated in Rust each step.
//! This file builds the engine from the scene (its model from `model.rs`); each part of the
//! engine's interface (`sim/engine.rs`) has its file: `step.rs`, `inspect.rs`, `render.rs`,
//! `stage.rs`, `pose.rs` and `bare_engine.rs`.

use std::collections::HashMap;
use std::sync::OnceLock;

use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyModule;

use super::config::ClothStep;
use super::python::{describe, init};
use super::{mjcf, Engine, EngineTime, SimError};
use crate::scene::SceneDesc;

mod bare_engine;
mod cull;
mod gl;
mod inspect;
mod kept_counts;
mod model;
mod pose;
mod prepass;
mod prepass_child;
mod render;
mod render_state;
mod stage;
mod step;
mod task;
mod template_cache;
mod template_index;
mod templates;
mod viewer;
pub use kept_counts::{scene_counts, SceneCounts};
use model::{Names, RobotIndices};
pub use prepass::{prepare_templates, PrepassError, TemplatePrepass, PREPASS_COMMAND};
pub use prepass_child::serve_prepass;
use render::DepthMap;
use render_state::RenderState;
use task::TaskIndex;
pub use templates::{cache_dir, template_cache_at, CACHE_VAR};
use viewer::ViewerState;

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

pub struct MujocoEngine {
    mj: Py<PyModule>,
    m: Py<PyAny>,
    d: Py<PyAny>,
    /// The handle `m` goes back to the worker's kept models with (`model::give_back`).
    kept: Py<PyAny>,
    view: Option<RenderState>,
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
    /// The states `bare_mark` marked, each with the steps run from it (perf's floor alone).
    bare_marks: Vec<(Py<PyAny>, u64)>,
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
                bare_marks: Vec::new(),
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
}

impl Engine for MujocoEngine {
    fn busy(&self) -> EngineTime {
        self.busy
    }
}

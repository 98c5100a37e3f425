//! Building the MuJoCo model of one trial: the scene's MJCF fragment composed with robosuite's
//! Panda, the solver options every scene gets, and the addresses of the robot's joints, motors
//! and bodies that the engine reads and writes each step.

use std::collections::HashMap;

use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyModule;

use super::render::DepthMap;
use crate::scene::SceneDesc;
use crate::sim::config::ClothStep;

const ARM_JOINTS: [&str; 7] =
    ["robot0_joint1", "robot0_joint2", "robot0_joint3", "robot0_joint4", "robot0_joint5", "robot0_joint6", "robot0_joint7"];
const ARM_MOTORS: [&str; 7] =
    ["robot0_torq_j1", "robot0_torq_j2", "robot0_torq_j3", "robot0_torq_j4", "robot0_torq_j5", "robot0_torq_j6", "robot0_torq_j7"];
const FINGER_JOINTS: [&str; 2] = ["gripper0_finger_joint1", "gripper0_finger_joint2"];
const FINGER_ACTUATORS: [&str; 2] = ["gripper0_gripper_finger_joint1", "gripper0_gripper_finger_joint2"];
const TCP_SITE: &str = "gripper0_grip_site";
pub(super) fn id_of(m: &Bound<'_, PyAny>, kind: &str, name: &str) -> PyResult<usize> {
    m.call_method1(kind, (name,))?.getattr("id")?.extract()
}

/// Names of every object of one type (`mjOBJ_BODY`, …), by id.
fn names(mj: &Bound<'_, PyModule>, m: &Bound<'_, PyAny>, obj: &str, count: &str) -> PyResult<Vec<String>> {
    let n: usize = m.getattr(count)?.extract()?;
    let t = mj.getattr("mjtObj")?.getattr(obj)?;
    let id2name = mj.getattr("mj_id2name")?;
    (0..n).map(|i| Ok(id2name.call1((m, &t, i))?.extract::<Option<String>>()?.unwrap_or_default())).collect()
}

pub(super) fn f64s(obj: &Bound<'_, PyAny>, attr: &str) -> PyResult<Vec<f64>> {
    let a = obj.getattr(attr)?.cast_into::<PyArrayDyn<f64>>()?;
    Ok(a.readonly().as_slice()?.to_vec())
}

pub(super) fn ints(obj: &Bound<'_, PyAny>, attr: &str) -> PyResult<Vec<i64>> {
    let np = obj.py().import("numpy")?;
    let a = np.call_method1("asarray", (obj.getattr(attr)?, "int64"))?.cast_into::<PyArrayDyn<i64>>()?;
    Ok(a.readonly().as_slice()?.to_vec())
}

/// The trial's model, with the integrator, solver and offscreen buffer every scene gets, and the
/// handle to give it back with when the engine is done (`envs/mujoco_models.py`: a model kept
/// from an earlier trial of the same structure, or its template from the cache on disk, edited to
/// this one, else a fresh compile).
pub(super) fn take<'py>(
    py: Python<'py>,
    mj: &Bound<'py, PyModule>,
    fragment: String,
    scene: &SceneDesc,
    cloth: &ClothStep,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    // A debugging aid: the composed model, to open in MuJoCo's viewer.
    if let Some(path) = std::env::var_os("FLOWBENCH_DUMP_MJCF") {
        let xml: String = py.import("envs.mujoco_scene")?.getattr("compose")?.call1((&fragment,))?.extract()?;
        let _ = std::fs::write(path, &xml);
    }
    // The cloth's equality constraints name the robot's hand, which the objects alone lack.
    let editable = scene.cloth.is_none();
    let templates = super::templates::process_cache(py);
    let (m, handle): (Bound<'py, PyAny>, Bound<'py, PyAny>) =
        py.import("envs.mujoco_models")?.getattr("take")?.call1((fragment, editable, templates))?.extract()?;
    set_options(mj, &m, scene, cloth)?;
    Ok((m, handle))
}

/// Gives a model back to the worker's kept models, to be edited for a later trial.
pub(super) fn give_back(py: Python<'_>, m: &Bound<'_, PyAny>, handle: &Bound<'_, PyAny>) -> PyResult<()> {
    py.import("envs.mujoco_models")?.getattr("give_back")?.call1((m, handle))?;
    Ok(())
}

fn set_options(mj: &Bound<'_, PyModule>, m: &Bound<'_, PyAny>, scene: &SceneDesc, cloth: &ClothStep) -> PyResult<()> {
    // implicitfast keeps the cloth's bending stable at 2 ms (docs/backends.md); same for every scene.
    let integ = mj.getattr("mjtIntegrator")?.getattr("mjINT_IMPLICITFAST")?;
    m.getattr("opt")?.setattr("integrator", integ)?;
    // Only scenes with a flex take the cloth's options; the rigid tasks keep robosuite's (Newton).
    let nflex: usize = m.getattr("nflex")?.extract()?;
    if nflex > 0 {
        cloth_options(mj, &m.getattr("opt")?, cloth)?;
    }
    let vis_global = m.getattr("vis")?.getattr("global_")?;
    vis_global.setattr("offwidth", scene.camera.width.max(640))?;
    vis_global.setattr("offheight", scene.camera.height.max(480))?;
    // No multisampling: the segmentation pass draws without it anyway (the same pixels,
    // measured), and resolving a 4× buffer on every read-back tripled its cost on the CPU.
    m.getattr("vis")?.getattr("quality")?.setattr("offsamples", 0)?;
    Ok(())
}

/// Sets every option `cloth` has, so that a model loaded from a template steps as a fresh
/// compile does. The default's reasons, and what the others cost, are in docs/perf.md ("The
/// cloth's physics step"): a cloth adds 3 DoFs per vertex (11×11: 363), and Newton factorises the
/// nv×nv constraint Hessian every step; elliptic cones stay because pyramidal ones add friction
/// rows and, with a mocap hand, let the cloth's lower half slide off.
fn cloth_options(mj: &Bound<'_, PyModule>, opt: &Bound<'_, PyAny>, cloth: &ClothStep) -> PyResult<()> {
    opt.setattr("solver", mj.getattr("mjtSolver")?.getattr(cloth.solver.mujoco_name())?)?;
    opt.setattr("iterations", cloth.iterations)?;
    opt.setattr("tolerance", cloth.tolerance)?;
    opt.setattr("ls_iterations", cloth.ls_iterations)?;
    opt.setattr("ls_tolerance", cloth.ls_tolerance)?;
    opt.setattr("cone", mj.getattr("mjtCone")?.getattr(cloth.cone.mujoco_name())?)?;
    opt.setattr("impratio", cloth.impratio)?;
    opt.setattr("noslip_iterations", cloth.noslip_iterations)?;
    let no_warmstart: i64 = mj.getattr("mjtDisableBit")?.getattr("mjDSBL_WARMSTART")?.extract()?;
    let flags: i64 = opt.getattr("disableflags")?.extract()?;
    opt.setattr("disableflags", if cloth.warmstart { flags & !no_warmstart } else { flags | no_warmstart })?;
    opt.setattr("timestep", cloth.timestep_s)?;
    Ok(())
}

/// The model's depth-buffer mapping, for linear depth.
pub(super) fn depth_map(m: &Bound<'_, PyAny>) -> PyResult<DepthMap> {
    let map = m.getattr("vis")?.getattr("map")?;
    Ok(DepthMap::new(m.getattr("stat")?.getattr("extent")?.extract()?, map.getattr("znear")?.extract()?, map.getattr("zfar")?.extract()?))
}

/// Where the arm's and the fingers' joints, dofs and motors sit in MjModel's and MjData's arrays.
pub(super) struct RobotIndices {
    pub arm_qpos: [usize; 7],
    pub arm_dof: [usize; 7],
    pub arm_ctrl: [usize; 7],
    pub arm_ctrl_range: [[f64; 2]; 7],
    pub finger_qpos: [usize; 2],
    pub finger_dof: [usize; 2],
    pub finger_ctrl: [usize; 2],
    pub tcp_site: usize,
}

impl RobotIndices {
    pub(super) fn of(m: &Bound<'_, PyAny>) -> PyResult<Self> {
        let jnt_qposadr = ints(m, "jnt_qposadr")?;
        let jnt_dofadr = ints(m, "jnt_dofadr")?;
        let ctrlrange = f64s(m, "actuator_ctrlrange")?;
        let mut r = RobotIndices {
            arm_qpos: [0; 7],
            arm_dof: [0; 7],
            arm_ctrl: [0; 7],
            arm_ctrl_range: [[0.0; 2]; 7],
            finger_qpos: [0; 2],
            finger_dof: [0; 2],
            finger_ctrl: [0; 2],
            tcp_site: 0,
        };
        for i in 0..7 {
            let j = id_of(m, "joint", ARM_JOINTS[i])?;
            r.arm_qpos[i] = jnt_qposadr[j] as usize;
            r.arm_dof[i] = jnt_dofadr[j] as usize;
            r.arm_ctrl[i] = id_of(m, "actuator", ARM_MOTORS[i])?;
            r.arm_ctrl_range[i] = [ctrlrange[2 * r.arm_ctrl[i]], ctrlrange[2 * r.arm_ctrl[i] + 1]];
        }
        for i in 0..2 {
            let j = id_of(m, "joint", FINGER_JOINTS[i])?;
            r.finger_qpos[i] = jnt_qposadr[j] as usize;
            r.finger_dof[i] = jnt_dofadr[j] as usize;
            r.finger_ctrl[i] = id_of(m, "actuator", FINGER_ACTUATORS[i])?;
        }
        r.tcp_site = id_of(m, "site", TCP_SITE)?;
        Ok(r)
    }
}

/// The model's bodies, joints, flexes and equalities by name, and the segmentation labels.
pub(super) struct Names {
    pub bodies: HashMap<String, usize>,
    pub nbody: usize,
    /// Every robot body's label (`robot0_…`, `gripper0_…`).
    pub robot_labels: Vec<i32>,
    pub joints: HashMap<String, usize>,
    pub flex: HashMap<String, usize>,
    pub equalities: HashMap<String, usize>,
    pub geom_body: Vec<i32>,
}

impl Names {
    pub(super) fn of(mj: &Bound<'_, PyModule>, m: &Bound<'_, PyAny>) -> PyResult<Self> {
        let by_name = |obj: &str, count: &str| -> PyResult<HashMap<String, usize>> {
            Ok(names(mj, m, obj, count)?.into_iter().enumerate().map(|(i, n)| (n, i)).collect())
        };
        let body_names = names(mj, m, "mjOBJ_BODY", "nbody")?;
        let robot_labels = body_names
            .iter()
            .enumerate()
            .filter(|(_, n)| n.starts_with("robot0_") || n.starts_with("gripper0_"))
            .map(|(i, _)| i as i32)
            .collect();
        Ok(Names {
            nbody: body_names.len(),
            bodies: body_names.into_iter().enumerate().map(|(i, n)| (n, i)).collect(),
            robot_labels,
            joints: by_name("mjOBJ_JOINT", "njnt")?,
            flex: by_name("mjOBJ_FLEX", "nflex")?,
            equalities: by_name("mjOBJ_EQUALITY", "neq")?,
            geom_body: ints(m, "geom_bodyid")?.into_iter().map(|b| b as i32).collect(),
        })
    }
}

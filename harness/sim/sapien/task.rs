//! The arm's `TaskState` in a SAPIEN scene: the TCP's pose from PhysX itself, its Jacobian and
//! the arm's mass matrix from Pinocchio's model of the same MJCF at PhysX's joint positions, the
//! fingers' included (`envs/sapien_task.py` says why SAPIEN's own calls will not do). The calls
//! are made from here, one each a step, rather than through a Python helper, whose numpy
//! indexing cost more than Pinocchio's kinematics and inertia together.

use nalgebra::{Isometry3, Quaternion, SMatrix, Translation3, UnitQuaternion};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

use crate::sim::TaskState;

pub(super) struct TaskModel {
    model: Py<PyAny>,
    data: Py<PyAny>,
    frame_jacobian: Py<PyAny>,
    crba: Py<PyAny>,
    local_world_aligned: Py<PyAny>,
    frame: usize,
    /// For each of Pinocchio's coordinates, the robot articulation's DoF it is.
    from_sapien: Vec<usize>,
    /// The arm joints' columns in Pinocchio's velocity vector.
    arm: [usize; 7],
}

impl TaskModel {
    pub(super) fn new(world: &Bound<'_, PyAny>) -> PyResult<Self> {
        let py = world.py();
        let pin = py.import("pinocchio")?;
        let (model, data, frame, from_sapien, arm): (Bound<'_, PyAny>, Bound<'_, PyAny>, usize, Vec<usize>, [usize; 7]) =
            py.import("envs.sapien_task")?.getattr("model_for")?.call1((world,))?.extract()?;
        Ok(Self {
            model: model.unbind(),
            data: data.unbind(),
            frame_jacobian: pin.getattr("computeFrameJacobian")?.unbind(),
            crba: pin.getattr("crba")?.unbind(),
            local_world_aligned: pin.getattr("ReferenceFrame")?.getattr("LOCAL_WORLD_ALIGNED")?.unbind(),
            frame,
            from_sapien,
            arm,
        })
    }

    /// The task state at the robot's joint positions `q` (SAPIEN's DoF order), with the TCP at
    /// `tcp` as PhysX has it.
    pub(super) fn read(&self, py: Python<'_>, q: &[f64], tcp: Isometry3<f64>) -> PyResult<TaskState> {
        let (m, d) = (self.model.bind(py), self.data.bind(py));
        let q_pin = PyArray1::from_iter(py, self.from_sapien.iter().map(|&i| q[i]));
        let j = self.frame_jacobian.bind(py).call1((m, d, &q_pin, self.frame, self.local_world_aligned.bind(py)))?;
        let j = j.cast_into::<PyArrayDyn<f64>>()?;
        let j = j.readonly();
        let js = j.as_slice()?;
        let nv = js.len() / 6;
        let jacobian = SMatrix::<f64, 6, 7>::from_fn(|r, c| js[r * nv + self.arm[c]]);
        let mass = self.crba.bind(py).call1((m, d, &q_pin))?.cast_into::<PyArrayDyn<f64>>()?;
        let mass = mass.readonly();
        let ms = mass.as_slice()?;
        // Pinocchio versions differ on whether crba fills the lower triangle: read the upper.
        let mass = SMatrix::<f64, 7, 7>::from_fn(|r, c| {
            let (a, b) = (self.arm[r.min(c)], self.arm[r.max(c)]);
            ms[a * nv + b]
        });
        Ok(TaskState { tcp, jacobian, mass })
    }
}

/// A PhysX pose (float32 `p` and `q` = w x y z) as an isometry, read without numpy's conversions:
/// once a physics step, where each conversion costs more than the read.
pub(super) fn pose_of(entity: &Bound<'_, PyAny>) -> PyResult<Isometry3<f64>> {
    let pose = entity.call_method0("get_pose")?;
    let p = pose.getattr("p")?.cast_into::<PyArrayDyn<f32>>()?;
    let q = pose.getattr("q")?.cast_into::<PyArrayDyn<f32>>()?;
    let (p, q) = (p.readonly(), q.readonly());
    let (p, q) = (p.as_slice()?, q.as_slice()?);
    let f = |x: f32| f64::from(x);
    Ok(Isometry3::from_parts(
        Translation3::new(f(p[0]), f(p[1]), f(p[2])),
        UnitQuaternion::from_quaternion(Quaternion::new(f(q[0]), f(q[1]), f(q[2]), f(q[3]))),
    ))
}

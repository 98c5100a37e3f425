//! The MuJoCo backend's state, read from MjData (`Inspect`).

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

use super::model::{f64s, ints};
use super::{py_err, MujocoEngine};
use crate::sim::{ArmState, Inspect, SimError};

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

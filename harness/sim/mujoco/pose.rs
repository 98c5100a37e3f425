//! The MuJoCo backend's posing for data generation (`Posing`): no physics step, only
//! `mj_forward` to bring the derived quantities up to date.

use nalgebra::{Isometry3, Point3, Quaternion, UnitQuaternion, Vector3};
use pyo3::prelude::*;

use super::model::{f64s, ints};
use super::{py_err, MujocoEngine};
use crate::sim::{Posing, SimError, Stage};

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

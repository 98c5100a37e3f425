//! The MuJoCo backend's privileged setters (`Stage`): MjData's positions, controls, applied
//! forces and mocap targets written directly, and the assisted grasp's equality constraints.

use nalgebra::{Isometry3, Point3};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::model::{f64s, ints};
use super::{py_err, MujocoEngine, FINGER_OPEN_M};
use crate::scene::Fingers;
use crate::sim::{mjcf, Inspect, SimError, Stage};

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

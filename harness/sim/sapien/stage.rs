//! The SAPIEN backend's privileged setters (`Stage`): articulations' joint positions and
//! drive targets, entities' poses and velocities, gravity and kinematic targets set directly.

use nalgebra::Isometry3;
use pyo3::prelude::*;

use super::{f32_array, py_err, to_pose, SapienEngine, FINGER_OPEN_M};
use crate::scene::Fingers;
use crate::sim::{Backend, SimError, Stage};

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

//! The SAPIEN backend's state, read from PhysX's entities and articulations (`Inspect`).

use nalgebra::{Isometry3, Point3, Unit, Vector3};
use pyo3::prelude::*;

use super::{f64s, iso, py_err, SapienEngine};
use crate::sim::{ArmState, Inspect, SimError};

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

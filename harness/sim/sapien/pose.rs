//! The SAPIEN backend's posing for data generation (`Posing`): a kinematic entity's pose set at
//! once; SAPIEN has no cloth to pose.

use nalgebra::{Isometry3, Point3};
use pyo3::prelude::*;

use super::{py_err, to_pose, SapienEngine};
use crate::sim::{Backend, Posing, SimError};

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

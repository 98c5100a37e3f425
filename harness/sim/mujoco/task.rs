//! The arm's `TaskState` from MuJoCo's own data, after `mj_step1` has computed this instant's
//! kinematics and inertia: the TCP site's pose, its Jacobian (`mj_jacSite`) and the arm's block
//! of the joint-space inertia `qM`, in which MuJoCo has already added the motors' armature.
//!
//! The block is read in place from `qM`'s sparse layout (row `i` holds `M[i][i]` at
//! `dof_Madr[i]`, then `M[i][parent]`, `M[i][grandparent]`, … along `dof_parentid`), not expanded
//! with `mj_fullM`: in a cloth scene that would be a 372 × 372 matrix at every step for the 49
//! numbers the law uses.

use nalgebra::{Isometry3, Matrix3, Rotation3, SMatrix, Translation3, UnitQuaternion};
use numpy::{PyArray2, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyModule;

use super::model::ints;
use crate::sim::TaskState;

/// Where the TCP site and the arm's inertia sit in MjModel's and MjData's arrays.
#[derive(Debug, Clone)]
pub(super) struct TaskIndex {
    site: usize,
    arm_dof: [usize; 7],
    /// `qM`'s index of `M[i][j]` for arm joints `i`, `j`; `None` where neither joint is an
    /// ancestor of the other (structurally zero; never so along the Panda's chain).
    mass_at: [[Option<usize>; 7]; 7],
}

impl TaskIndex {
    pub(super) fn of(m: &Bound<'_, PyAny>, arm_dof: [usize; 7], site: usize) -> PyResult<Self> {
        let madr = ints(m, "dof_Madr")?;
        let parent = ints(m, "dof_parentid")?;
        let mut mass_at = [[None; 7]; 7];
        for (i, &dof) in arm_dof.iter().enumerate() {
            // Walk up from the joint; the k-th ancestor's entry is k places after the diagonal.
            let (mut k, mut adr) = (dof as i64, madr[dof] as usize);
            while k >= 0 {
                if let Some(j) = arm_dof.iter().position(|&d| d as i64 == k) {
                    mass_at[i][j] = Some(adr);
                    mass_at[j][i] = Some(adr);
                }
                k = parent[k as usize];
                adr += 1;
            }
        }
        Ok(Self { site, arm_dof, mass_at })
    }
}

/// Reads the task state at each step of one step loop: the MjData views and the Jacobian's
/// buffers are made once per loop, as the loop makes its state views.
pub(super) struct TaskReader<'py> {
    index: TaskIndex,
    jac_site: Bound<'py, PyAny>,
    jacp: Bound<'py, PyArray2<f64>>,
    jacr: Bound<'py, PyArray2<f64>>,
    site_xpos: Bound<'py, PyArrayDyn<f64>>,
    site_xmat: Bound<'py, PyArrayDyn<f64>>,
    qm: Bound<'py, PyArrayDyn<f64>>,
}

impl<'py> TaskReader<'py> {
    pub(super) fn new(mj: &Bound<'py, PyModule>, m: &Bound<'py, PyAny>, d: &Bound<'py, PyAny>, index: TaskIndex) -> PyResult<Self> {
        let py = m.py();
        let nv: usize = m.getattr("nv")?.extract()?;
        Ok(Self {
            index,
            jac_site: mj.getattr("mj_jacSite")?,
            jacp: PyArray2::zeros(py, [3, nv], false),
            jacr: PyArray2::zeros(py, [3, nv], false),
            site_xpos: d.getattr("site_xpos")?.cast_into()?,
            site_xmat: d.getattr("site_xmat")?.cast_into()?,
            qm: d.getattr("qM")?.cast_into()?,
        })
    }

    /// The task state of the instant `mj_step1` last computed.
    pub(super) fn read(&self, m: &Bound<'py, PyAny>, d: &Bound<'py, PyAny>) -> PyResult<TaskState> {
        let TaskIndex { site, arm_dof, mass_at } = &self.index;
        self.jac_site.call1((m, d, &self.jacp, &self.jacr, *site))?;
        // SAFETY: views into MjData's buffers and the Jacobian's, read while the GIL is held and
        // no Python code runs.
        let (xpos, xmat, qm, jp, jr) = unsafe {
            (self.site_xpos.as_slice()?, self.site_xmat.as_slice()?, self.qm.as_slice()?, self.jacp.as_slice()?, self.jacr.as_slice()?)
        };
        let nv = jp.len() / 3;
        let p = &xpos[3 * site..3 * site + 3];
        let r = Matrix3::from_row_slice(&xmat[9 * site..9 * site + 9]);
        let tcp = Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        );
        let jacobian = SMatrix::<f64, 6, 7>::from_fn(|row, c| {
            let (rows, k) = if row < 3 { (jp, row) } else { (jr, row - 3) };
            rows[k * nv + arm_dof[c]]
        });
        let mass = SMatrix::<f64, 7, 7>::from_fn(|i, j| mass_at[i][j].map_or(0.0, |a| qm[a]));
        Ok(TaskState { tcp, jacobian, mass })
    }
}

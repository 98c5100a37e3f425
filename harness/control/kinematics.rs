//! Kinematics of the Panda with Pinocchio (through pyo3), built from the engine's own robot MJCF
//! so it matches by construction: FK of the TCP, its Jacobian, and damped-least-squares IK.

use std::collections::HashSet;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use nalgebra::{Isometry3, Matrix6, SMatrix, Translation3, UnitQuaternion, Vector6};
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

use crate::control::config::IkConfig;
use crate::sim::python::{describe, init};
use crate::spec::seed::SeedRng;

/// The TCP in Pinocchio: the `gripper0_eef` body, where robosuite's `grip_site` sits (at its
/// origin, unrotated). Pinocchio 4.1's MJCF parser attaches that site to the wrong body (10 cm
/// off), so the body frame is used; a test checks it against the engine's own site.
pub const TCP_FRAME: &str = "gripper0_eef";

#[derive(Debug, thiserror::Error)]
pub enum KinematicsError {
    #[error("pinocchio: {0}")]
    Python(String),
    #[error("the robot model has no frame `{0}`")]
    NoFrame(String),
}

fn py_err(e: PyErr) -> KinematicsError {
    Python::attach(|py| KinematicsError::Python(describe(py, &e)))
}

/// An IK solution, or the best attempt and how far it is from the target.
#[derive(Debug, Clone, PartialEq)]
pub struct IkResult {
    pub q: [f64; 7],
    pub converged: bool,
    pub pos_err_m: f64,
    pub rot_err_deg: f64,
}

pub struct Kinematics {
    model: Py<PyAny>,
    data: Py<PyAny>,
    /// Pinocchio's functions and the Jacobian's reference frame, looked up once: an IK solve
    /// calls them hundreds of times, and the lookups cost more than the 7-DoF kinematics.
    calls: PinCalls,
    frame: usize,
    pub lower: [f64; 7],
    pub upper: [f64; 7],
    /// The arm's start configuration before the grasp phase (robosuite's Panda init_qpos).
    pub home: [f64; 7],
    /// Wall time spent in IK solves since the model was built, ns (for the per-stage timings).
    ik_ns: AtomicU64,
}

impl Kinematics {
    /// Builds the model from the robot's MJCF text (written to a temporary file: Pinocchio's MJCF
    /// parser reads files).
    pub fn from_mjcf(xml: &str) -> Result<Self, KinematicsError> {
        init().map_err(|e| KinematicsError::Python(e.to_string()))?;
        // One file per call: tests build several solvers at once in one process.
        static BUILT: AtomicU64 = AtomicU64::new(0);
        let n = BUILT.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("flowbench_robot_{}_{n}.xml", std::process::id()));
        std::fs::write(&path, xml).map_err(|e| KinematicsError::Python(format!("writing {}: {e}", path.display())))?;
        let r = Python::attach(|py| -> PyResult<Result<Self, KinematicsError>> {
            let pin = py.import("pinocchio")?;
            let model = pin.getattr("buildModelFromMJCF")?.call1((path.to_string_lossy().as_ref(),))?;
            let data = model.call_method0("createData")?;
            let has: bool = model.call_method1("existFrame", (TCP_FRAME,))?.extract()?;
            if !has {
                return Ok(Err(KinematicsError::NoFrame(TCP_FRAME.into())));
            }
            let frame: usize = model.call_method1("getFrameId", (TCP_FRAME,))?.extract()?;
            let nq: usize = model.getattr("nq")?.extract()?;
            let lo = model.getattr("lowerPositionLimit")?.cast_into::<PyArrayDyn<f64>>()?.readonly().as_slice()?.to_vec();
            let hi = model.getattr("upperPositionLimit")?.cast_into::<PyArrayDyn<f64>>()?.readonly().as_slice()?.to_vec();
            let mut lower = [0.0; 7];
            let mut upper = [0.0; 7];
            lower.copy_from_slice(&lo[..7]);
            upper.copy_from_slice(&hi[..7]);
            let pi = std::f64::consts::PI;
            let home = [0.0, pi / 16.0, 0.0, -pi / 2.0 - pi / 3.0, 0.0, pi - 0.2, pi / 4.0];
            let calls = PinCalls {
                placements: placement_views(&data)?,
                q: PyArray1::zeros(py, nq, false).unbind(),
                joints_fk: pin.getattr("forwardKinematics")?.unbind(),
                frame_placement: pin.getattr("updateFramePlacement")?.unbind(),
                frame_jacobian: pin.getattr("computeFrameJacobian")?.unbind(),
                local_world_aligned: pin.getattr("ReferenceFrame")?.getattr("LOCAL_WORLD_ALIGNED")?.unbind(),
            };
            Ok(Ok(Self { model: model.unbind(), calls, data: data.unbind(), frame, lower, upper, home, ik_ns: AtomicU64::new(0) }))
        });
        let _ = std::fs::remove_file(&path);
        r.map_err(py_err)?
    }

    /// `q` as Pinocchio's configuration (the fingers at 0), written into the one array every call
    /// passes: making a new array each call cost a tenth of a kinematics call.
    fn full_q<'py>(&self, py: Python<'py>, q: &[f64; 7]) -> Bound<'py, PyArray1<f64>> {
        let a = self.calls.q.bind(py).clone();
        // SAFETY: the array is this model's own and never handed out; Pinocchio reads it only
        // during the call it is passed to, and the interpreter, held here, serialises the calls.
        unsafe { a.as_slice_mut() }.expect("a contiguous array of nq")[..7].copy_from_slice(q);
        a
    }

    /// The TCP pose in the robot base frame.
    pub fn fk(&self, q: &[f64; 7]) -> Result<Isometry3<f64>, KinematicsError> {
        self.frame_fk(self.frame, q)
    }

    /// The pose of any named frame (a body of the robot MJCF) in the base frame.
    pub fn frame_pose(&self, name: &str, q: &[f64; 7]) -> Result<Isometry3<f64>, KinematicsError> {
        self.frame_fk(self.frame_id(name)?, q)
    }

    fn frame_fk(&self, frame: usize, q: &[f64; 7]) -> Result<Isometry3<f64>, KinematicsError> {
        Python::attach(|py| -> PyResult<Isometry3<f64>> {
            let (m, d) = (self.model.bind(py), self.data.bind(py));
            self.calls.joints_fk.bind(py).call1((m, d, self.full_q(py, q)))?;
            self.frame_placement(py, frame)
        })
        .map_err(py_err)
    }

    /// World positions of the frames `ids` (from [`Kinematics::frame_ids`]) at `q`, one FK pass.
    /// The grasp search uses the arm's link origins as a skeleton to score occlusion, at every
    /// waypoint of every seed, so it looks the names up once per search.
    pub fn frame_positions(&self, q: &[f64; 7], ids: &[usize]) -> Result<Vec<nalgebra::Point3<f64>>, KinematicsError> {
        Python::attach(|py| -> PyResult<Vec<nalgebra::Point3<f64>>> {
            let (m, d) = (self.model.bind(py), self.data.bind(py));
            self.calls.joints_fk.bind(py).call1((m, d, self.full_q(py, q)))?;
            ids.iter().map(|&id| Ok(self.frame_placement(py, id)?.translation.vector.into())).collect()
        })
        .map_err(py_err)
    }

    /// Pinocchio's ids of the named frames; a missing frame is an error.
    pub fn frame_ids(&self, names: &[&str]) -> Result<Vec<usize>, KinematicsError> {
        names.iter().map(|n| self.frame_id(n)).collect()
    }

    fn frame_id(&self, name: &str) -> Result<usize, KinematicsError> {
        Python::attach(|py| -> PyResult<Option<usize>> {
            let m = self.model.bind(py);
            if !m.call_method1("existFrame", (name,))?.extract::<bool>()? {
                return Ok(None);
            }
            Ok(Some(m.call_method1("getFrameId", (name,))?.extract()?))
        })
        .map_err(py_err)?
        .ok_or_else(|| KinematicsError::NoFrame(name.into()))
    }

    /// FK and the 6×7 Jacobian of the TCP (linear rows first, in world-aligned axes):
    /// `computeFrameJacobian` runs the forward kinematics itself and stores the TCP's placement in
    /// `oMf` (the product `updateFramePlacement` computes, bit for bit), read there through views.
    fn fk_jacobian(&self, py: Python<'_>, q: &[f64; 7]) -> PyResult<(Isometry3<f64>, SMatrix<f64, 6, 7>)> {
        let (m, d) = (self.model.bind(py), self.data.bind(py));
        let ref_frame = self.calls.local_world_aligned.bind(py);
        let j = self.calls.frame_jacobian.bind(py).call1((m, d, self.full_q(py, q), self.frame, ref_frame))?;
        let j = j.cast_into::<PyArrayDyn<f64>>()?;
        // SAFETY: read at once, with the interpreter held: nothing can write the array meanwhile.
        // numpy's borrow tracking would cost a fifth of the call.
        let js = unsafe { j.as_slice()? };
        let nv = js.len() / 6;
        let jac = SMatrix::<f64, 6, 7>::from_fn(|r, c| js[r * nv + c]);
        Ok((self.stored_placement(py, self.frame), jac))
    }

    /// The placement of `frame` from the joint placements of the last kinematics pass:
    /// `updateFramePlacement` stores it in `oMf` (the product `framesForwardKinematics` and
    /// `computeFrameJacobian` store), read through views; the copy it returns goes unconverted
    /// (docs/perf.md, "IK's calls into Pinocchio").
    fn frame_placement(&self, py: Python<'_>, frame: usize) -> PyResult<Isometry3<f64>> {
        let (m, d) = (self.model.bind(py), self.data.bind(py));
        self.calls.frame_placement.bind(py).call1((m, d, frame))?;
        Ok(self.stored_placement(py, frame))
    }

    /// `oMf[frame]` as it is now, read through the views made with the data.
    fn stored_placement(&self, py: Python<'_>, frame: usize) -> Isometry3<f64> {
        let (rotation, translation) = &self.calls.placements[frame];
        // SAFETY: views into the data's own placements, read at once with the interpreter held:
        // no Pinocchio call runs meanwhile.
        let (r, t) = unsafe { (rotation.bind(py).as_array(), translation.bind(py).as_array()) };
        let rot = nalgebra::Matrix3::from_fn(|i, j| r[[i, j]]);
        let rot = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(rot));
        Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), rot)
    }

    /// Damped least squares from `seed`, clamped to the joint limits (less a small margin), with
    /// the redundant DoF pulled towards the seed itself.
    pub fn ik(&self, target: &Isometry3<f64>, seed: &[f64; 7], cfg: &IkConfig) -> Result<IkResult, KinematicsError> {
        self.ik_with_posture(target, seed, seed, cfg)
    }

    /// As `ik`, with the null space of the task pulled towards `posture`: the Panda has one
    /// redundant DoF, and without a posture the solutions drift into a joint limit over many
    /// small motions.
    pub fn ik_with_posture(
        &self,
        target: &Isometry3<f64>,
        seed: &[f64; 7],
        posture: &[f64; 7],
        cfg: &IkConfig,
    ) -> Result<IkResult, KinematicsError> {
        let started = Instant::now();
        let r = self.solve(target, seed, posture, cfg);
        self.ik_ns.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
        r
    }

    /// Wall time spent in IK solves since the model was built (timings only, never decisions).
    pub fn ik_seconds(&self) -> f64 {
        self.ik_ns.load(Ordering::Relaxed) as f64 * 1e-9
    }

    /// The solver, holding the interpreter for the whole solve: taking it for each of the
    /// solve's kinematics calls cost about a tenth of each call (docs/perf.md).
    fn solve(&self, target: &Isometry3<f64>, seed: &[f64; 7], posture: &[f64; 7], cfg: &IkConfig) -> Result<IkResult, KinematicsError> {
        Python::attach(|py| self.iterate(py, target, seed, posture, cfg, true)).map(|(r, _)| r).map_err(py_err)
    }

    /// The solution and the iterations run. An iteration's only state is q (the target, posture
    /// and gains are fixed), so a q that comes back, bit for bit, starts a cycle: the loop would
    /// go round it to the iteration cap, never converging (it did not the first time round) and
    /// never improving on `best`. `until_cycle` returns `best` there, what the cap would have
    /// returned; 44 % of the grasp search's failing solves ended in such a cycle
    /// (results/perf/2026-12-24-vm/grasp-search/). Without it the loop runs to the cap, as the
    /// unit test's reference.
    fn iterate(
        &self,
        py: Python<'_>,
        target: &Isometry3<f64>,
        seed: &[f64; 7],
        posture: &[f64; 7],
        cfg: &IkConfig,
        until_cycle: bool,
    ) -> PyResult<(IkResult, u32)> {
        let margin = 1e-3;
        let mut q = *seed;
        let mut best = IkResult { q, converged: false, pos_err_m: f64::INFINITY, rot_err_deg: f64::INFINITY };
        let mut seen = HashSet::new();
        for it in 0..cfg.max_iters {
            if until_cycle && !seen.insert(q.map(f64::to_bits)) {
                return Ok((best, it));
            }
            let (x, j) = self.fk_jacobian(py, &q)?;
            let dp = target.translation.vector - x.translation.vector;
            let dr = (target.rotation * x.rotation.inverse()).scaled_axis();
            let (pe, re) = (dp.norm(), dr.norm().to_degrees());
            if pe + re * 0.01 < best.pos_err_m + best.rot_err_deg * 0.01 {
                best = IkResult { q, converged: false, pos_err_m: pe, rot_err_deg: re };
            }
            if pe < cfg.tol_m && re < cfg.tol_deg {
                return Ok((IkResult { q, converged: true, pos_err_m: pe, rot_err_deg: re }, it + 1));
            }
            let mut err = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
            // Long jumps leave the region where the linearisation holds.
            let n = err.fixed_rows::<3>(0).norm();
            if n > 0.1 {
                err.fixed_rows_mut::<3>(0).scale_mut(0.1 / n);
            }
            let jjt: Matrix6<f64> = j * j.transpose() + Matrix6::identity() * cfg.damping.max(1e-9);
            let Some(inv) = jjt.try_inverse() else { return Ok((best, it + 1)) };
            let pinv = j.transpose() * inv;
            let null = SMatrix::<f64, 7, 7>::identity() - pinv * j;
            let pull = SMatrix::<f64, 7, 1>::from_fn(|i, _| 0.2 * (posture[i] - q[i]));
            let dq = pinv * err + null * pull;
            for i in 0..7 {
                q[i] = (q[i] + dq[i].clamp(-0.5, 0.5)).clamp(self.lower[i] + margin, self.upper[i] - margin);
            }
        }
        Ok((best, cfg.max_iters))
    }

    /// A uniformly random configuration within the limits.
    pub fn random_q(&self, rng: &mut SeedRng) -> [f64; 7] {
        // from_fn calls in index order, so the draws are those of a loop over the joints.
        std::array::from_fn(|i| rng.range(self.lower[i], self.upper[i]))
    }

    /// The smallest distance of any joint to its limit.
    pub fn margin(&self, q: &[f64; 7]) -> f64 {
        (0..7).map(|i| (q[i] - self.lower[i]).min(self.upper[i] - q[i])).fold(f64::INFINITY, f64::min)
    }
}

/// The Pinocchio functions the solver calls, bound once (see `Kinematics::calls`).
struct PinCalls {
    /// Views of each frame's placement in the data (`oMf[i]`'s rotation and translation), which
    /// Pinocchio's calls write in place.
    placements: Vec<PlacementView>,
    /// The configuration array every call passes (`full_q`).
    q: Py<PyArray1<f64>>,
    joints_fk: Py<PyAny>,
    frame_placement: Py<PyAny>,
    frame_jacobian: Py<PyAny>,
    local_world_aligned: Py<PyAny>,
}

/// A frame's rotation and translation in the data, as arrays over Pinocchio's own memory.
type PlacementView = (Py<PyArray2<f64>>, Py<PyArray1<f64>>);

/// The views of `PinCalls::placements`. eigenpy hands out an SE3's rotation and translation as
/// arrays over the C++ object's memory; a copy would never change, which a test rules out.
fn placement_views(data: &Bound<'_, PyAny>) -> PyResult<Vec<PlacementView>> {
    let placements = data.getattr("oMf")?;
    (0..placements.len()?)
        .map(|i| {
            let x = placements.get_item(i)?;
            Ok((
                x.getattr("rotation")?.cast_into::<PyArray2<f64>>()?.unbind(),
                x.getattr("translation")?.cast_into::<PyArray1<f64>>()?.unbind(),
            ))
        })
        .collect()
}

/// Distance between two poses: (metres, degrees).
pub fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let dr = (a.rotation.inverse() * b.rotation).angle().to_degrees();
    (dp, dr)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panda() -> Kinematics {
        Kinematics::from_mjcf(crate::sim::robot_mjcf().unwrap()).unwrap()
    }

    /// `updateFramePlacement`'s own answer, converted as the solver read it before the views.
    fn returned_placement(kin: &Kinematics, py: Python<'_>, frame: usize) -> Isometry3<f64> {
        let (m, d) = (kin.model.bind(py), kin.data.bind(py));
        let f = kin.calls.frame_placement.bind(py).call1((m, d, frame)).unwrap();
        let h: Vec<Vec<f64>> = f.getattr("homogeneous").unwrap().call_method0("tolist").unwrap().extract().unwrap();
        let rot = nalgebra::Matrix3::from_fn(|i, j| h[i][j]);
        let rot = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(rot));
        Isometry3::from_parts(Translation3::new(h[0][3], h[1][3], h[2][3]), rot)
    }

    /// The placements read through the views are the ones Pinocchio returns, bit for bit, after
    /// either call that writes them, and they follow every new configuration.
    #[test]
    fn placements_read_in_place_are_the_ones_pinocchio_returns() {
        let kin = panda();
        let mut rng = SeedRng::new(3);
        let link = kin.frame_ids(&["robot0_link3"]).unwrap()[0];
        Python::attach(|py| {
            let mut seen = Vec::new();
            for _ in 0..20 {
                let q = kin.random_q(&mut rng);
                let (x, _) = kin.fk_jacobian(py, &q).unwrap();
                assert_eq!(x, returned_placement(&kin, py, kin.frame), "the TCP at {q:?}");
                let (m, d) = (kin.model.bind(py), kin.data.bind(py));
                kin.calls.joints_fk.bind(py).call1((m, d, kin.full_q(py, &q))).unwrap();
                let l = kin.frame_placement(py, link).unwrap();
                assert_eq!(l, returned_placement(&kin, py, link), "link 3 at {q:?}");
                seen.push(x);
            }
            seen.dedup();
            assert_eq!(seen.len(), 20, "the views did not follow the configurations");
        });
    }

    /// Stopping at a repeated configuration returns, bit for bit, what running to the cap
    /// returns: from random seeds towards targets in reach and out of it (where every solve
    /// fails), and it does stop early, or the comparison would show nothing.
    #[test]
    fn a_solve_stopped_at_a_cycle_returns_what_the_iteration_cap_returns() {
        let kin = panda();
        let cfg = IkConfig { tol_m: 1e-3, tol_deg: 0.5, max_iters: 200, damping: 1e-4, max_failures: 3 };
        let mut rng = SeedRng::new(11);
        let reach = kin.fk(&kin.home).unwrap();
        let targets = [reach, Isometry3::translation(0.2, 0.0, -0.1) * reach, Isometry3::translation(1.5, 0.0, 0.0) * reach];
        let (mut solves, mut stopped) = (0, 0);
        Python::attach(|py| {
            for target in &targets {
                for _ in 0..40 {
                    let seed = kin.random_q(&mut rng);
                    let (cut, n) = kin.iterate(py, target, &seed, &seed, &cfg, true).unwrap();
                    let (full, _) = kin.iterate(py, target, &seed, &seed, &cfg, false).unwrap();
                    assert_eq!(cut, full, "from {seed:?}");
                    solves += 1;
                    stopped += usize::from(!cut.converged && n < cfg.max_iters);
                }
            }
        });
        assert!(stopped * 10 >= solves, "only {stopped} of {solves} solves stopped at a cycle");
    }
}

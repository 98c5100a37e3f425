//! The MuJoCo backend's physics (`Step`): MuJoCo's split step, with the control law evaluated
//! in Rust between `mj_step1` and `mj_step2`, timed and counted for the per-stage timings.

use std::time::Instant;

use nalgebra::Isometry3;
use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

use super::task::TaskReader;
use super::{py_err, MujocoEngine};
use crate::sim::{ArmState, LoopStart, SimError, Step, TaskState};

/// A control law that may call into Python: (interpreter, time, arm state, the task state when
/// the loop reads it) → motor torques.
type PyTorques<'a> = dyn FnMut(Python<'_>, f64, &ArmState, Option<&TaskState>) -> PyResult<[f64; 7]> + 'a;

/// What one step loop spent inside MuJoCo's step calls, and its solver's iterations.
#[derive(Default)]
struct LoopCount {
    in_engine_s: f64,
    solver_iterations: u64,
}

/// The last step's solver iterations: its slowest island's (the cloth's, in a fold), none
/// without constraints. MuJoCo keeps one count per island and leaves those past `nisland` stale.
fn solver_iterations(d: &Bound<'_, PyAny>, niter: &Bound<'_, PyArrayDyn<i32>>) -> PyResult<u64> {
    if d.getattr("nefc")?.extract::<usize>()? == 0 {
        return Ok(0);
    }
    let islands = d.getattr("nisland")?.extract::<usize>()?.max(1);
    // SAFETY: a view into MjData's buffer, read while the GIL is held.
    let counts = unsafe { niter.as_slice()? };
    Ok(counts[..islands.min(counts.len())].iter().copied().max().unwrap_or(0).max(0) as u64)
}

impl MujocoEngine {
    /// `step_loop`, its time, steps and solver iterations counted in `busy`.
    fn counted_steps(&mut self, steps: usize, with_task: bool, torques: &mut PyTorques<'_>) -> Result<(), SimError> {
        let started = LoopStart::now();
        let mut count = LoopCount::default();
        let result = self.step_loop(steps, with_task, torques, &mut count);
        self.busy.add_physics(started, count.in_engine_s, steps);
        self.busy.solver_iterations += count.solver_iterations;
        result
    }

    /// The physics loop of `run`, `run_task` and `run_pose`: before each step, `torques(py, time,
    /// state, task)` gives the arm's motor commands (clamped to the motors' range), with the task
    /// state read only `with_task`. `count` gathers the seconds spent inside MuJoCo's two step
    /// calls and the solver's iterations.
    fn step_loop(&self, steps: usize, with_task: bool, torques: &mut PyTorques<'_>, count: &mut LoopCount) -> Result<(), SimError> {
        let result = Python::attach(|py| -> PyResult<Option<f64>> {
            let mj = self.mj.bind(py);
            let (m, d) = (self.m.bind(py), self.d.bind(py));
            let step1 = mj.getattr("mj_step1")?;
            let step2 = mj.getattr("mj_step2")?;
            let qpos = d.getattr("qpos")?.cast_into::<PyArrayDyn<f64>>()?;
            let qvel = d.getattr("qvel")?.cast_into::<PyArrayDyn<f64>>()?;
            let bias = d.getattr("qfrc_bias")?.cast_into::<PyArrayDyn<f64>>()?;
            let ctrl = d.getattr("ctrl")?.cast_into::<PyArrayDyn<f64>>()?;
            let niter = d.getattr("solver_niter")?.cast_into::<PyArrayDyn<i32>>()?;
            let reader = if with_task { Some(TaskReader::new(mj, m, d, self.task_index.clone())?) } else { None };
            let mut time: f64 = d.getattr("time")?.extract()?;
            for _ in 0..steps {
                // step1 computes positions, velocities and the bias forces for this instant; the
                // torques set between step1 and step2 act over the step (MuJoCo's split step).
                let t = Instant::now();
                step1.call1((m, d))?;
                count.in_engine_s += t.elapsed().as_secs_f64();
                let mut s = ArmState::default();
                {
                    // SAFETY: views into MjData's buffers, read while the GIL is held; none
                    // outlives its block, so none is alive while `torques` runs Python code.
                    let (qp, qv, b) = unsafe { (qpos.as_slice()?, qvel.as_slice()?, bias.as_slice()?) };
                    for i in 0..7 {
                        s.q[i] = qp[self.arm_qpos[i]];
                        s.qd[i] = qv[self.arm_dof[i]];
                        s.bias[i] = b[self.arm_dof[i]];
                    }
                }
                if s.q.iter().chain(s.qd.iter()).any(|x| !x.is_finite()) {
                    return Ok(Some(time));
                }
                let task = reader.as_ref().map(|r| r.read(m, d)).transpose()?;
                let tau = torques(py, time, &s, task.as_ref())?;
                {
                    // SAFETY: as above.
                    let c = unsafe { ctrl.as_slice_mut()? };
                    for i in 0..7 {
                        let [lo, hi] = self.arm_ctrl_range[i];
                        c[self.arm_ctrl[i]] = if tau[i].is_finite() { tau[i].clamp(lo, hi) } else { 0.0 };
                    }
                }
                let t = Instant::now();
                step2.call1((m, d))?;
                count.in_engine_s += t.elapsed().as_secs_f64();
                count.solver_iterations += solver_iterations(d, &niter)?;
                time += self.dt;
            }
            // Objects can blow up too, not only the arm.
            let qp = unsafe { qpos.as_slice()? };
            let qv = unsafe { qvel.as_slice()? };
            if qp.iter().chain(qv.iter()).any(|x| !x.is_finite() || x.abs() > 1e4) {
                return Ok(Some(time));
            }
            Ok(None)
        })
        .map_err(py_err)?;
        match result {
            Some(time_s) => Err(SimError::Unstable { time_s }),
            None => Ok(()),
        }
    }

    /// robosuite's operational-space controller for this model, made on first use so that its
    /// nullspace posture is the arm's configuration when OSC control starts (after the grasp phase).
    fn osc(&mut self) -> Result<Py<PyAny>, SimError> {
        if self.osc.is_none() {
            let c = Python::attach(|py| -> PyResult<Py<PyAny>> {
                Ok(py.import("envs.mujoco_osc")?.getattr("make")?.call1((self.m.bind(py), self.d.bind(py)))?.unbind())
            })
            .map_err(py_err)?;
            self.osc = Some(c);
        }
        Ok(Python::attach(|py| self.osc.as_ref().expect("made above").clone_ref(py)))
    }
}

impl Step for MujocoEngine {
    fn time(&self) -> f64 {
        Python::attach(|py| self.d.bind(py).getattr("time").and_then(|t| t.extract()).unwrap_or(f64::NAN))
    }

    fn physics_dt(&self) -> f64 {
        self.dt
    }

    fn run(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState) -> [f64; 7]) -> Result<(), SimError> {
        self.counted_steps(steps, false, &mut |_, t, s, _| Ok(law(t, s)))
    }

    fn run_task(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState, &TaskState) -> [f64; 7]) -> Result<(), SimError> {
        self.counted_steps(steps, true, &mut |_, t, s, task| Ok(law(t, s, task.expect("the loop reads it"))))
    }

    fn run_pose(&mut self, steps: usize, reference: &mut dyn FnMut(f64) -> Isometry3<f64>) -> Result<(), SimError> {
        let osc = self.osc()?;
        let torques = Python::attach(|py| -> PyResult<Py<PyAny>> { Ok(py.import("envs.mujoco_osc")?.getattr("torques")?.unbind()) })
            .map_err(py_err)?;
        self.counted_steps(steps, false, &mut |py, t, _, _| {
            let x = reference(t);
            let (p, r) = (x.translation.vector, x.rotation.scaled_axis());
            let goal = numpy::PyArray1::from_slice(py, &[p.x, p.y, p.z, r.x, r.y, r.z]);
            // robosuite's torques already carry qfrc_bias: nothing is added to them here.
            let tau = torques.bind(py).call1((osc.bind(py), goal))?.cast_into::<PyArrayDyn<f64>>()?;
            let tau = tau.readonly();
            let mut out = [0.0; 7];
            out.copy_from_slice(&tau.as_slice()?[..7]);
            Ok(out)
        })
    }
}

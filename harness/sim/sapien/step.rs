//! The SAPIEN backend's physics (`Step`): the law's torques, clamped to the motors' range, set as
//! joint forces with the joints' own damping before each PhysX step.

use nalgebra::Isometry3;
use pyo3::prelude::*;

use super::task::{pose_of, TaskModel};
use super::{f32_array, f64s, py_err, SapienEngine};
use crate::sim::{ArmState, Backend, LoopStart, SimError, Step, TaskState};

/// A control law of the step loop: (time, arm state, the task state when the loop reads it) →
/// motor torques.
type Law<'a> = dyn FnMut(f64, &ArmState, Option<&TaskState>) -> [f64; 7] + 'a;

impl SapienEngine {
    /// Every free body's pose and every articulation's joint positions are finite and bounded.
    fn objects_finite(&self, py: Python<'_>) -> PyResult<bool> {
        for name in self.free.keys() {
            let p = f64s(&self.entities[name].bind(py).call_method0("get_pose")?.getattr("p")?)?;
            if p.iter().any(|x| !x.is_finite() || x.abs() > 1e4) {
                return Ok(false);
            }
        }
        for (art, _) in &self.damped {
            if f64s(&art.bind(py).call_method0("get_qpos")?)?.iter().any(|x| !x.is_finite() || x.abs() > 1e4) {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The physics steps with the law evaluated at each, given the task state when `task_model`
    /// is there to read it; `Some(time)` when the state blew up. `in_engine` gathers the seconds
    /// spent inside the scene's step calls.
    fn step_loop(
        &mut self,
        steps: usize,
        task_model: Option<&TaskModel>,
        law: &mut Law<'_>,
        in_engine: &mut f64,
    ) -> Result<Option<f64>, SimError> {
        Python::attach(|py| -> PyResult<Option<f64>> {
            let robot = self.robot.bind(py);
            let scene = self.scene.bind(py);
            let tcp = self.entities[&self.tcp_body].bind(py);
            let mut qf = vec![0.0; self.robot_dof];
            for _ in 0..steps {
                let time = self.time();
                let (q, qd, bias) = self.robot_state(robot)?;
                let s = self.arm_from(&q, &qd, &bias);
                if s.q.iter().chain(s.qd.iter()).any(|x| !x.is_finite()) {
                    return Ok(Some(time));
                }
                let task = match task_model {
                    Some(model) => Some(model.read(py, &q, pose_of(tcp)? * self.tcp_in_body)?),
                    None => None,
                };
                let tau = law(time, &s, task.as_ref());
                // The torque motors' range clamps the law, as MuJoCo's ctrlrange does; the
                // joints' own viscous damping acts on top, as it does in MuJoCo.
                for (i, f) in qf.iter_mut().enumerate() {
                    *f = -self.robot_damping[i] * qd[i];
                }
                for i in 0..7 {
                    let [lo, hi] = self.torque_range[i];
                    qf[self.arm[i]] += if tau[i].is_finite() { tau[i].clamp(lo, hi) } else { 0.0 };
                }
                robot.call_method1("set_qf", (f32_array(py, &qf)?,))?;
                for (art, d) in &self.damped {
                    let art = art.bind(py);
                    let v = f64s(&art.call_method0("get_qvel")?)?;
                    let f: Vec<f64> = v.iter().zip(d).map(|(v, d)| -d * v).collect();
                    art.call_method1("set_qf", (f32_array(py, &f)?,))?;
                }
                let t = std::time::Instant::now();
                scene.call_method0("step")?;
                *in_engine += t.elapsed().as_secs_f64();
                self.steps += 1;
            }
            if !self.objects_finite(py)? {
                return Ok(Some(self.time()));
            }
            Ok(None)
        })
        .map_err(py_err)
    }

    /// The step loop, timed as the episode's physics, its blow-up an error.
    fn timed_steps(&mut self, steps: usize, task_model: Option<&TaskModel>, law: &mut Law<'_>) -> Result<(), SimError> {
        let started = LoopStart::now();
        let mut in_engine = 0.0;
        let unstable = self.step_loop(steps, task_model, law, &mut in_engine);
        self.busy.add_physics(started, in_engine, steps);
        match unstable? {
            Some(time_s) => Err(SimError::Unstable { time_s }),
            None => Ok(()),
        }
    }
}

impl Step for SapienEngine {
    fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    fn physics_dt(&self) -> f64 {
        self.dt
    }

    fn run(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState) -> [f64; 7]) -> Result<(), SimError> {
        self.timed_steps(steps, None, &mut |t, s, _| law(t, s))
    }

    fn run_task(&mut self, steps: usize, law: &mut dyn FnMut(f64, &ArmState, &TaskState) -> [f64; 7]) -> Result<(), SimError> {
        // Made on first use: a joint-controlled run never builds it.
        let model = match self.task_model.take() {
            Some(m) => m,
            None => Python::attach(|py| TaskModel::new(self.world.bind(py))).map_err(py_err)?,
        };
        let result = self.timed_steps(steps, Some(&model), &mut |t, s, task| law(t, s, task.expect("the loop reads it")));
        self.task_model = Some(model);
        result
    }

    /// robosuite's operational-space controller runs on MuJoCo's model only; the config refuses
    /// `control.controller: osc-robosuite` on this backend before an episode starts.
    fn run_pose(&mut self, _steps: usize, _reference: &mut dyn FnMut(f64) -> Isometry3<f64>) -> Result<(), SimError> {
        Err(SimError::Unsupported {
            backend: Backend::Sapien,
            what: "robosuite's operational-space controller (use control.controller: osc or joint)",
        })
    }
}

//! The bare engine on MuJoCo (`BareEngine`, for `flowbench perf`): the episode's physics steps
//! and observation renders again, on the bare bindings in a plain Python loop
//! (`envs/mujoco_bare_engine.py`): the steps from the states their chunks started in, and from a
//! copy of the episode's last state.

use pyo3::prelude::*;

use super::gl::gl_context;
use super::{py_err, MujocoEngine};
use crate::sim::{BareEngine, EngineTime, SimError};

/// Renders timed for the render floor: its median stands for every frame.
const BARE_RENDERS: u64 = 5;

impl BareEngine for MujocoEngine {
    fn bare_mark(&mut self, steps: u64) -> Result<(), SimError> {
        let state = Python::attach(|py| -> PyResult<Py<PyAny>> {
            let floor = py.import("envs.mujoco_bare_engine")?;
            Ok(floor.getattr("mark")?.call1((self.mj.bind(py), self.m.bind(py), self.d.bind(py)))?.unbind())
        })
        .map_err(py_err)?;
        self.bare_marks.push((state, steps));
        Ok(())
    }

    fn bare_replay(&mut self) -> Result<EngineTime, SimError> {
        Python::attach(|py| -> PyResult<EngineTime> {
            let floor = py.import("envs.mujoco_bare_engine")?;
            let marks: Vec<(&Py<PyAny>, u64)> = self.bare_marks.iter().map(|(state, steps)| (state, *steps)).collect();
            let (mj, m, d) = (self.mj.bind(py), self.m.bind(py), self.d.bind(py));
            let (physics_s, solver_iterations): (f64, u64) = floor.getattr("replay")?.call1((mj, m, d, marks))?.extract()?;
            let physics_steps = self.bare_marks.iter().map(|(_, steps)| steps).sum();
            Ok(EngineTime { physics_s, physics_in_engine_s: physics_s, physics_steps, solver_iterations, ..EngineTime::default() })
        })
        .map_err(py_err)
    }

    fn bare_run(&mut self, steps: u64, renders: u64) -> Result<EngineTime, SimError> {
        Python::attach(|py| -> PyResult<EngineTime> {
            let floor = py.import("envs.mujoco_bare_engine")?;
            if renders > 0 {
                self.ensure_view(py)?;
            }
            let (mj, m, d) = (self.mj.bind(py), self.m.bind(py), self.d.bind(py));
            let (physics_s, solver_iterations): (f64, u64) = floor.getattr("physics")?.call1((mj, m, d, steps))?.extract()?;
            let mut render_s = 0.0;
            if renders > 0 {
                gl_context(py, self.width, self.height)?.call_method0("make_current")?;
                let view = self.view.as_ref().expect("made above").handles(py)?;
                let mut times: Vec<f64> = floor.getattr("render")?.call1((mj, m, d, view, BARE_RENDERS.min(renders)))?.extract()?;
                times.sort_by(f64::total_cmp);
                render_s = times[times.len() / 2] * renders as f64;
            }
            Ok(EngineTime {
                render_s,
                physics_s,
                physics_in_engine_s: physics_s,
                physics_cpu_s: 0.0,
                physics_steps: steps,
                renders,
                solver_iterations,
            })
        })
        .map_err(py_err)
    }
}

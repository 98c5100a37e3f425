//! The bare engine on MuJoCo (`BareEngine::bare_run`, for `flowbench perf`): the episode's
//! physics steps and observation renders again, on the bare bindings in a plain Python loop
//! (`envs/mujoco_bare_engine.py`), from a copy of the episode's last state.

use pyo3::prelude::*;

use super::gl::gl_context;
use super::{py_err, MujocoEngine};
use crate::sim::{BareEngine, EngineTime, SimError};

/// Renders timed for the render floor: its median stands for every frame.
const BARE_RENDERS: u64 = 5;

impl BareEngine for MujocoEngine {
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

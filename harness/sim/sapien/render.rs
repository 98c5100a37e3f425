//! The SAPIEN backend's observation rendering (`Render`): depth, labels and colour from one
//! render of SAPIEN's camera; it has no viewer camera for videos.

use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::{py_err, SapienEngine};
use crate::sim::{Backend, Frame, Render, SimError};

impl SapienEngine {
    /// Depth, labels and (when asked) RGB of the observation, in one render
    /// (`envs/sapien_scene.py`'s `World.render`).
    fn render_frame(&mut self, rgb: bool) -> Result<Frame, SimError> {
        Python::attach(|py| -> PyResult<Frame> {
            let world = self.world.bind(py);
            let (depth, labels, colours): (Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>) =
                world.call_method1("render", (rgb,))?.extract()?;
            let depth = depth.cast_into::<PyArrayDyn<f32>>()?;
            let (height, width) = (depth.shape()[0], depth.shape()[1]);
            let depth = depth.readonly().as_slice()?.to_vec();
            let labels = labels.cast_into::<PyArrayDyn<i32>>()?.readonly().as_slice()?.to_vec();
            let rgb = if rgb { Some(colours.cast_into::<PyArrayDyn<u8>>()?.readonly().as_slice()?.to_vec()) } else { None };
            Ok(Frame { width, height, depth, labels, rgb })
        })
        .map_err(py_err)
    }
}

impl Render for SapienEngine {
    fn render(&mut self, rgb: bool) -> Result<Frame, SimError> {
        let started = std::time::Instant::now();
        let frame = self.render_frame(rgb);
        self.busy.render_s += started.elapsed().as_secs_f64();
        self.busy.renders += 1;
        frame
    }

    fn render_view(&mut self, _view: &crate::sim::LookAtCamera) -> Result<Vec<u8>, SimError> {
        Err(SimError::Unsupported { backend: Backend::Sapien, what: "viewer-camera rendering (rollout videos)" })
    }
}

//! In-process Python plugins (`python:PATH_OR_MODULE:Class` under `flow.isolation: in_process`, a
//! debugging switch: the plugin shares the simulator's interpreter and could reach its state; the
//! default seals it in a child process, `sealed.rs`): the class is loaded once per worker through
//! `policies/flowbench_plugin.py`, and each policy step hands it numpy arrays built from the
//! harness's buffers, with no per-element Python objects.

use std::collections::BTreeMap;

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::answer::answer_flows;
use super::wire::{query_buffer, scene_buffer, Extras, WireCamera};
use super::{Flow, FlowError, FlowInput, FlowPredictor, LoadError, ModelFailure, ModelInfo};
use crate::spec::words::one_line;

pub struct PythonModel {
    glue: Py<PyModule>,
    model: Py<PyAny>,
    info: ModelInfo,
}

/// The plugin glue module, on the interpreter's path once `sim::python::init` has run.
fn glue(py: Python<'_>) -> Result<Bound<'_, PyModule>, LoadError> {
    py.import("policies.flowbench_plugin").map_err(|e| LoadError::Glue { error: e.to_string() })
}

/// One line for a Python exception raised by plugin code: type, message and where.
fn describe(glue: &Bound<'_, PyModule>, err: &PyErr) -> String {
    let py = glue.py();
    let text = glue
        .call_method1("describe", (err.value(py), err.traceback(py)))
        .and_then(|s| s.extract::<String>())
        .unwrap_or_else(|_| err.to_string());
    one_line(&text).into_owned()
}

impl PythonModel {
    /// Imports `target` (a `.py` path or a module) and constructs `class(**kwargs)`.
    pub fn load(target: &str, class: &str, kwargs: &BTreeMap<String, serde_json::Value>, label: String) -> Result<Self, FlowError> {
        crate::sim::python::init().map_err(LoadError::Interpreter)?;
        Python::attach(|py| {
            let glue = glue(py)?;
            let json = serde_json::to_string(kwargs).expect("JSON values serialise");
            let kw = py
                .import("json")
                .and_then(|j| j.call_method1("loads", (json,)))
                .map_err(|e| LoadError::Kwargs { class: class.into(), error: e.to_string() })?;
            let model = glue.call_method1("load", (target, class, kw)).map_err(|e| LoadError::Plugin {
                class: class.into(),
                target: target.into(),
                error: describe(&glue, &e),
            })?;
            let unreadable =
                |attribute: &'static str, e: PyErr| LoadError::Attribute { class: class.into(), attribute, error: describe(&glue, &e) };
            let needs_rgb =
                glue.call_method1("needs_rgb", (&model,)).and_then(|v| v.extract::<bool>()).map_err(|e| unreadable("needs_rgb", e))?;
            let wants =
                glue.call_method1("wants", (&model,)).and_then(|v| v.extract::<Vec<String>>()).map_err(|e| unreadable("wants", e))?;
            let info = ModelInfo::declared(label, needs_rgb, &wants)?;
            Ok(Self { glue: glue.unbind(), model: model.unbind(), info })
        })
    }
}

impl FlowPredictor for PythonModel {
    fn info(&self) -> ModelInfo {
        self.info.clone()
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        Python::attach(|py| {
            let glue = self.glue.bind(py);
            let to_model = |e: PyErr| FlowError::from(ModelFailure::Raised { error: describe(glue, &e) });
            // from_vec hands the Vec's buffer to numpy; reshape makes a view, not a copy.
            let scene = PyArray1::from_vec(py, scene_buffer(input.scene)).reshape([input.scene.len(), 6]).map_err(to_model)?;
            let query = PyArray1::from_vec(py, query_buffer(input.query)).reshape([input.query.len(), 3]).map_err(to_model)?;
            // The camera only for a plugin that declared it: `context` reads it for no other.
            let wants = self.info.wants;
            let camera = match input.camera.filter(|_| wants.camera) {
                Some(v) => {
                    let json = serde_json::to_string(&WireCamera::of(v)).expect("JSON numbers serialise");
                    Some(py.import("json").and_then(|j| j.call_method1("loads", (json,))).map_err(to_model)?)
                }
                None => None,
            };
            let extras = Extras::of(wants, input);
            let (w, h) = (extras.width, extras.height);
            let arrays = PyDict::new(py);
            if let Some(d) = extras.depth {
                arrays.set_item("depth", PyArray1::from_vec(py, d).reshape([h, w]).map_err(to_model)?).map_err(to_model)?;
            }
            if let Some(c) = extras.rgb {
                arrays.set_item("rgb", PyArray1::from_vec(py, c).reshape([h, w, 3]).map_err(to_model)?).map_err(to_model)?;
            }
            if let Some(p) = extras.query_pixels {
                let p = PyArray1::from_vec(py, p).reshape([input.query.len(), 2]).map_err(to_model)?;
                arrays.set_item("query_pixels", p).map_err(to_model)?;
            }
            let args = (self.model.bind(py), scene, query, input.instruction, input.horizon, input.seed, camera, arrays);
            let out = glue.call_method1("predict", args).map_err(to_model)?;
            let arr = out.cast_into::<PyArrayDyn<f64>>().map_err(|e| ModelFailure::NotFloat64 { error: e.to_string() })?;
            let ro = arr.readonly();
            let data = ro.as_slice().map_err(|e| ModelFailure::UnreadableArray { error: e.to_string() })?;
            answer_flows(ro.shape(), data, input)
        })
    }
}
